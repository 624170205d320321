// Scenario files: schema, units, defaults, overrides and every kind of bad input.
#include "sim/scenario.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "sim/frames.hpp"

namespace hc::sim {
namespace {

namespace fs = std::filesystem;

const fs::path kRepo = fs::path(__FILE__).parent_path().parent_path().parent_path();

// One 17 kHz LED 1.5 m above a static sensor that looks up: the smallest valid scenario.
const std::string kMinimal = R"(
[[led]]
frequency_hz = 17000
position_m = [0, 0, 1.5]
)";

std::string error_of(const std::string& text, const std::vector<std::string>& overrides = {}) {
  try {
    parse_scenario(text, "t.toml", overrides);
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "(no error)";
}

#define EXPECT_CONTAINS(text, part) \
  EXPECT_NE(std::string(text).find(part), std::string::npos) << "in: " << (text)

TEST(ScenarioTest, MinimalScenarioHasTheDocumentedDefaults) {
  const Scenario s = parse_scenario(kMinimal, "dir/minimal.toml");
  EXPECT_EQ(s.name, "minimal");  // the file's stem
  EXPECT_EQ(s.description, "");
  EXPECT_EQ(s.duration_s, 1.0);
  EXPECT_EQ(s.seed, 1u);
  EXPECT_EQ(s.world.sensor.sensitivity, SensitivityKind::Cosine);
  EXPECT_EQ(s.world.ambient.preset, "dark");
  EXPECT_EQ(s.world.trajectory.kind, TrajectoryKind::Static);
  EXPECT_TRUE(s.world.led[0].lit);
  EXPECT_EQ(s.world.led[0].offset_ppm, 0.0);
  EXPECT_EQ(s.world.led[0].half_angle_deg, 60.0);
  EXPECT_EQ(s.world.led[0].axis, Eigen::Vector3d(0, 0, -1));
  EXPECT_EQ(s.source_toml, kMinimal);
}

TEST(ScenarioTest, OneLedLeavesTheSecondCarrierAbsentAtANonCollidingFrequency) {
  const Scenario s = parse_scenario(kMinimal, "t.toml");
  EXPECT_EQ(s.world.led[0].frequency_hz, 17000.0);
  EXPECT_EQ(s.world.led[1].frequency_hz, 11000.0);
  EXPECT_FALSE(s.world.led[1].lit);
  EXPECT_EQ(absent_carrier_hz(17000), 11000.0);
  EXPECT_EQ(absent_carrier_hz(11000), 17000.0);
  EXPECT_EQ(absent_carrier_hz(5000), 11000.0);
  EXPECT_EQ(absent_carrier_hz(10000), 17000.0);
  EXPECT_EQ(absent_carrier_hz(16000), 11000.0);
}

TEST(ScenarioTest, UnitsInKeyNamesAreConvertedToSi) {
  const Scenario s = parse_scenario(kMinimal + R"(
intensity_mw_sr = 30
[sensor]
area_mm2 = 5.0
responsivity_a_w = 0.5
dark_current_na = 4
[chain.tia]
rf_kohm = 220
cf_pf = 4.7
[chain.pll]
lock_tau_ms = 5
)",
                                    "t.toml");
  // Tolerances: decimal scale factors (1e-3, 1e-6, ...) are not exact in binary.
  EXPECT_NEAR(s.world.led[0].intensity_w_sr, 0.030, 1e-15);
  EXPECT_NEAR(s.world.sensor.photodiode.area_m2, 5.0e-6, 1e-18);
  EXPECT_EQ(s.world.sensor.photodiode.responsivity_a_w, 0.5);
  EXPECT_NEAR(s.world.sensor.dark_current_a, 4e-9, 1e-21);
  EXPECT_NEAR(s.chain.tia.rf_ohm, 220e3, 1e-9);
  EXPECT_NEAR(s.chain.tia.cf_farad, 4.7e-12, 1e-24);
  EXPECT_NEAR(s.chain.pll.lock_tau_s, 0.005, 1e-15);
  EXPECT_EQ(chain_params(s).synth.dark_pa, 4000);
}

TEST(ScenarioTest, ChainParamsCarryTheLedCarriersInMillihertz) {
  const Scenario s = parse_scenario(R"(
[[led]]
frequency_hz = 5000
offset_ppm = -200
position_m = [-0.25, 0, 2]
[[led]]
frequency_hz = 11000
offset_ppm = 150
position_m = [0.25, 0, 2]
)",
                                    "t.toml");
  const ChainParams c = chain_params(s);
  EXPECT_EQ(c.nominal_hz[0], 5000.0);
  EXPECT_EQ(c.nominal_hz[1], 11000.0);
  EXPECT_EQ(c.synth.led[0].freq_mhz, 4999000u);   // 5000 Hz (1 - 200e-6)
  EXPECT_EQ(c.synth.led[1].freq_mhz, 11001650u);  // 11000 Hz (1 + 150e-6)
  EXPECT_TRUE(c.synth.led[0].area_sampled);
  EXPECT_TRUE(c.synth.led[1].area_sampled);
  // parse_scenario stores the same chain parameters.
  EXPECT_EQ(s.chain.synth.led[1].freq_mhz, 11001650u);
  EXPECT_EQ(s.chain.nominal_hz[0], 5000.0);
}

