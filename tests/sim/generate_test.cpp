// Generation and verification of vector sets: determinism, and every way a set can go wrong.
#include "sim/generate.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "sim/scenario.hpp"
#include "sim/vector_set.hpp"

namespace fs = std::filesystem;
using namespace hc;

namespace {

const char* kTiny = R"(
[scenario]
name = "tiny"
description = "a static 11 kHz LED 1.5 m ahead, 0.15 s"
duration_s = 0.15
seed = 5

[[led]]
frequency_hz = 11000
position_m = [0.05, 0.02, 1.5]

[ambient]
preset = "half_light"

[trajectory]
kind = "static"
)";

std::string read(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

void write(const fs::path& p, const std::string& text) {
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f << text;
}

// Re-records a file's checksum in the manifest, as if the file had been generated that way.
void reseal(const fs::path& dir, const std::string& stream) {
  nlohmann::json m = nlohmann::json::parse(read(dir / "manifest.json"));
  m["files"][stream]["sha256"] = vec::sha256_file((dir / (stream + ".csv")).string());
  write(dir / "manifest.json", m.dump(2) + "\n");
}

// Replaces the n-th data row's column `col` of a CSV file with `value`.
void edit_field(const fs::path& file, size_t data_row, size_t col, const std::string& value) {
  std::istringstream in(read(file));
  std::ostringstream out;
  std::string line;
  size_t row = 0;
  while (std::getline(in, line)) {
    if (row == data_row + 1) {
      std::vector<std::string> f;
      std::stringstream ls(line);
      for (std::string x; std::getline(ls, x, ',');) f.push_back(x);
      f[col] = value;
      line.clear();
      for (size_t i = 0; i < f.size(); ++i) line += (i ? "," : "") + f[i];
    }
    out << line << '\n';
    ++row;
  }
  write(file, out.str());
}

class GenerateTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("hc_generate_test_" + std::to_string(::getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_);
    set_ = root_ / "tiny";
    sim::generate_vector_set(sim::parse_scenario(kTiny, "tiny.toml"), set_.string(), false);
  }
  void TearDown() override { fs::remove_all(root_); }
  fs::path root_, set_;
};

}  // namespace

TEST_F(GenerateTest, FreshSetVerifiesBitExact) {
  const sim::VerifyReport r = sim::verify_vector_set(set_.string());
  EXPECT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.name, "tiny");
  EXPECT_EQ(r.first_divergent_checkpoint, -1);
  ASSERT_EQ(r.checks.size(), 6u);  // design, lockin, adc, pll, digests, frames
  for (const auto& c : r.checks)
    EXPECT_TRUE(c.passed) << c.block << "." << c.stream << ": " << c.message;
  const vec::VectorSet vs(set_.string());
  EXPECT_EQ(vs.load("adc").rows(), 15u * 60u);  // 15 frames x 60 conversions
  EXPECT_EQ(vs.load("truth").rows(), 15u);
  EXPECT_EQ(vs.load("stimulus").rows(), 15u * 10u + 2u);
}

TEST_F(GenerateTest, SameScenarioAndSeedGiveByteIdenticalFiles) {
  const fs::path again = root_ / "again";
  sim::generate_vector_set(sim::parse_scenario(kTiny, "tiny.toml"), again.string(), false);
  size_t files = 0;
  for (const auto& e : fs::directory_iterator(set_)) {
    EXPECT_EQ(read(e.path()), read(again / e.path().filename())) << e.path().filename();
    ++files;
  }
  EXPECT_EQ(files, 8u);  // manifest + 7 streams
  const fs::path other = root_ / "other";
  sim::generate_vector_set(sim::parse_scenario(kTiny, "tiny.toml", {"scenario.seed=6"}),
                           other.string(), false);
  EXPECT_NE(read(set_ / "adc.csv"), read(other / "adc.csv"));
}

TEST_F(GenerateTest, AnExistingSetIsNotOverwrittenUnlessAsked) {
  const auto s = sim::parse_scenario(kTiny, "tiny.toml");
  EXPECT_THROW(sim::generate_vector_set(s, set_.string(), false), std::exception);
  EXPECT_TRUE(sim::verify_vector_set(set_.string()).ok);
  EXPECT_NO_THROW(sim::generate_vector_set(s, set_.string(), true));
}

