// The golden frames stream: the firmware core on a set's codes, its configuration in the manifest,
// and the relation of its output to the world's ground truth.
#include "sim/frames.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "sim/generate.hpp"
#include "sim/scenario.hpp"
#include "sim/vector_set.hpp"

namespace fs = std::filesystem;
using namespace hc;

namespace {

// A static sensor 0.2 m east and 0.1 m north of an LED 1.5 m up, turned by 30 degrees.
const char* kTurned = R"(
[scenario]
name = "turned"
duration_s = 0.4
seed = 3

[[led]]
frequency_hz = 11000
position_m = [0.0, 0.0, 1.5]

[[led]]
frequency_hz = 17000
position_m = [0.25, 0.0, 1.5]

[trajectory]
kind = "static"
center_m = [0.2, 0.1, 0.0]
heading_deg = 30

[chain.noise]
enabled = false
)";

class FramesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("hc_frames_test_" + std::to_string(::getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_);
  }
  void TearDown() override { fs::remove_all(root_); }
  fs::path root_;
};

}  // namespace

TEST(FramesHeadingTest, MicroradiansBecomeQ32TurnsRoundedAndWrapped) {
  // round(urad 2^32 / (2 pi 1e6)) modulo 2^32, values worked out by hand (python: round(u * k)).
  EXPECT_EQ(sim::heading_turns_from_urad(0), 0u);
  EXPECT_EQ(sim::heading_turns_from_urad(1570796), 1073741601u);   // pi/2: 2^30 + 25
  EXPECT_EQ(sim::heading_turns_from_urad(3141593), 2147483885u);   // pi
  EXPECT_EQ(sim::heading_turns_from_urad(-3141593), 2147483411u);  // -pi wraps to +pi's side
  EXPECT_EQ(sim::heading_turns_from_urad(-1), 4294966612u);        // -683.57 -> -684
  EXPECT_EQ(sim::heading_turns_from_urad(6283185), 4294967086u);   // just short of a turn
}

TEST(FramesColumnsTest, EachCarrierHasItsInputsAndOutputsInOrder) {
  const auto& c = sim::frames_columns();
  ASSERT_EQ(c.size(), 18u);
  EXPECT_EQ(c[0], "frame");
  EXPECT_EQ(c[1], "heading_turns");
  EXPECT_EQ(c[sim::frames_col(0, "locked")], "c0_locked");
  EXPECT_EQ(c[sim::frames_col(1, "y_um")], "c1_y_um");
  EXPECT_EQ(sim::frames_col(1, "locked"), 10u);
  EXPECT_THROW(sim::frames_col(0, "z_um"), std::invalid_argument);
}

TEST_F(FramesTest, PositionAfterEq19IsTheSensorMinusTheLedInWorldAxes) {
  const sim::Scenario s = sim::parse_scenario(kTurned, "turned.toml");
  const fs::path dir = root_ / "turned";
  sim::generate_vector_set(s, dir.string(), false);
  const vec::VectorSet vs(dir.string());
  const vec::Table fr = vs.load("frames"), truth = vs.load("truth");
  const sim::FirmwareSetup f =
      sim::firmware_setup_from_json(vs.manifest().at("firmware"), "manifest.firmware");
  EXPECT_EQ(f.led_xy_um[1][0], 250000);
  EXPECT_EQ(f.config.z_um, 1500000);
  const size_t last = fr.rows() - 1;  // the PLLs have locked by then
  for (int k = 0; k < 2; ++k) {
    ASSERT_EQ(fr.at(last, sim::frames_col(k, "flags")), 0) << "carrier " << k;
    const double ex = double(f.led_xy_um[k][0] + fr.at(last, sim::frames_col(k, "x_um")));
    const double ey = double(f.led_xy_um[k][1] + fr.at(last, sim::frames_col(k, "y_um")));
    // 2 mm: the geometric calibration's model error at these offsets (<= 0.2 m at 1.5 m) plus
    // quantization, noise off; a wrong rotation sense would be off by ~10 cm.
    EXPECT_NEAR(ex, double(truth.at(last, 2)), 2000.0) << "carrier " << k;
    EXPECT_NEAR(ey, double(truth.at(last, 3)), 2000.0) << "carrier " << k;
  }
  EXPECT_EQ(fr.at(last, 1), sim::heading_turns_from_urad(truth.at(last, 5)));
}

TEST_F(FramesTest, RecomputingFromTheStoredCodesReproducesTheGoldenStream) {
  const fs::path dir = root_ / "turned";
  sim::generate_vector_set(sim::parse_scenario(kTurned, "turned.toml"), dir.string(), false);
  const vec::VectorSet vs(dir.string());
  const vec::Table fr = vs.load("frames");
  const sim::FirmwareSetup f =
      sim::firmware_setup_from_json(vs.manifest().at("firmware"), "manifest.firmware");
  const auto rows = sim::recompute_frames(f.config, vs.load("adc"), fr);
  ASSERT_EQ(rows.size(), fr.rows());
  for (size_t r = 0; r < rows.size(); ++r) {
    for (size_t c = 0; c < fr.columns.size(); ++c) {
      ASSERT_EQ(rows[r][c], fr.at(r, c)) << "row " << r << " column " << fr.columns[c];
    }
  }
}