TEST(ScenarioTest, SeedsDeriveFromTheMasterSeed) {
  const Scenario a = parse_scenario(kMinimal + "[scenario]\nseed = 42\n", "t.toml");
  const Scenario b = parse_scenario(kMinimal + "[scenario]\nseed = 42\n", "t.toml");
  const Scenario c = parse_scenario(kMinimal + "[scenario]\nseed = 43\n", "t.toml");
  const ChainParams pa = chain_params(a);
  EXPECT_EQ(a.seed, 42u);
  EXPECT_EQ(pa.synth.noise.seed, 42u);
  EXPECT_EQ(pa.adc.seed, 42u);
  EXPECT_EQ(pa.adc.stream, 3u);  // photodiode noise uses streams 0..2
  EXPECT_EQ(a.world.seed, b.world.seed);
  EXPECT_NE(a.world.seed, c.world.seed);
  EXPECT_NE(a.world.seed, 42u);
}

TEST(ScenarioTest, AmbientPresetValuesCanBeOverriddenOneByOne) {
  const Scenario s = parse_scenario(kMinimal + R"(
[ambient]
preset = "mains_flicker"
flicker_depth = 0.2
mains_hz = 60
dc_ua = 2.5
)",
                                    "t.toml");
  const AmbientParams preset = ambient_preset("mains_flicker");
  EXPECT_EQ(s.world.ambient.preset, "mains_flicker");
  EXPECT_EQ(s.world.ambient.flicker.depth_q15, 6554);  // round(0.2 * 32768)
  EXPECT_EQ(s.world.ambient.flicker.mains_mhz, 60000u);
  EXPECT_EQ(s.world.ambient.flicker.harmonics_q15, preset.flicker.harmonics_q15);
  EXPECT_NEAR(s.world.ambient.dc_a, 2.5e-6, 1e-18);  // decimal scale factor
  const ChainParams c = chain_params(s);
  EXPECT_EQ(c.synth.flicker.depth_q15, 6554);
  EXPECT_EQ(c.synth.flicker.mains_mhz, 60000u);
}

TEST(ScenarioTest, PwmAndBallastOverridesMapOntoTheSynthesis) {
  const Scenario s = parse_scenario(kMinimal + R"(
[ambient]
preset = "led_lamp"
pwm_hz = 2000
pwm_duty = 0.25
pwm_depth = 0.1
ballast_hz = 45000
ballast_depth = 0.05
)",
                                    "t.toml");
  const ChainParams c = chain_params(s);
  EXPECT_EQ(c.synth.pwm.freq_mhz, 2000000u);
  EXPECT_EQ(c.synth.pwm.duty_threshold, 0x40000000u);
  EXPECT_EQ(c.synth.pwm.depth_q15, 3277);
  EXPECT_EQ(c.synth.ballast.freq_mhz, 45000000u);
  EXPECT_EQ(c.synth.ballast.depth_q15, 1638);
}

TEST(ScenarioTest, TrajectoryKindsReadTheirKeys) {
  const Scenario r = parse_scenario(kMinimal + R"(
[trajectory]
kind = "raster"
center_m = [0.1, 0.2, 0]
width_x_m = 0.6
width_y_m = 0.4
rows = 3
speed_m_s = 0.5
)",
                                    "t.toml");
  EXPECT_EQ(r.world.trajectory.kind, TrajectoryKind::Raster);
  EXPECT_EQ(r.world.trajectory.rows, 3);
  EXPECT_EQ(r.world.trajectory.speed_m_s, 0.5);
  EXPECT_EQ(r.world.trajectory.center, Eigen::Vector3d(0.1, 0.2, 0));
  const Scenario c = parse_scenario(kMinimal + R"(
[trajectory]
kind = "circle"
radius_m = 0.5
period_s = 8
heading_amp_deg = 20
heading_period_s = 4
)",
                                    "t.toml");
  EXPECT_EQ(c.world.trajectory.kind, TrajectoryKind::Circle);
  EXPECT_EQ(c.world.trajectory.period_s, 8.0);
  EXPECT_EQ(c.world.trajectory.heading_amp_deg, 20.0);
}