TEST_F(GenerateTest, EditedFileIsReportedAsTamperedByName) {
  std::string adc = read(set_ / "adc.csv");
  adc[adc.size() - 3] = adc[adc.size() - 3] == '1' ? '2' : '1';
  write(set_ / "adc.csv", adc);
  const sim::VerifyReport r = sim::verify_vector_set(set_.string());
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("adc.csv"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("changed"), std::string::npos) << r.error;
}

TEST_F(GenerateTest, ChangedGoldenCodeIsLocatedByBlockStreamFrameAndSample) {
  // Row 123 = frame 2, conversion 3 of that frame. Resealed: only the comparison can catch it.
  const vec::Table before = vec::VectorSet(set_.string()).load("adc");
  const int64_t code = before.at(123, 3);
  edit_field(set_ / "adc.csv", 123, 3, std::to_string(code + 1));
  reseal(set_, "adc");
  const sim::VerifyReport r = sim::verify_vector_set(set_.string());
  EXPECT_FALSE(r.ok);
  EXPECT_TRUE(r.error.empty()) << r.error;
  bool found = false;
  for (const auto& c : r.checks) {
    if (c.stream != "adc") {
      EXPECT_TRUE(c.passed) << c.stream;
      continue;
    }
    found = true;
    EXPECT_FALSE(c.passed);
    EXPECT_EQ(c.block, "adc");
    EXPECT_EQ(c.frame, 2);
    EXPECT_EQ(c.sample, before.at(123, 1));
    EXPECT_EQ(c.column, "code");
    EXPECT_EQ(c.expected, code + 1);
    EXPECT_EQ(c.got, code);
  }
  EXPECT_TRUE(found);
  EXPECT_EQ(r.first_divergent_checkpoint, -1);  // the chain itself did not diverge
}

TEST_F(GenerateTest, ChangedStimulusIsLocatedAtTheFirstDivergentCheckpoint) {
  // Envelope point 57 is first used in frame 5 (points 50..60 feed frame 5's segments).
  const vec::Table st = vec::VectorSet(set_.string()).load("stimulus");
  edit_field(set_ / "stimulus.csv", 57, 1, std::to_string(st.at(57, 1) + 1000));
  reseal(set_, "stimulus");
  const sim::VerifyReport r = sim::verify_vector_set(set_.string());
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.first_divergent_checkpoint, 5);
  // The synthesis's own state at the frame's end (phases, RNGs, the next segment's points) no
  // longer holds point 57; the first block whose state it changed is the TIA downstream.
  EXPECT_EQ(r.first_divergent_block, "tia");
}

TEST_F(GenerateTest, FolderWithoutManifestIsNotAVectorSet) {
  fs::remove(set_ / "manifest.json");
  const sim::VerifyReport r = sim::verify_vector_set(set_.string());
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("not a vector set"), std::string::npos) << r.error;
}

TEST_F(GenerateTest, WrongFormatVersionIsRejectedWithBothVersions) {
  nlohmann::json m = nlohmann::json::parse(read(set_ / "manifest.json"));
  m["format_version"] = 7;
  write(set_ / "manifest.json", m.dump(2));
  const sim::VerifyReport r = sim::verify_vector_set(set_.string());
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("7"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("this build reads " + std::to_string(vec::kFormatVersion)),
            std::string::npos)
      << r.error;
}

TEST_F(GenerateTest, TruncatedCsvIsAClearError) {
  std::string adc = read(set_ / "adc.csv");
  write(set_ / "adc.csv", adc.substr(0, adc.size() / 2));
  reseal(set_, "adc");
  const sim::VerifyReport r = sim::verify_vector_set(set_.string());
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("adc.csv"), std::string::npos) << r.error;
}

TEST_F(GenerateTest, ReportsForCiNameEveryStream) {
  std::vector<sim::VerifyReport> rs = {sim::verify_vector_set(set_.string())};
  const std::string x = sim::junit_xml(rs);
  EXPECT_NE(x.find("<testsuite name=\"tiny\" tests=\"6\" failures=\"0\""), std::string::npos) << x;
  EXPECT_NE(x.find("name=\"adc.adc\""), std::string::npos);
  const nlohmann::json j = sim::reports_json(rs);
  EXPECT_TRUE(j["ok"].get<bool>());
  EXPECT_EQ(j["sets"][0]["checks"].size(), 6u);
}

