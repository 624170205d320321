// Vector sets: CSV conventions, atomic writing, and every way a set on disk can be wrong.
#include "sim/vector_set.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

using namespace hc::vec;
namespace fs = std::filesystem;

namespace {

std::string slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

void spit(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f << text;
}

// The message of the VectorSetError that f throws ("" if it throws none).
template <typename F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const VectorSetError& e) {
    return e.what();
  }
  return "";
}

const std::vector<std::string> kAdcColumns = {"frame", "sample", "channel", "code"};

class VectorSetTest : public ::testing::Test {
 protected:
  void SetUp() override {
    base_ = fs::temp_directory_path() /
            ("hc_vector_set_test_" + std::to_string(::getpid()) + "_" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(base_);
    fs::create_directories(base_);
    dir_ = (base_ / "set").string();
  }
  void TearDown() override { fs::remove_all(base_); }

  // A set with two streams: adc (40 rows) and "wide" (3 rows, int64 extremes: a stream of no
  // defined format, so no column range applies).
  void write_set(const std::string& dir, bool overwrite = false, int64_t tag = 0) {
    VectorSetWriter w(dir, overwrite);
    CsvWriter& adc = w.stream("adc", kAdcColumns);
    for (int64_t f = 0; f < 4; ++f) {
      for (int64_t s = 0; s < 10; ++s) adc.row({f, 50 * s + 6, s % 6, 100 * f + s + tag});
    }
    CsvWriter& pll = w.stream("wide", {"frame", "freq_word"});
    pll.row({0, std::numeric_limits<int64_t>::min()});
    pll.row({1, std::numeric_limits<int64_t>::max()});
    pll.row({2, -1});
    w.commit({{"generator", {{"name", "test"}, {"version", "1"}}}, {"tag", tag}});
  }

  std::string file(const std::string& name) const { return dir_ + "/" + name; }

  fs::path base_;
  std::string dir_;
};

TEST_F(VectorSetTest, RoundTripPreservesEveryValueAndTheManifest) {
  write_set(dir_);
  const VectorSet set(dir_);
  EXPECT_TRUE(set.warnings().empty());
  EXPECT_EQ(set.manifest()["format_version"], kFormatVersion);
  EXPECT_EQ(set.manifest()["generator"]["name"], "test");
  EXPECT_EQ(set.streams(), (std::vector<std::string>{"adc", "wide"}));
  EXPECT_TRUE(set.has("adc"));
  EXPECT_FALSE(set.has("lockin"));

  const Table adc = set.load("adc");
  EXPECT_EQ(adc.columns, kAdcColumns);
  ASSERT_EQ(adc.rows(), 40u);
  EXPECT_EQ(adc.at(13, adc.col("frame")), 1);
  EXPECT_EQ(adc.at(13, adc.col("sample")), 156);
  EXPECT_EQ(adc.at(13, adc.col("code")), 103);

  const Table pll = set.load("wide");
  ASSERT_EQ(pll.rows(), 3u);
  EXPECT_EQ(pll.at(0, 1), std::numeric_limits<int64_t>::min());
  EXPECT_EQ(pll.at(1, 1), std::numeric_limits<int64_t>::max());
  EXPECT_EQ(pll.at(2, 1), -1);
}

TEST_F(VectorSetTest, ManifestListsEveryFileWithChecksumRowsAndColumns) {
  write_set(dir_);
  const nlohmann::json m = nlohmann::json::parse(slurp(file("manifest.json")));
  const nlohmann::json& adc = m["files"]["adc"];
  EXPECT_EQ(adc["file"], "adc.csv");
  EXPECT_EQ(adc["sha256"], sha256_file(file("adc.csv")));
  EXPECT_EQ(adc["rows"], 40);
  EXPECT_EQ(adc["columns"], nlohmann::json(kAdcColumns));
  EXPECT_EQ(m["files"]["wide"]["rows"], 3);
}

TEST_F(VectorSetTest, CsvIsCommaSeparatedIntegersWithNewlineLineEnds) {
  {
    VectorSetWriter w(dir_);
    CsvWriter& s = w.stream("s", {"a", "b_2"});
    s.row({1, -2});
    s.row({0, 1234567890123});
    EXPECT_EQ(s.rows(), 2u);
    w.commit(nlohmann::json::object());
  }
  EXPECT_EQ(slurp(file("s.csv")), "a,b_2\n1,-2\n0,1234567890123\n");
}

TEST_F(VectorSetTest, ManifestIsIndentedByTwoWithSortedKeysAndEndsInANewline) {
  write_set(dir_);
  const std::string text = slurp(file("manifest.json"));
  ASSERT_GT(text.size(), 10u);
  EXPECT_EQ(text.substr(0, 14), "{\n  \"files\": {");
  EXPECT_EQ(text.back(), '\n');
  EXPECT_LT(text.find("\"files\""), text.find("\"format_version\""));
  EXPECT_LT(text.find("\"format_version\""), text.find("\"generator\""));
}

TEST_F(VectorSetTest, Sha256OfAKnownText) {
  const std::string abc = (base_ / "abc.txt").string();
  spit(abc, "abc");
  EXPECT_EQ(sha256_file(abc), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256_bytes(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_NE(error_of([&] { sha256_file(file("nothing.csv")); }).find("nothing.csv: cannot open"),
            std::string::npos);
}

TEST_F(VectorSetTest, WriterDestroyedWithoutCommitLeavesNoFolder) {
  std::string tmp;
  {
    VectorSetWriter w(dir_);
    tmp = w.temp_dir();
    EXPECT_EQ(tmp.rfind(dir_ + ".tmp-" + std::to_string(::getpid()) + "-", 0), 0u) << tmp;
    CsvWriter& s = w.stream("adc", kAdcColumns);
    for (int64_t i = 0; i < 20000; ++i) s.row({i, i, i, i});  // past the 64 KiB flush
    EXPECT_TRUE(fs::exists(tmp + "/adc.csv"));
    EXPECT_FALSE(fs::exists(dir_));
  }
  EXPECT_FALSE(fs::exists(dir_));
  EXPECT_FALSE(fs::exists(tmp));
}

TEST_F(VectorSetTest, TwoWritersOfOneProcessNeverShareATemporaryFolder) {
  // gen -j: two writers at once, even of the same output path, each fill their own folder.
  VectorSetWriter a(dir_), b(dir_);
  EXPECT_NE(a.temp_dir(), b.temp_dir());
  a.stream("adc", kAdcColumns).row({0, 6, 0, 1});
  b.stream("adc", kAdcColumns).row({0, 6, 0, 2});
  a.commit({{"generator", "a"}});
  EXPECT_NE(error_of([&] {
              b.commit({{"generator", "b"}});
            }).find(dir_ + " appeared while the set was being written"),
            std::string::npos);
  EXPECT_EQ(VectorSet(dir_).load("adc").at(0, 3), 1);  // the first set, whole
  EXPECT_TRUE(VectorSet(dir_).warnings().empty());
}

TEST_F(VectorSetTest, WriterRefusesAnExistingFolderUnlessOverwriting) {
  write_set(dir_);
  const std::string msg = error_of([&] { VectorSetWriter w(dir_); });
  EXPECT_NE(msg.find(dir_ + " already exists"), std::string::npos) << msg;
}

TEST_F(VectorSetTest, CommitWithOverwriteReplacesTheExistingSet) {
  write_set(dir_, false, 0);
  spit(file("notes.txt"), "old");
  write_set(dir_, true, 7);
  const VectorSet set(dir_);
  EXPECT_EQ(set.manifest()["tag"], 7);
  EXPECT_EQ(set.load("adc").at(0, 3), 7);
  EXPECT_TRUE(set.warnings().empty());  // notes.txt went with the old set
  for (const auto& e : fs::directory_iterator(base_)) {
    EXPECT_EQ(e.path().filename(), "set") << "left behind: " << e.path();
  }
}

TEST_F(VectorSetTest, UncommittedOverwriteLeavesTheOldSetIntact) {
  write_set(dir_, false, 3);
  {
    VectorSetWriter w(dir_, true);
    w.stream("adc", kAdcColumns).row({1, 2, 3, 4});
  }
  const VectorSet set(dir_);
  EXPECT_EQ(set.manifest()["tag"], 3);
  EXPECT_EQ(set.load("adc").rows(), 40u);
}

TEST_F(VectorSetTest, WriterRejectsBadStreamsAndRows) {
  VectorSetWriter w(dir_);
  CsvWriter& s = w.stream("adc", kAdcColumns);
  EXPECT_NE(error_of([&] {
              s.row({1, 2, 3});
            }).find("row of 3 values, the stream has 4 columns"),
            std::string::npos);
  EXPECT_NE(error_of([&] { w.stream("adc", {"a"}); }).find("opened twice"), std::string::npos);
  EXPECT_NE(error_of([&] { w.stream("a/b", {"a"}); }).find("not allowed"), std::string::npos);
  EXPECT_NE(error_of([&] {
              w.stream("x", {"a", "a"});
            }).find("'a' appears twice"),
            std::string::npos);
  EXPECT_NE(error_of([&] { w.stream("y", {"a b"}); }).find("not allowed"), std::string::npos);
  EXPECT_NE(error_of([&] { w.commit({{"files", 1}}); }).find("must not set"), std::string::npos);
}

TEST_F(VectorSetTest, MissingFolderIsReported) {
  const std::string msg = error_of([&] { VectorSet s(dir_); });
  EXPECT_NE(msg.find(dir_ + " does not exist"), std::string::npos) << msg;
}

TEST_F(VectorSetTest, FolderWithoutManifestIsNotAVectorSet) {
  fs::create_directories(dir_);
  spit(file("adc.csv"), "a\n1\n");
  const std::string msg = error_of([&] { VectorSet s(dir_); });
  EXPECT_NE(msg.find(dir_ + " is not a vector set: it has no manifest.json"), std::string::npos)
      << msg;
  EXPECT_NE(msg.find("one integer CSV per stream"), std::string::npos) << msg;
}

TEST_F(VectorSetTest, ManifestThatIsNotJsonIsReportedWithLineAndColumn) {
  write_set(dir_);
  spit(file("manifest.json"), "{\n  \"format_version\": 1,\n  oops\n}\n");
  const std::string msg = error_of([&] { VectorSet s(dir_); });
  EXPECT_NE(msg.find(file("manifest.json") + ":3:3: not valid JSON"), std::string::npos) << msg;
}

TEST_F(VectorSetTest, MissingFormatVersionIsRejected) {
  write_set(dir_);
  nlohmann::json m = nlohmann::json::parse(slurp(file("manifest.json")));
  m.erase("format_version");
  spit(file("manifest.json"), m.dump(2));
  const std::string msg = error_of([&] { VectorSet s(dir_); });
  EXPECT_NE(msg.find("no format_version"), std::string::npos) << msg;
}

TEST_F(VectorSetTest, OtherFormatVersionIsRejectedWithWhatToDo) {
  write_set(dir_);
  nlohmann::json m = nlohmann::json::parse(slurp(file("manifest.json")));
  m["format_version"] = 1;
  spit(file("manifest.json"), m.dump(2));
  const std::string msg = error_of([&] { VectorSet s(dir_); });
  EXPECT_NE(msg.find("format version 1 is not supported: this build reads 2; regenerate the set "
                     "with hypercube gen"),
            std::string::npos)
      << msg;
}

TEST_F(VectorSetTest, ListedFileThatIsMissingIsReported) {
  write_set(dir_);
  fs::remove(file("adc.csv"));
  const std::string msg = error_of([&] { VectorSet s(dir_); });
  EXPECT_NE(msg.find(file("adc.csv") + " is listed in manifest.json but missing"),
            std::string::npos)
      << msg;
}

TEST_F(VectorSetTest, OneEditedByteIsReportedAsTamperedByName) {
  write_set(dir_);
  const std::string want = sha256_file(file("adc.csv"));
  std::string text = slurp(file("adc.csv"));
  text[text.size() - 2] = text[text.size() - 2] == '9' ? '8' : '9';  // last digit
  spit(file("adc.csv"), text);
  const std::string msg = error_of([&] { VectorSet s(dir_); });
  EXPECT_NE(msg.find(file("adc.csv") + " was changed after generation: sha256 " +
                     sha256_bytes(text) + " expected " + want),
            std::string::npos)
      << msg;
}

TEST_F(VectorSetTest, TruncatedFileIsReportedAsTampered) {
  write_set(dir_);
  const std::string text = slurp(file("wide.csv"));
  spit(file("wide.csv"), text.substr(0, text.size() - 5));
  const std::string msg = error_of([&] { VectorSet s(dir_); });
  EXPECT_NE(msg.find(file("wide.csv") + " was changed after generation"), std::string::npos) << msg;
}

TEST_F(VectorSetTest, FileChangedAfterOpeningIsCaughtByLoad) {
  write_set(dir_);
  const VectorSet set(dir_);
  spit(file("adc.csv"), slurp(file("adc.csv")) + "9,9,9,9\n");
  const std::string msg = error_of([&] { set.load("adc"); });
  EXPECT_NE(msg.find(file("adc.csv") + " was changed after generation"), std::string::npos) << msg;
}

TEST_F(VectorSetTest, ExtraFileIsAWarningNotAnError) {
  write_set(dir_);
  spit(file("notes.txt"), "garbage");
  const VectorSet set(dir_);
  ASSERT_EQ(set.warnings().size(), 1u);
  EXPECT_NE(set.warnings()[0].find(file("notes.txt") + " is an extra file"), std::string::npos)
      << set.warnings()[0];
  EXPECT_EQ(set.load("adc").rows(), 40u);
}

TEST_F(VectorSetTest, LoadingAnUnknownStreamNamesTheStreamsThereAre) {
  write_set(dir_);
  const std::string msg = error_of([&] { VectorSet(dir_).load("lockin"); });
  EXPECT_NE(msg.find("has no stream 'lockin' (its streams: adc, wide)"), std::string::npos) << msg;
}

TEST_F(VectorSetTest, HeaderOrRowCountDifferentFromTheManifestIsRejected) {
  write_set(dir_);
  nlohmann::json m = nlohmann::json::parse(slurp(file("manifest.json")));
  // A consistent checksum, but a header that is not the manifest's.
  spit(file("wide.csv"), "frame,word\n0,1\n");
  m["files"]["wide"]["sha256"] = sha256_file(file("wide.csv"));
  spit(file("manifest.json"), m.dump(2));
  std::string msg = error_of([&] { VectorSet(dir_).load("wide"); });
  EXPECT_NE(msg.find("header 'frame,word' differs from the columns in manifest.json"),
            std::string::npos)
      << msg;
  spit(file("wide.csv"), "frame,freq_word\n0,1\n");
  m["files"]["wide"]["sha256"] = sha256_file(file("wide.csv"));
  spit(file("manifest.json"), m.dump(2));
  msg = error_of([&] { VectorSet(dir_).load("wide"); });
  EXPECT_NE(msg.find("1 rows, manifest.json says 3"), std::string::npos) << msg;
}

TEST_F(VectorSetTest, FileEntryOutsideTheFolderIsRejected) {
  write_set(dir_);
  nlohmann::json m = nlohmann::json::parse(slurp(file("manifest.json")));
  m["files"]["adc"]["file"] = "../adc.csv";
  spit(file("manifest.json"), m.dump(2));
  const std::string msg = error_of([&] { VectorSet s(dir_); });
  EXPECT_NE(msg.find("files.adc.file: expected a file name inside the set's folder"),
            std::string::npos)
      << msg;
}

TEST_F(VectorSetTest, SixtyThousandRowsLoadWellUnder100Ms) {
  {
    VectorSetWriter w(dir_);
    CsvWriter& s = w.stream("adc", kAdcColumns);
    for (int64_t i = 0; i < 60000; ++i) s.row({i / 60, 50 * (i % 80) + 6, i % 6, (i * 37) % 1024});
    w.commit(nlohmann::json::object());
  }
  const VectorSet set(dir_);
  const auto t0 = std::chrono::steady_clock::now();
  const Table t = set.load("adc");
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(t.rows(), 60000u);
  EXPECT_EQ(t.at(59999, 3), (59999 * 37) % 1024);
  EXPECT_LT(ms, 100.0);
  RecordProperty("load_ms", std::to_string(ms));
  std::printf("60000 rows x 4 columns (%zu bytes) loaded in %.2f ms\n",
              slurp(file("adc.csv")).size(), ms);
}

// The first Python interpreter that has numpy ("" if none).
std::string python_with_numpy() {
  for (const char* py : {"python3", "/usr/bin/python3"}) {
    const std::string cmd = std::string(py) + " -c 'import numpy' >/dev/null 2>&1";
    if (std::system(cmd.c_str()) == 0) return py;
  }
  return "";
}

// The loader of docs/vectors.md ("Loading with numpy"), run on a set written here.
TEST_F(VectorSetTest, NumpyAloneLoadsASetAsDocumented) {
  const std::string py = python_with_numpy();
  if (py.empty()) GTEST_SKIP() << "no python3 with numpy (Debian: python3-numpy)";
  write_set(dir_);
  const std::string script =
      "import hashlib, json, os, sys\n"
      "import numpy as np\n"
      "def load_set(d):\n"
      "    with open(os.path.join(d, 'manifest.json')) as f:\n"
      "        m = json.load(f)\n"
      "    if m.get('format_version') != 2:\n"
      "        raise ValueError('unsupported format version')\n"
      "    streams = {}\n"
      "    for name, e in m['files'].items():\n"
      "        path = os.path.join(d, e['file'])\n"
      "        with open(path, 'rb') as f:\n"
      "            if hashlib.sha256(f.read()).hexdigest() != e['sha256']:\n"
      "                raise ValueError(path + ' was changed after generation')\n"
      "        a = np.loadtxt(path, delimiter=',', skiprows=1, dtype=np.int64, ndmin=2)\n"
      "        a = a.reshape(e['rows'], len(e['columns']))\n"
      "        streams[name] = {c: a[:, i] for i, c in enumerate(e['columns'])}\n"
      "    return m, streams\n"
      "m, s = load_set(sys.argv[1])\n"
      "adc, pll = s['adc'], s['wide']\n"
      "ok = (len(adc['code']) == 40 and adc['code'][13] == 103 and adc['sample'][13] == 156\n"
      "      and pll['freq_word'][0] == -2**63 and pll['freq_word'][1] == 2**63 - 1\n"
      "      and m['generator']['name'] == 'test')\n"
      "sys.exit(0 if ok else 3)\n";
  const std::string file_py = (base_ / "load.py").string();
  spit(file_py, script);
  EXPECT_EQ(std::system((py + " " + file_py + " " + dir_).c_str()), 0);
}

// ---------------------------------------------------------------------------------------------

TEST(ParseCsvTest, HeaderOnlyIsAnEmptyTable) {
  const Table t = parse_csv("a,b\n", "x.csv");
  EXPECT_EQ(t.columns, (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(t.rows(), 0u);
}

TEST(ParseCsvTest, ParsesSignedIntegersAndTheInt64Extremes) {
  const Table t = parse_csv("a,b\n-9223372036854775808,9223372036854775807\n-0,007\n", "x.csv");
  ASSERT_EQ(t.rows(), 2u);
  EXPECT_EQ(t.at(0, 0), std::numeric_limits<int64_t>::min());
  EXPECT_EQ(t.at(0, 1), std::numeric_limits<int64_t>::max());
  EXPECT_EQ(t.at(1, 0), 0);
  EXPECT_EQ(t.at(1, 1), 7);
}

TEST(ParseCsvTest, NonIntegerFieldNamesFileLineColumnAndColumnName) {
  const std::string msg =
      error_of([] { parse_csv("frame,sample,channel,code\n1,2,3,4\n1,26,3,x1\n", "adc.csv"); });
  EXPECT_NE(msg.find("adc.csv:3:8 (column 'code'): 'x1' is not an integer"), std::string::npos)
      << msg;
}

TEST(ParseCsvTest, FieldsThatAreNotPlainIntegersAreRejected) {
  for (const char* field : {" 1", "1 ", "+1", "1.0", "1e3", "0x10", "-", "--1", "\"1\""}) {
    const std::string msg = error_of([&] { parse_csv(std::string("a\n") + field + "\n", "f"); });
    EXPECT_NE(msg.find("f:2:1 (column 'a'): '"), std::string::npos) << field << ": " << msg;
    EXPECT_NE(msg.find("is not an integer"), std::string::npos) << field << ": " << msg;
  }
}

TEST(ParseCsvTest, OutOfRangeIntegerIsRejected) {
  const std::string msg = error_of([] { parse_csv("a,b\n1,9223372036854775808\n", "f"); });
  EXPECT_NE(msg.find("f:2:3 (column 'b'): '9223372036854775808' does not fit in a 64-bit signed"),
            std::string::npos)
      << msg;
}

TEST(ParseCsvTest, TruncatedLastLineIsAnError) {
  const std::string msg = error_of([] { parse_csv("a,b\n1,2\n3,4", "f"); });
  EXPECT_NE(msg.find("f:3:4: truncated"), std::string::npos) << msg;
  EXPECT_NE(error_of([] { parse_csv("a,b\n1,2\n3,", "f"); }).find("truncated"), std::string::npos);
  EXPECT_NE(error_of([] { parse_csv("a,b", "f"); }).find("f:1:1: truncated"), std::string::npos);
}

TEST(ParseCsvTest, EmptyLinesAndEmptyFieldsAreRejected) {
  std::string msg = error_of([] { parse_csv("a\n1\n\n2\n", "f"); });
  EXPECT_NE(msg.find("f:3:1: empty line"), std::string::npos) << msg;
  msg = error_of([] { parse_csv("a,b\n1,2\n\n", "f"); });
  EXPECT_NE(msg.find("f:3:1: empty line"), std::string::npos) << msg;
  msg = error_of([] { parse_csv("a,b\n,2\n", "f"); });
  EXPECT_NE(msg.find("f:2:1 (column 'a'): empty field"), std::string::npos) << msg;
}

TEST(ParseCsvTest, RowsWithTooFewOrTooManyFieldsAreRejected) {
  std::string msg = error_of([] { parse_csv("a,b,c\n1,2,3\n1,2\n", "f"); });
  EXPECT_NE(msg.find("f:3:4 (column 'c'): the row ends after 2 fields; expected 3"),
            std::string::npos)
      << msg;
  msg = error_of([] { parse_csv("a,b\n1,2,3,4\n", "f"); });
  EXPECT_NE(msg.find("f:2:4: the row has 4 fields; expected 2"), std::string::npos) << msg;
}

TEST(ParseCsvTest, CrLfLineEndsAreExplained) {
  std::string msg = error_of([] { parse_csv("a\r\n1\r\n", "f"); });
  EXPECT_NE(msg.find("line ends must be '\\n' alone"), std::string::npos) << msg;
  msg = error_of([] { parse_csv("a\n1\r\n", "f"); });
  EXPECT_NE(msg.find("'1\\r' is not an integer (line ends must be '\\n' alone"), std::string::npos)
      << msg;
}

TEST(ParseCsvTest, BadHeadersAreRejected) {
  EXPECT_NE(error_of([] { parse_csv("", "f"); }).find("f: empty file"), std::string::npos);
  EXPECT_NE(error_of([] { parse_csv("\n", "f"); }).find("f:1:1: empty column name"),
            std::string::npos);
  EXPECT_NE(error_of([] { parse_csv("a,,b\n", "f"); }).find("f:1:3: empty column name"),
            std::string::npos);
  EXPECT_NE(error_of([] { parse_csv("a,b c\n", "f"); }).find("f:1:3: column name 'b c'"),
            std::string::npos);
  EXPECT_NE(error_of([] { parse_csv("a,b,a\n", "f"); }).find("f:1:5: column 'a' appears twice"),
            std::string::npos);
}

TEST(ParseCsvTest, UnprintableBytesAreEscapedInMessages) {
  const std::string msg = error_of([] { parse_csv(std::string("a\n1\x01\xff\n"), "f"); });
  EXPECT_NE(msg.find("'1\\x01\\xff' is not an integer"), std::string::npos) << msg;
}

TEST(TableTest, MissingColumnIsNamed) {
  const Table t = parse_csv("a,b\n1,2\n", "f");
  EXPECT_EQ(t.col("b"), 1u);
  EXPECT_NE(error_of([&] { t.col("c"); }).find("no column 'c' (its columns: a, b)"),
            std::string::npos);
}

}  // namespace