TEST(ScenarioTest, WaypointCsvIsRelativeToTheScenarioFile) {
  const fs::path dir = fs::temp_directory_path() / ("scenario_test_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  {
    std::ofstream(dir / "path.csv") << "t_s,x_m,y_m,z_m,heading_deg\n0,0,0,0,0\n1,0.1,0,0,10\n";
    std::ofstream(dir / "w.toml") << kMinimal
                                  << "[trajectory]\nkind = \"waypoints\"\nwaypoints_csv = "
                                     "\"path.csv\"\n";
  }
  const Scenario s = load_scenario((dir / "w.toml").string());
  EXPECT_EQ(s.world.trajectory.kind, TrajectoryKind::Waypoints);
  EXPECT_EQ(s.world.trajectory.waypoints.size(), 2u);
  fs::remove_all(dir);
}

TEST(ScenarioTest, SensitivityTableAndFig3) {
  const Scenario t = parse_scenario(kMinimal + R"(
[sensor]
sensitivity = "table"
table = [[0, 1.0], [45, 0.7], [90, 0.0]]
)",
                                    "t.toml");
  EXPECT_EQ(t.world.sensor.sensitivity, SensitivityKind::Table);
  ASSERT_EQ(t.world.sensor.table.size(), 3u);
  EXPECT_EQ(t.world.sensor.table[1].first, 45.0);
  EXPECT_EQ(t.world.sensor.table[1].second, 0.7);
  const Scenario f = parse_scenario(kMinimal + "[sensor]\nsensitivity = \"fig3\"\n", "t.toml");
  EXPECT_EQ(f.world.sensor.sensitivity, SensitivityKind::Table);
  ASSERT_GE(f.world.sensor.table.size(), 2u);
  EXPECT_EQ(f.world.sensor.table.front().first, 0.0);
}

// ---------------------------------------------------------------------------------------------
// Bad input

TEST(ScenarioTest, MalformedTomlNamesFileLineAndColumn) {
  const std::string e = error_of("[scenario]\nname = \"x\"\nduration_s = = 3\n");
  EXPECT_CONTAINS(e, "t.toml:3:");
  EXPECT_CONTAINS(e, "TOML syntax error");
}

TEST(ScenarioTest, TableHeaderWithoutANameIsASyntaxError) {
  // Inputs that break a precondition of toml++ 3.3's table-header parser (found by fuzzing).
  EXPECT_CONTAINS(error_of(kMinimal + "[ # comment\n"),
                  "t.toml:5:3: TOML syntax error: expected a table name after '[', saw '#'");
  EXPECT_CONTAINS(error_of("[[[1]]]\n"), "t.toml:1:3: TOML syntax error");
  EXPECT_CONTAINS(error_of("[\nx = 1\n"), "t.toml:1:2: TOML syntax error");
  EXPECT_CONTAINS(error_of("[[=\n"), "t.toml:1:3: TOML syntax error");
  EXPECT_CONTAINS(error_of(kMinimal + "[[[led]]\n"), "t.toml:5:3: TOML syntax error");
  EXPECT_CONTAINS(error_of("[ [led]]\n"), "t.toml:1:");
}

TEST(ScenarioTest, NonAsciiOutsideStringsIsASyntaxError) {
  EXPECT_CONTAINS(error_of("[[le\xEF\xBB\xB7\nfrequency_hz = 1\n"),
                  "t.toml:1:5: TOML syntax error: a non-ASCII character outside a string");
  EXPECT_CONTAINS(error_of(kMinimal + "half_angle_deg = 60\xC2\xA1\n"), "t.toml:5:20:");
  EXPECT_CONTAINS(error_of(kMinimal + "[sensor\xEF\xBB\xB7]\n"), "t.toml:5:8:");
  // In strings and comments, and as a byte-order mark, UTF-8 is fine.
  const Scenario s = parse_scenario(
      "\xEF\xBB\xBF" + kMinimal + "# \xC2\xB1 0.3 m\n[scenario]\ndescription = \"\xC2\xB1\"\n",
      "t.toml");
  EXPECT_EQ(s.description, "\xC2\xB1");
  // An override value that is not a TOML value becomes a string.
  EXPECT_EQ(parse_scenario(kMinimal, "t.toml", {"scenario.description=\xC2\xB1 1 cm"}).description,
            "\xC2\xB1 1 cm");
}