TEST_F(FramesTest, ChangedGoldenFrameIsAFirmwareMismatchNamingFrameAndColumn) {
  const fs::path dir = root_ / "turned";
  sim::generate_vector_set(sim::parse_scenario(kTurned, "turned.toml"), dir.string(), false);
  vec::Table fr = vec::VectorSet(dir.string()).load("frames");
  // Rewrite frames.csv with one field off by one micrometre, and reseal it.
  std::string text;
  for (size_t i = 0; i < fr.columns.size(); ++i) text += (i ? "," : "") + fr.columns[i];
  text += "\n";
  const size_t col = sim::frames_col(1, "x_um");
  for (size_t r = 0; r < fr.rows(); ++r) {
    for (size_t c = 0; c < fr.columns.size(); ++c) {
      const int64_t v = fr.at(r, c) + ((r == 30 && c == col) ? 1 : 0);
      text += (c ? "," : "") + std::to_string(v);
    }
    text += "\n";
  }
  {
    std::ofstream o(dir / "frames.csv", std::ios::binary | std::ios::trunc);
    o << text;
  }
  nlohmann::json m = nlohmann::json::parse(std::ifstream(dir / "manifest.json"));
  m["files"]["frames"]["sha256"] = vec::sha256_file((dir / "frames.csv").string());
  std::ofstream(dir / "manifest.json", std::ios::trunc) << m.dump(2) << "\n";

  const sim::VerifyReport rep = sim::verify_vector_set(dir.string());
  EXPECT_FALSE(rep.ok);
  for (const auto& c : rep.checks) {
    if (c.stream != "frames") {
      EXPECT_TRUE(c.passed) << c.stream;  // the chain itself is still bit-exact
      continue;
    }
    EXPECT_FALSE(c.passed);
    EXPECT_EQ(c.block, "firmware");
    EXPECT_EQ(c.frame, 30);
    EXPECT_EQ(c.column, "c1_x_um");
    EXPECT_EQ(c.got, c.expected - 1);
  }
}

TEST(FirmwareSetupTest, ManifestObjectRoundTripsExactly) {
  const sim::Scenario s = sim::parse_scenario(kTurned, "turned.toml");
  const sim::FirmwareSetup a = sim::firmware_setup(s);
  const sim::FirmwareSetup b =
      sim::firmware_setup_from_json(sim::firmware_setup_to_json(a), "firmware");
  for (int k = 0; k < 2; ++k) {
    EXPECT_EQ(a.config.cal[k].phi.a2, b.config.cal[k].phi.a2);
    EXPECT_EQ(a.config.cal[k].psi.a1, b.config.cal[k].psi.a1);
    EXPECT_EQ(a.config.cal[k].psi.a3, b.config.cal[k].psi.a3);
    EXPECT_EQ(a.config.cal[k].psi.a4, b.config.cal[k].psi.a4);
    EXPECT_EQ(a.config.cal[k].psi.b, b.config.cal[k].psi.b);
    EXPECT_EQ(a.led_xy_um[k][0], b.led_xy_um[k][0]);
    EXPECT_EQ(a.led_xy_um[k][1], b.led_xy_um[k][1]);
  }
  EXPECT_EQ(a.config.z_um, b.config.z_um);
  EXPECT_EQ(a.config.min_sum, b.config.min_sum);
  EXPECT_EQ(a.config.expected_count, b.config.expected_count);
  EXPECT_EQ(sim::firmware_setup_to_json(a), sim::firmware_setup_to_json(b));
}

TEST(FirmwareSetupTest, CoefficientOverflowInAManifestIsRefusedByName) {
  const sim::Scenario s = sim::parse_scenario(kTurned, "turned.toml");
  nlohmann::json j = sim::firmware_setup_to_json(sim::firmware_setup(s));
  j["calibration"][1]["psi_q24"][3] = int64_t{1} << 31;
  try {
    sim::firmware_setup_from_json(j, "manifest.firmware");
    FAIL() << "accepted a coefficient of 2^31";
  } catch (const vec::VectorSetError& e) {
    EXPECT_NE(std::string(e.what()).find("manifest.firmware.calibration[1].psi_q24[3]"),
              std::string::npos)
        << e.what();
  }
  // Coefficients that fit Q7.24 but whose product with Z could overflow the int32 position.
  j = sim::firmware_setup_to_json(sim::firmware_setup(s));
  j["calibration"][0]["phi_q24"][1] = int64_t{2000000000};
  j["z_um"] = 2000000000;
  try {
    sim::firmware_setup_from_json(j, "manifest.firmware");
    FAIL() << "accepted an output overflow";
  } catch (const vec::VectorSetError& e) {
    EXPECT_NE(std::string(e.what()).find("overflow"), std::string::npos) << e.what();
  }
}

TEST(FirmwareSetupTest, ScenarioFirmwareSectionSetsTheCore) {
  const sim::Scenario s = sim::parse_scenario(
      kTurned, "turned.toml",
      {"firmware.z_m=1.45", "firmware.min_sum=250", "firmware.geometric_half_angle_deg=30"});
  const sim::FirmwareSetup f = sim::firmware_setup(s);
  EXPECT_EQ(f.config.z_um, 1450000);
  EXPECT_EQ(f.config.min_sum, 250);
  EXPECT_EQ(f.config.expected_count, 10);  // the default schedule's 10 per channel
  EXPECT_NE(f.calibration_source.find("30 deg"), std::string::npos) << f.calibration_source;
}

TEST(FirmwareSetupTest, ImpossibleFirmwareSettingsAreScenarioErrors) {
  auto msg = [](const std::string& o) {
    try {
      sim::parse_scenario(kTurned, "turned.toml", {o});
    } catch (const sim::ScenarioError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(msg("firmware.z_m=-1").find("firmware.z_m must be > 0"), std::string::npos);
  EXPECT_NE(msg("firmware.sat_code=0").find("firmware.sat_code must be 1 .. 1023"),
            std::string::npos);
  EXPECT_NE(msg("firmware.expected_count=65").find("firmware.expected_count"), std::string::npos);
  EXPECT_NE(msg("firmware.min_summ=3").find("firmware.min_sum"), std::string::npos);  // suggestion
}