TEST_F(GenerateTest, CoefficientsDesignedDifferentlyHereFailTheDesignCheck) {
  // The blocks design their integer coefficients with libm at run time; a platform whose libm
  // rounds one of them differently must fail verify on the design, even where every stream still
  // happens to match (docs/vectors.md, "Portability"). One PLL gain one LSB off stands in for it.
  nlohmann::json m = nlohmann::json::parse(read(set_ / "manifest.json"));
  m["coefficients"]["pll"][0]["kp"] = m["coefficients"]["pll"][0]["kp"].get<int64_t>() + 1;
  write(set_ / "manifest.json", m.dump(2) + "\n");
  const sim::VerifyReport r = sim::verify_vector_set(set_.string());
  EXPECT_FALSE(r.ok);
  EXPECT_TRUE(r.error.empty()) << r.error;
  ASSERT_EQ(r.checks.size(), 6u);
  EXPECT_EQ(r.checks[0].block, "design");
  EXPECT_EQ(r.checks[0].stream, "manifest.coefficients");
  EXPECT_FALSE(r.checks[0].passed);
  EXPECT_NE(r.checks[0].message.find("designed on this platform differ"), std::string::npos)
      << r.checks[0].message;
  for (size_t i = 1; i < r.checks.size(); ++i)
    EXPECT_TRUE(r.checks[i].passed) << r.checks[i].stream;  // the chain ran with its own design
}

TEST_F(GenerateTest, StimulusValuePastInt32IsRefusedNotCutTo32Bits) {
  // 2^32 + v would become v again in the chain's int32 input: the set would verify and pass.
  const vec::Table st = vec::VectorSet(set_.string()).load("stimulus");
  const int64_t v = st.at(57, 1);
  edit_field(set_ / "stimulus.csv", 57, 1, std::to_string(v + (int64_t{1} << 32)));
  reseal(set_, "stimulus");
  const sim::VerifyReport r = sim::verify_vector_set(set_.string());
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("stimulus.csv:59 (row 58, column 'env_l_c0'): " +
                         std::to_string(v + (int64_t{1} << 32)) +
                         " is outside [0, 500000000], the range of a LED envelope in pA"),
            std::string::npos)
      << r.error;
}

TEST_F(GenerateTest, EveryColumnTheGeneratorWritesHasARange) {
  const vec::VectorSet vs(set_.string());
  for (const std::string& s : vs.streams()) {
    for (const auto& c : vs.manifest()["files"][s]["columns"])
      EXPECT_NE(vec::column_range(s, c.get<std::string>()), nullptr) << s << "." << c;
  }
}

// The manifest's numbers are checked when the set is opened, before anything runs: a rate
// other than the chain's, a frame count that disagrees with the streams, a duration of 1e300.
TEST_F(GenerateTest, ManifestRatesAreCheckedWhenTheSetIsOpened) {
  const nlohmann::json good = nlohmann::json::parse(read(set_ / "manifest.json"));
  const struct {
    const char* pointer;
    nlohmann::json value;
    const char* message;
  } cases[] = {
      {"/rates/fs_hz", 0, "rates.fs_hz = 0: expected this build's sample rate 400000"},
      {"/rates/fs_hz", -400000, "rates.fs_hz = -400000: expected this build's sample rate"},
      {"/rates/frame_samples", 0, "rates.frame_samples = 0: expected this build's 4000"},
      {"/rates/frame_samples", 1e300, "rates.frame_samples = 1e+300: expected this build's 4000"},
      {"/rates/frames", 16, "rates.frames = 16 but truth.csv has 15 rows"},
      {"/rates/frames", -1, "rates.frames = -1: expected 1 to 360000 frames"},
      {"/scenario/duration_s", 1e300, "scenario.duration_s = 1e+300: expected a number in"},
      {"/scenario/duration_s", 0.3, "scenario.duration_s = 0.3 s is not rates.frames = 15"},
      {"/seeds/noise", -5, "seeds.noise = -5: expected an unsigned integer"},
      {"/chain/lockin/lpf_hz", -1.0, "chain"},
      {"/firmware/z_um", 0, "firmware.z_um"},
  };
  for (const auto& c : cases) {
    nlohmann::json m = good;
    m[nlohmann::json::json_pointer(c.pointer)] = c.value;
    write(set_ / "manifest.json", m.dump(2) + "\n");
    std::string msg;
    try {
      vec::VectorSet vs(set_.string());
    } catch (const vec::VectorSetError& e) {
      msg = e.what();
    }
    EXPECT_NE(msg.find(c.message), std::string::npos) << c.pointer << ": " << msg;
  }
  write(set_ / "manifest.json", good.dump(2) + "\n");
  EXPECT_NO_THROW(vec::VectorSet vs(set_.string()));
}