TEST(ScenarioTest, ClosingBraceWhereAnArrayValueBelongsIsASyntaxError) {
  EXPECT_CONTAINS(error_of(kMinimal + "axis = [}\n"), "t.toml:5:9: TOML syntax error");
  EXPECT_CONTAINS(error_of(kMinimal + "axis = [0, # c\n }\n"), "t.toml:6:2: TOML syntax error");
  EXPECT_CONTAINS(error_of(kMinimal + "axis = [[[[}}\n"), "TOML syntax error");
  EXPECT_CONTAINS(error_of(kMinimal + "axis = [0.0, 0.0, }\n"), "t.toml:5:19: TOML syntax error");
}

TEST(ScenarioTest, ArrayContinuationLinesAreNotTableHeaders) {
  const Scenario s = parse_scenario(kMinimal + R"(
[sensor]
sensitivity = "table"
table = [
  [0, 1.0],   # '[' in a comment
  [
    90, 0.0],
]
[scenario]
description = """
[ not a header
"""
)",
                                    "t.toml");
  EXPECT_EQ(s.world.sensor.table.size(), 2u);
  EXPECT_EQ(s.description, "[ not a header\n");
}

TEST(ScenarioTest, UnknownKeySuggestsTheClosestKnownKey) {
  const std::string e = error_of(kMinimal + "[chain.lockin]\ngain = 50\nlpf_hs = 100\n");
  EXPECT_CONTAINS(e,
                  "t.toml:7:1: unknown key 'chain.lockin.lpf_hs' at line 7: did you mean "
                  "'chain.lockin.lpf_hz'?");
}

TEST(ScenarioTest, UnknownKeyInTheWrongTableSuggestsWhereItBelongs) {
  const std::string e = error_of(kMinimal + "[chain.tia]\nlpf_hz = 100\n");
  EXPECT_CONTAINS(e, "unknown key 'chain.tia.lpf_hz'");
  EXPECT_CONTAINS(e, "did you mean 'chain.lockin.lpf_hz'?");
}

TEST(ScenarioTest, MisspelledTableIsReportedThroughItsKeys) {
  const std::string e = error_of(kMinimal + "[chian.tia]\nrf_kohm = 100\n");
  EXPECT_CONTAINS(e, "unknown key 'chian.tia.rf_kohm'");
  EXPECT_CONTAINS(e, "did you mean 'chain.tia.rf_kohm'?");
}

TEST(ScenarioTest, MisspelledLedKeyIsNeverIgnored) {
  const std::string e = error_of(kMinimal + "intensty_mw_sr = 20\n");
  EXPECT_CONTAINS(e, "unknown key 'led.0.intensty_mw_sr'");
  EXPECT_CONTAINS(e, "did you mean 'led.0.intensity_mw_sr'?");
}

TEST(ScenarioTest, EveryUnknownKeyIsListed) {
  const std::string e = error_of(kMinimal + "[scenario]\nnmae = \"a\"\nsed = 3\n");
  EXPECT_CONTAINS(e, "'scenario.nmae'");
  EXPECT_CONTAINS(e, "'scenario.sed'");
}

TEST(ScenarioTest, WrongTypeNamesKeyExpectedAndGot) {
  const std::string e =
      error_of(kMinimal + "[trajectory]\nkind = \"circle\"\nradius_m = \"one metre\"\n");
  EXPECT_CONTAINS(e, "t.toml:7:12: ");
  EXPECT_CONTAINS(e, "expected a number for trajectory.radius_m, got a string");
  EXPECT_CONTAINS(error_of(kMinimal + "[scenario]\nseed = 1.5\n"),
                  "expected an integer for scenario.seed, got a number");
  EXPECT_CONTAINS(error_of(kMinimal + "lit = 1\n"),
                  "expected a boolean (true or false) for led.0.lit, got an integer");
  EXPECT_CONTAINS(error_of(kMinimal + "axis = [0, -1]\n"),
                  "expected an array of three numbers [x, y, z] for led.0.axis");
  EXPECT_CONTAINS(error_of(kMinimal + "axis = [0, \"a\", -1]\n"),
                  "expected a number for led.0.axis[1], got a string");
  EXPECT_CONTAINS(error_of("[led]\nfrequency_hz = 5000\nposition_m = [0, 0, 2]\n"),
                  "expected [[led]] tables");
  EXPECT_CONTAINS(error_of(kMinimal + "sensor = 3\n"), "sensor");
}

TEST(ScenarioTest, NonFiniteNumbersAreRejected) {
  EXPECT_CONTAINS(error_of(kMinimal + "intensity_mw_sr = nan\n"),
                  "expected a finite number for led.0.intensity_mw_sr");
  EXPECT_CONTAINS(error_of(kMinimal + "[scenario]\nduration_s = inf\n"),
                  "expected a finite number for scenario.duration_s");
}

