#include "sim/toml_reader.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

using hc::sim::ScenarioError;
using hc::sim::TomlReader;
using hc::sim::TomlSchema;

namespace {

// A small key table of the kind the front-ends hand in: tables derived from the keys, and one
// array of tables.
const TomlSchema& schema() {
  static const TomlSchema s{{"run.rate_hz", "run.name", "run.count", "run.pair", "run.args",
                             "pll.loop.fn_hz", "led.0.f_hz", "led.1.f_hz"},
                            {},
                            "docs/example.md",
                            "run.rate_hz=2",
                            "led",
                            2};
  return s;
}

std::string error_of(const std::string& text, const std::vector<std::string>& ov = {},
                     const std::string& read = "") {
  try {
    const TomlReader r(schema(), text, "dir/f.toml", ov);
    if (read == "rate") (void)r.number("run.rate_hz", 1, 0, 10, "Hz");
    if (read == "count") (void)r.integer("run.count", 1, 1, 5);
    if (read == "pair") (void)r.numbers("run.pair", 2, {0, 0}, -1, 1);
    if (read == "name") (void)r.choice("run.name", "a", {"a", "b"});
    if (read == "args") (void)r.strings("run.args");
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(TomlReaderTest, UnknownKeyNamesItsPlaceAndTheClosestKeyOfTheHandedInTable) {
  EXPECT_EQ(error_of("[run]\nrate_hs = 1\n"),
            "dir/f.toml:2:1: unknown key 'run.rate_hs' at line 2: did you mean 'run.rate_hz'?");
  // A key in the wrong table is still found by its last segment.
  EXPECT_EQ(error_of("[run]\nfn_hz = 1\n"),
            "dir/f.toml:2:1: unknown key 'run.fn_hz' at line 2: did you mean 'pll.loop.fn_hz'?");
  EXPECT_EQ(error_of("[zzz]\nqqqqqqqq = 1\n"),
            "dir/f.toml:2:1: unknown key 'zzz.qqqqqqqq' at line 2 (docs/example.md lists every "
            "key)");
}

TEST(TomlReaderTest, ReportsEveryUnknownKeyAtOnceByLine) {
  EXPECT_EQ(error_of("[run]\nratex = 1\n[pll.loop]\nfn_hx = 2\n"),
            "dir/f.toml:2:1: unknown key 'run.ratex' at line 2: did you mean 'run.rate_hz'?\n"
            "dir/f.toml:4:1: unknown key 'pll.loop.fn_hx' at line 4: did you mean "
            "'pll.loop.fn_hz'?");
}

TEST(TomlReaderTest, TablesComeFromTheKeysAndMustBeTables) {
  EXPECT_EQ(error_of("[pll]\nloop = 3\n"),
            "dir/f.toml:2:8: expected a table [pll.loop] for pll.loop, got an integer");
  EXPECT_EQ(error_of("[led]\nf_hz = 3\n"),
            "dir/f.toml:1:1: expected [[led]] tables (an array of tables) for led, got a table: "
            "write each as a [[led]] table");
  EXPECT_EQ(error_of("[[led]]\nf_hz = 1\n[[led]]\nfhz = 2\n"),
            "dir/f.toml:4:1: unknown key 'led.1.fhz' at line 4: did you mean 'led.1.f_hz'?");
}

TEST(TomlReaderTest, ValuesAreTypeAndRangeChecked) {
  EXPECT_EQ(error_of("[run]\nrate_hz = 11\n", {}, "rate"),
            "dir/f.toml:2:11: run.rate_hz must be >= 0 and <= 10 (Hz), got 11");
  EXPECT_EQ(error_of("[run]\nrate_hz = \"x\"\n", {}, "rate"),
            "dir/f.toml:2:11: expected a number for run.rate_hz, got a string");
  EXPECT_EQ(error_of("[run]\ncount = 1.5\n", {}, "count"),
            "dir/f.toml:2:9: expected an integer for run.count, got a number");
  EXPECT_EQ(error_of("[run]\ncount = 6\n", {}, "count"),
            "dir/f.toml:2:9: run.count must be >= 1 and <= 5, got 6");
  EXPECT_EQ(error_of("[run]\npair = [0, 2]\n", {}, "pair"),
            "dir/f.toml:2:12: each value of run.pair must be >= -1 and <= 1, got 2");
  EXPECT_EQ(error_of("[run]\npair = [0]\n", {}, "pair"),
            "dir/f.toml:2:8: expected an array of 2 numbers for run.pair, got an array");
  EXPECT_EQ(error_of("[run]\nname = \"c\"\n", {}, "name"),
            "dir/f.toml:2:8: run.name must be one of \"a\", \"b\", got \"c\"");
  EXPECT_EQ(error_of("[run]\nargs = [\"a=1\", 2]\n", {}, "args"),
            "dir/f.toml:2:16: expected a string (\"key=value\") for run.args[1], got an integer");
}

TEST(TomlReaderTest, OverridesApplyAndNameThemselvesInErrors) {
  const TomlReader r(schema(), "[run]\nrate_hz = 1\n", "dir/f.toml",
                     {"run.rate_hz=2", "run.name=b", "led.0.f_hz=3"});
  EXPECT_EQ(r.number("run.rate_hz", 0), 2);
  EXPECT_EQ(r.string("run.name", ""), "b");  // not a TOML value: taken as a string
  EXPECT_EQ(r.number("led.0.f_hz", 0), 3);   // adds the first [[led]] table
  EXPECT_EQ(error_of("", {"run.rate_hz=20"}, "rate"),
            "--set 'run.rate_hz=20': run.rate_hz must be >= 0 and <= 10 (Hz), got 20");
  EXPECT_EQ(error_of("", {"run.rate_hs=2"}),
            "--set 'run.rate_hs=2': unknown key 'run.rate_hs': did you mean 'run.rate_hz'?");
  EXPECT_EQ(error_of("", {"run.rate_hz"}),
            "--set 'run.rate_hz': expected key.path=value (e.g. run.rate_hz=2)");
  EXPECT_EQ(error_of("", {"led.1.f_hz=2"}),
            "--set 'led.1.f_hz=2': the file has 0 [[led]] table(s); --set can change those or "
            "add the next one (led.0)");
}

TEST(TomlReaderTest, SyntaxErrorsNameTheirPlace) {
  EXPECT_EQ(error_of("[ #\n"),
            "dir/f.toml:1:3: TOML syntax error: expected a table name after '[', saw '#'");
  EXPECT_NE(error_of("[run\n").find("dir/f.toml:1:"), std::string::npos);
  EXPECT_NE(error_of("[run\n").find("TOML syntax error"), std::string::npos);
}