TEST(ScenarioTest, PhysicallyImpossibleValuesAreRejected) {
  EXPECT_CONTAINS(error_of(kMinimal + "intensity_mw_sr = -5\n"),
                  "led.0.intensity_mw_sr must be >= 0");
  EXPECT_CONTAINS(error_of(kMinimal + "[sensor]\narea_mm2 = -1\n"), "sensor.area_mm2 must be > 0");
  EXPECT_CONTAINS(error_of(kMinimal + "[trajectory]\nkind = \"circle\"\nradius_m = -1\n"),
                  "trajectory.radius_m must be >= 0");
  EXPECT_CONTAINS(error_of(kMinimal + "[trajectory]\nkind = \"raster\"\nwidth_x_m = -0.2\n"),
                  "trajectory.width_x_m must be >= 0");
  EXPECT_CONTAINS(error_of(kMinimal + "[trajectory]\nkind = \"raster\"\nrows = 0\n"),
                  "trajectory.rows must be >= 1");
  EXPECT_CONTAINS(error_of(kMinimal + "[sensor]\ndark_current_na = -2\n"),
                  "sensor.dark_current_na must be >= 0");
  EXPECT_CONTAINS(error_of(kMinimal + "[ambient]\ndc_ua = -1\n"), "ambient.dc_ua must be >= 0");
  EXPECT_CONTAINS(error_of(kMinimal + "half_angle_deg = 90\n"), "led.0.half_angle_deg must be");
}

TEST(ScenarioTest, CarrierAtOrAboveNyquistOrNotPositiveIsRejected) {
  const std::string at = error_of("[[led]]\nfrequency_hz = 200000\nposition_m = [0, 0, 1]\n");
  EXPECT_CONTAINS(at, "t.toml:2:16: ");
  EXPECT_CONTAINS(at, "at or above the simulation's Nyquist frequency (200000 Hz)");
  EXPECT_CONTAINS(error_of("[[led]]\nfrequency_hz = 250e3\nposition_m = [0, 0, 1]\n"), "Nyquist");
  EXPECT_CONTAINS(error_of("[[led]]\nfrequency_hz = 0\nposition_m = [0, 0, 1]\n"),
                  "led.0.frequency_hz must be > 0 Hz");
  EXPECT_CONTAINS(error_of("[[led]]\nfrequency_hz = -11000\nposition_m = [0, 0, 1]\n"),
                  "led.0.frequency_hz must be > 0 Hz");
}

TEST(ScenarioTest, TwoLedsOnTheSameNominalFrequencyAreRejected) {
  const std::string e =
      error_of(kMinimal + "[[led]]\nfrequency_hz = 17000\nposition_m = [1, 0, 2]\n");
  EXPECT_CONTAINS(e, "same nominal frequency (17000 Hz)");
}

TEST(ScenarioTest, MoreThanTwoLedsOrNoneAreRejected) {
  const std::string led = "[[led]]\nfrequency_hz = 5000\nposition_m = [0, 0, 2]\n";
  const std::string e =
      error_of(kMinimal + led + "[[led]]\nfrequency_hz = 11000\nposition_m = [0, 0, 2]\n");
  EXPECT_CONTAINS(e, "more than two [[led]] tables (3)");
  EXPECT_CONTAINS(error_of("[scenario]\nname = \"x\"\n"), "needs one or two [[led]] tables");
  EXPECT_CONTAINS(error_of("[[led]]\nposition_m = [0, 0, 2]\n"), "has no frequency_hz");
  EXPECT_CONTAINS(error_of("[[led]]\nfrequency_hz = 5000\n"), "has no position_m");
}

TEST(ScenarioTest, DurationMustBeBetweenZeroAndTenMinutes) {
  EXPECT_CONTAINS(error_of(kMinimal + "[scenario]\nduration_s = 0\n"),
                  "scenario.duration_s must be > 0 and <= 600 (s), got 0");
  EXPECT_CONTAINS(error_of(kMinimal + "[scenario]\nduration_s = 601\n"),
                  "scenario.duration_s must be > 0 and <= 600 (s), got 601");
  EXPECT_EQ(parse_scenario(kMinimal + "[scenario]\nduration_s = 600\n", "t.toml").duration_s,
            600.0);
}

TEST(ScenarioTest, KeyOfAnotherTrajectoryKindIsRejected) {
  EXPECT_CONTAINS(error_of(kMinimal + "[trajectory]\nkind = \"raster\"\nradius_m = 1\n"),
                  "trajectory.radius_m applies to trajectory.kind = \"circle\", not \"raster\"");
  EXPECT_CONTAINS(error_of(kMinimal + "[sensor]\ntable = [[0, 1], [90, 0]]\n"),
                  "sensor.table applies only with sensitivity = \"table\"");
}

TEST(ScenarioTest, BadChoicesListTheAllowedValues) {
  EXPECT_CONTAINS(error_of(kMinimal + "[trajectory]\nkind = \"spiral\"\n"),
                  "trajectory.kind must be one of \"static\", \"raster\", \"circle\", "
                  "\"waypoints\", got \"spiral\"");
  EXPECT_CONTAINS(error_of(kMinimal + "[ambient]\npreset = \"moonlight\"\n"),
                  "unknown ambient preset 'moonlight'");
  EXPECT_CONTAINS(error_of(kMinimal + "[scenario]\nname = \"a/b\"\n"), "scenario.name \"a/b\"");
}

TEST(ScenarioTest, MissingFileIsAScenarioError) {
  try {
    load_scenario("/nonexistent/dir/none.toml");
    FAIL() << "no error";
  } catch (const ScenarioError& e) {
    EXPECT_CONTAINS(e.what(), "/nonexistent/dir/none.toml: cannot open the scenario file");
  }
  EXPECT_THROW(load_scenario(kRepo.string()), ScenarioError);  // a folder
}

TEST(ScenarioTest, MissingWaypointFileIsAScenarioError) {
  const std::string e =
      error_of(kMinimal + "[trajectory]\nkind = \"waypoints\"\nwaypoints_csv = \"none.csv\"\n");
  EXPECT_CONTAINS(e, "t.toml:7:");
  EXPECT_CONTAINS(e, "none.csv");
}

TEST(ScenarioTest, ChainConstructorErrorsArePrefixedWithTheScenarioFile) {
  const std::string e = error_of(kMinimal + "[chain.bandpass]\nq = 0.3\n");
  EXPECT_EQ(e.rfind("t.toml: chain: ", 0), 0u) << e;
  EXPECT_CONTAINS(e, "bandpass.q");
}

TEST(ScenarioTest, WorldConstructorErrorsArePrefixedWithTheScenarioFile) {
  // The LED below a sensor that looks up, for the whole run.
  const std::string e = error_of("[[led]]\nfrequency_hz = 11000\nposition_m = [0, 0, -2]\n");
  EXPECT_EQ(e.rfind("t.toml: world: ", 0), 0u) << e;
}

// ---------------------------------------------------------------------------------------------
// Overrides

TEST(ScenarioTest, OverridesReplaceValuesBeforeValidation) {
  const Scenario s = parse_scenario(
      kMinimal, "t.toml",
      {"scenario.seed=7", "scenario.duration_s=2.5", "led.0.frequency_hz=11000",
       "trajectory.kind=raster", "trajectory.center_m=[0.1, 0, 0]", "chain.noise.enabled=false"});
  EXPECT_EQ(s.seed, 7u);
  EXPECT_EQ(s.duration_s, 2.5);
  EXPECT_EQ(s.world.led[0].frequency_hz, 11000.0);
  EXPECT_EQ(s.world.led[1].frequency_hz, 17000.0);             // the absent carrier follows
  EXPECT_EQ(s.world.trajectory.kind, TrajectoryKind::Raster);  // unquoted text: a string
  EXPECT_EQ(s.world.trajectory.center, Eigen::Vector3d(0.1, 0, 0));
  EXPECT_FALSE(s.chain.synth.noise.enabled);
  EXPECT_EQ(s.source_toml, kMinimal);  // the file as read, overrides recorded by the caller
}

TEST(ScenarioTest, OverrideCanAddTheSecondLed) {
  const Scenario s =
      parse_scenario(kMinimal, "t.toml", {"led.1.frequency_hz=5000", "led.1.position_m=[1, 0, 2]"});
  EXPECT_EQ(s.world.led[1].frequency_hz, 5000.0);
  EXPECT_TRUE(s.world.led[1].lit);
}

TEST(ScenarioTest, BadOverridesAreScenarioErrors) {
  EXPECT_CONTAINS(error_of(kMinimal, {"chain.lockin.lpf_hs=50"}),
                  "--set 'chain.lockin.lpf_hs=50': unknown key 'chain.lockin.lpf_hs': did you "
                  "mean 'chain.lockin.lpf_hz'?");
  EXPECT_CONTAINS(error_of(kMinimal, {"scenario.seed"}), "expected key.path=value");
  EXPECT_CONTAINS(error_of(kMinimal, {"scenario.seed="}), "no value after '='");
  const std::string t = error_of(kMinimal, {"trajectory.kind=circle", "trajectory.radius_m=big"});
  EXPECT_CONTAINS(t,
                  "--set 'trajectory.radius_m=big': expected a number for "
                  "trajectory.radius_m, got a string");
  EXPECT_CONTAINS(error_of(kMinimal, {"led.0.frequency_hz=250000"}), "Nyquist");
}

// ---------------------------------------------------------------------------------------------
// Keys and documentation

TEST(ScenarioTest, ScenarioKeysListEveryDocumentedKeyOnceWithLedsExpanded) {
  const auto& keys = scenario_keys();
  const std::set<std::string> unique(keys.begin(), keys.end());
  EXPECT_EQ(unique.size(), keys.size());
  EXPECT_EQ(unique.count("chain.lockin.lpf_hz"), 1u);
  EXPECT_EQ(unique.count("led.0.frequency_hz"), 1u);
  EXPECT_EQ(unique.count("led.1.frequency_hz"), 1u);
  EXPECT_EQ(unique.count("led.N.frequency_hz"), 0u);
  size_t led_keys = 0;
  for (const auto& k : scenario_key_info()) {
    EXPECT_FALSE(k.unit.empty()) << k.key;
    EXPECT_FALSE(k.meaning.empty()) << k.key;
    if (k.key.rfind("led.N.", 0) == 0) ++led_keys;
  }
  EXPECT_EQ(keys.size(), scenario_key_info().size() + led_keys);
}

TEST(ScenarioTest, DocsListEveryKey) {
  std::ifstream f(kRepo / "docs" / "scenarios.md");
  ASSERT_TRUE(f) << "docs/scenarios.md missing";
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string doc = ss.str();
  for (const auto& k : scenario_key_info()) {
    EXPECT_NE(doc.find("`" + k.key + "`"), std::string::npos) << k.key;
  }
}

TEST(ScenarioTest, CommittedSuiteParses) {
  const std::set<std::string> expected = {"xy_table",
                                          "robot",
                                          "lighting_dark",
                                          "lighting_half_light",
                                          "lighting_mains_flicker",
                                          "lighting_fluorescent",
                                          "lighting_daylight",
                                          "edge_fov_exit",
                                          "edge_adc_saturation",
                                          "edge_second_carrier_absent"};
  std::set<std::string> found;
  for (const auto& e : fs::directory_iterator(kRepo / "vectors" / "scenarios")) {
    if (e.path().extension() != ".toml") continue;
    SCOPED_TRACE(e.path().string());
    const Scenario s = load_scenario(e.path().string());
    EXPECT_EQ(s.name, e.path().stem().string());
    EXPECT_FALSE(s.description.empty());
    EXPECT_LE(s.duration_s, 5.0);
    found.insert(s.name);
  }
  for (const auto& n : expected) EXPECT_EQ(found.count(n), 1u) << n;
}

TEST(ScenarioTest, CommittedSuiteMatchesThePaperSetups) {
  const fs::path dir = kRepo / "vectors" / "scenarios";
  const Scenario xy = load_scenario((dir / "xy_table.toml").string());
  EXPECT_EQ(xy.world.led[0].frequency_hz, 17000.0);
  EXPECT_FALSE(xy.world.led[1].lit);
  EXPECT_EQ(xy.world.trajectory.kind, TrajectoryKind::Raster);
  const Scenario robot = load_scenario((dir / "robot.toml").string());
  EXPECT_EQ(robot.world.led[0].frequency_hz, 5000.0);
  EXPECT_EQ(robot.world.led[1].frequency_hz, 11000.0);
  EXPECT_EQ(robot.world.trajectory.kind, TrajectoryKind::Circle);
  const Scenario absent = load_scenario((dir / "edge_second_carrier_absent.toml").string());
  EXPECT_TRUE(absent.world.led[0].lit);
  EXPECT_FALSE(absent.world.led[1].lit);
}

}  // namespace
}  // namespace hc::sim

namespace hc::sim {
namespace {

std::string two_leds(double f0, double f1) {
  std::ostringstream s;
  s << "[[led]]\nfrequency_hz = " << f0 << "\nposition_m = [-0.25, 0, 2]\n"
    << "[[led]]\nfrequency_hz = " << f1 << "\nposition_m = [0.25, 0, 2]\n";
  return s.str();
}

// Carriers the demodulator cannot separate are refused: 1 Hz apart, carrier 0's lock-in passes
// LED 1 at full strength (a 1 Hz beat through its 100 Hz low-pass), and the frames would be
// unflagged nonsense.
TEST(ScenarioCarrierSpacingTest, CarriersOneHertzApartAreRefusedWithTheMinimumSpacing) {
  const std::string e = error_of(two_leds(7000, 7001));
  EXPECT_CONTAINS(e, "t.toml:5:");  // led.1.frequency_hz
  EXPECT_CONTAINS(e, "carriers 7000 and 7001 Hz");
  EXPECT_CONTAINS(e, "a second carrier must be at least");
  EXPECT_CONTAINS(e, "Carrier spacing");
}

TEST(ScenarioCarrierSpacingTest, TheMinimumSpacingIsAcceptedAndJustBelowItIsNot) {
  const Scenario s = parse_scenario(two_leds(5000, 11000), "t.toml");
  const double d = min_carrier_spacing_hz(s.chain, 11000);
  // The bound comes from the lock-in's low-pass: at least its -60 dB point through the
  // band-pass, at most the low-pass alone's (2nd-order Butterworth: fc (1024^2 - 1)^(1/4)).
  EXPECT_GT(d, s.chain.lockin.lpf_hz);
  EXPECT_LT(d, s.chain.lockin.lpf_hz * std::pow(1024.0 * 1024.0 - 1.0, 0.25) * 1.01);
  EXPECT_LE(carrier_crosstalk(s.chain, 11000, 11000 + d).level, kMaxCarrierCrosstalk * 1.0001);
  EXPECT_GT(carrier_crosstalk(s.chain, 11000, 11000 + 0.95 * d).level, kMaxCarrierCrosstalk);
  // A lower lock-in bandwidth separates closer carriers.
  const Scenario narrow =
      parse_scenario(two_leds(5000, 11000), "t.toml", {"chain.lockin.lpf_hz=50"});
  EXPECT_LT(min_carrier_spacing_hz(narrow.chain, 11000), d);
}

TEST(ScenarioCarrierSpacingTest, AThirdHarmonicOnTheOtherCarrierIsRefused) {
  // A 5 kHz square wave has a third of its light at 15 kHz (carrier 1's lock-in sees it at DC),
  // and carrier 0's square reference has its third harmonic on LED 1.
  const std::string e = error_of(two_leds(5000, 15000));
  EXPECT_CONTAINS(e, "carriers 5000 and 15000 Hz cannot be separated");
  EXPECT_CONTAINS(e, "against reference harmonic 3 (15000 Hz) as a beat of 0 Hz");
}

TEST(ScenarioCarrierSpacingTest, ThePapersCarrierPairsAreAccepted) {
  EXPECT_EQ(error_of(two_leds(5000, 11000)), "(no error)");   // the robot's bar
  EXPECT_EQ(error_of(two_leds(11000, 17000)), "(no error)");  // the XY table's two carriers
}

TEST(ScenarioCarrierSpacingTest, AnAbsentSecondLedIsNotChecked) {
  EXPECT_EQ(error_of(two_leds(7000, 7001) + "", {"led.1.lit=false"}), "(no error)");
}

// A waypoint path's own Z sets the firmware's height (center_m does not apply to waypoints).
TEST(ScenarioWaypointHeightTest, FirmwareHeightComesFromThePathsZ) {
  const fs::path dir = fs::temp_directory_path() / ("scenario_z_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::ofstream(dir / "flat.csv") << "t_s,x_m,y_m,z_m,heading_deg\n0,0,0,0.5,0\n1,0.1,0,0.5,0\n";
  std::ofstream(dir / "ramp.csv") << "t_s,x_m,y_m,z_m,heading_deg\n0,0,0,0.5,0\n1,0.1,0,0.6,0\n";
  const std::string led = "[[led]]\nfrequency_hz = 17000\nposition_m = [0, 0, 1.5]\n";
  const auto with = [&](const char* csv, const char* extra) {
    std::ofstream(dir / "w.toml") << led << extra << "[trajectory]\nkind = \"waypoints\"\n"
                                  << "waypoints_csv = \"" << csv << "\"\n";
    return (dir / "w.toml").string();
  };
  EXPECT_EQ(firmware_setup(load_scenario(with("flat.csv", ""))).config.z_um, 1000000);  // 1.5-0.5
  std::string e;
  try {
    load_scenario(with("ramp.csv", ""));
  } catch (const ScenarioError& x) {
    e = x.what();
  }
  EXPECT_CONTAINS(e, "the waypoints' z_m varies from 0.500000 to 0.600000 m");
  EXPECT_CONTAINS(e, "give firmware.z_m");
  EXPECT_EQ(firmware_setup(load_scenario(with("ramp.csv", "[firmware]\nz_m = 0.95\n"))).config.z_um,
            950000);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace hc::sim
