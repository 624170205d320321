// Accuracy analysis (sim/analyze.hpp): statistics on data with known answers, the percentile
// definition, the autocorrelation of white noise and of an AR(1) process, the recorded-run CSV
// and its errors, and the summary of a generated vector set.
#include "sim/analyze.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <numbers>
#include <random>

#include "sim/frames.hpp"
#include "sim/generate.hpp"
#include "sim/scenario.hpp"
#include "sim/vector_set.hpp"

namespace fs = std::filesystem;
using namespace hc;

namespace {

// Standard normal samples from mt19937_64 (its output is fixed by the standard) through
// Box-Muller written out, so the samples are the same with every standard library
// (std::normal_distribution's algorithm is implementation-defined).
class Gauss {
 public:
  explicit Gauss(uint64_t seed) : g_(seed) {}
  double operator()() {
    const double u1 = (static_cast<double>(g_() >> 11) + 0.5) / 9007199254740992.0;  // (0, 1)
    const double u2 = static_cast<double>(g_() >> 11) / 9007199254740992.0;
    return std::sqrt(-2 * std::log(u1)) * std::cos(2 * std::numbers::pi * u2);
  }

 private:
  std::mt19937_64 g_;
};

// A track on a 10 ms grid with the given residuals around a truth path.
sim::Track track_with_residuals(const std::vector<double>& ex, const std::vector<double>& ey) {
  sim::Track t;
  t.name = "test";
  t.dt_s = 0.01;
  for (size_t i = 0; i < ex.size(); ++i) {
    const double ts = 0.01 * static_cast<double>(i);
    const double xr = 0.3 * std::cos(ts), yr = 0.2 * std::sin(ts);
    t.index.push_back(static_cast<int64_t>(i));
    t.t_s.push_back(ts);
    t.x_ref_m.push_back(xr);
    t.y_ref_m.push_back(yr);
    t.x_m.push_back(xr + ex[i]);
    t.y_m.push_back(yr + ey[i]);
  }
  t.samples = ex.size();
  return t;
}

std::string error_of(const std::string& csv) {
  try {
    sim::parse_recorded_run(csv, "run.csv");
  } catch (const sim::AnalyzeError& e) {
    return e.what();
  }
  return "(no error)";
}

const char* kHeader = "t_s,x_m,y_m,x_ref_m,y_ref_m\n";

}  // namespace

TEST(AnalyzeTest, ConstantOffsetHasZeroSigmaAndExactBias) {
  const sim::Track t =
      track_with_residuals(std::vector<double>(100, 0.003), std::vector<double>(100, -0.004));
  const sim::TrackStats s = sim::analyze_track(t);
  EXPECT_EQ(s.n, 100u);
  // Tolerance: the residual is (ref + 0.003) - ref in double, exact to a few ulps of 0.3 m.
  EXPECT_NEAR(s.x.bias, 0.003, 1e-15);
  EXPECT_NEAR(s.y.bias, -0.004, 1e-15);
  EXPECT_NEAR(s.x.sigma, 0.0, 1e-15);
  EXPECT_NEAR(s.y.sigma, 0.0, 1e-15);
  EXPECT_NEAR(s.mean_error, 0.005, 1e-15);  // hypot(3, 4) mm
  EXPECT_NEAR(s.p95_error, 0.005, 1e-15);
  EXPECT_NEAR(s.max_error, 0.005, 1e-15);
  EXPECT_NEAR(s.rms_error, 0.005, 1e-15);
  EXPECT_TRUE(s.acf_x.r.empty());  // no fluctuation: autocorrelation undefined
  EXPECT_FALSE(s.acf_x.correlation_lag.has_value());
  ASSERT_EQ(s.hist_x.counts.size(), 1u);
  EXPECT_EQ(s.hist_x.counts[0], 100u);
}

TEST(AnalyzeTest, SampleStdUsesNMinusOne) {
  // {2, 4, 4, 4, 5, 5, 7, 9}: mean 5, sum of squares 32, std (N-1) = sqrt(32 / 7).
  const std::vector<double> v = {2, 4, 4, 4, 5, 5, 7, 9};
  EXPECT_DOUBLE_EQ(sim::mean(v), 5.0);
  EXPECT_DOUBLE_EQ(sim::sample_std(v), std::sqrt(32.0 / 7.0));
  EXPECT_DOUBLE_EQ(sim::rms(v), std::sqrt(232.0 / 8.0));
  EXPECT_TRUE(std::isnan(sim::sample_std({1.0})));
  EXPECT_TRUE(std::isnan(sim::mean({})));
}

TEST(AnalyzeTest, SeededGaussianSamplesGiveTheirSigmaAndBias) {
  Gauss g(42);
  const size_t n = 20000;
  std::vector<double> ex(n), ey(n);
  for (size_t i = 0; i < n; ++i) {
    ex[i] = 0.001 + 0.010 * g();    // bias 1 mm, sigma 10 mm (the paper's sigma_X scale)
    ey[i] = -0.002 + 0.0165 * g();  // sigma 16.5 mm (its sigma_Y)
  }
  const sim::TrackStats s = sim::analyze_track(track_with_residuals(ex, ey));
  // Tolerances: 4 standard errors of the estimators, sigma / sqrt(2N) for a standard deviation
  // (0.05 mm and 0.08 mm here) and sigma / sqrt(N) for a mean (0.07 mm, 0.12 mm).
  EXPECT_NEAR(s.x.sigma, 0.010, 4 * 0.010 / std::sqrt(2.0 * n));
  EXPECT_NEAR(s.y.sigma, 0.0165, 4 * 0.0165 / std::sqrt(2.0 * n));
  EXPECT_NEAR(s.x.bias, 0.001, 4 * 0.010 / std::sqrt(double(n)));
  EXPECT_NEAR(s.y.bias, -0.002, 4 * 0.0165 / std::sqrt(double(n)));
  // RMS^2 = bias^2 + sigma^2 (N-1)/N, an identity up to rounding.
  EXPECT_NEAR(s.x.rms * s.x.rms, s.x.bias * s.x.bias + s.x.sigma * s.x.sigma * (n - 1.0) / n,
              1e-15);
  // The histogram holds every sample and its Gaussian holds about N of them (the Gaussian's
  // tails beyond the sample range are not in any bin: a few per mille).
  uint64_t total = 0;
  double gsum = 0;
  for (size_t i = 0; i < s.hist_x.counts.size(); ++i) {
    total += s.hist_x.counts[i];
    gsum += s.hist_x.gaussian[i];
  }
  EXPECT_EQ(total, n);
  EXPECT_NEAR(gsum / n, 1.0, 0.01);
  EXPECT_GE(s.hist_x.counts.size(), 5u);
  EXPECT_LE(s.hist_x.counts.size(), 100u);
}

TEST(AnalyzeTest, PercentileIsNearestRank) {
  const std::vector<double> v = {35, 20, 50, 15, 40};  // sorted: 15 20 35 40 50
  EXPECT_EQ(sim::percentile_nearest_rank(v, 0), 15);
  EXPECT_EQ(sim::percentile_nearest_rank(v, 5), 15);   // ceil(0.25) = 1
  EXPECT_EQ(sim::percentile_nearest_rank(v, 30), 20);  // ceil(1.5) = 2
  EXPECT_EQ(sim::percentile_nearest_rank(v, 40), 20);  // exactly 2: no rounding up to 3
  EXPECT_EQ(sim::percentile_nearest_rank(v, 50), 35);  // ceil(2.5) = 3
  EXPECT_EQ(sim::percentile_nearest_rank(v, 95), 50);  // ceil(4.75) = 5
  EXPECT_EQ(sim::percentile_nearest_rank(v, 100), 50);
  std::vector<double> twenty;
  for (int i = 1; i <= 20; ++i) twenty.push_back(i);
  EXPECT_EQ(sim::percentile_nearest_rank(twenty, 95), 19);  // 95 % of 20 = 19 exactly
  EXPECT_EQ(sim::percentile_nearest_rank(twenty, 96), 20);
  EXPECT_TRUE(std::isnan(sim::percentile_nearest_rank({}, 95)));
}

TEST(AnalyzeTest, WhiteNoiseAutocorrelationVanishesBeyondLagZero) {
  Gauss g(7);
  const size_t n = 10000;
  std::vector<double> v(n);
  std::vector<int64_t> idx(n);
  for (size_t i = 0; i < n; ++i) {
    v[i] = g();
    idx[i] = static_cast<int64_t>(i);
  }
  const sim::Autocorrelation a = sim::autocorrelation(v, idx, 200, 0.01);
  ASSERT_EQ(a.r.size(), 201u);
  EXPECT_DOUBLE_EQ(a.r[0], 1.0);
  EXPECT_DOUBLE_EQ(a.lag_s[200], 2.0);
  EXPECT_DOUBLE_EQ(a.band95, 1.96 / 100.0);
  // r(k) ~ N(0, 1/N) for white noise: every lag within 4.5 / sqrt(N) (a 4.5-sigma bound over 200
  // lags: the chance that a correct estimator exceeds it is ~1e-3; the seed is fixed anyway).
  for (size_t k = 1; k <= 200; ++k) EXPECT_LT(std::abs(a.r[k]), 4.5 / 100.0) << "lag " << k;
  ASSERT_TRUE(a.correlation_lag.has_value());
  EXPECT_EQ(*a.correlation_lag, 1u);
}

TEST(AnalyzeTest, Ar1AutocorrelationIsAPowerOfItsCoefficient) {
  Gauss g(11);
  const size_t n = 40000;
  const double phi = 0.8;
  std::vector<double> v(n);
  std::vector<int64_t> idx(n);
  double x = 0;
  for (size_t i = 0; i < 1000 + n; ++i) {  // 1000 steps of burn-in
    x = phi * x + g();
    if (i >= 1000) {
      v[i - 1000] = x;
      idx[i - 1000] = static_cast<int64_t>(i - 1000);
    }
  }
  const sim::Autocorrelation a = sim::autocorrelation(v, idx, 20, 0.01);
  // Bartlett: var r(k) ~ (1 + phi^2)/(1 - phi^2)/N for small k, sd ~ 0.011 at N = 40000; 5 sd.
  for (size_t k = 0; k <= 10; ++k)
    EXPECT_NEAR(a.r[k], std::pow(phi, double(k)), 0.055) << "lag " << k;
  // 0.8^4 = 0.41 > 1/e = 0.368 > 0.8^5 = 0.33: the correlation time is 5 frames.
  ASSERT_TRUE(a.correlation_lag.has_value());
  EXPECT_EQ(*a.correlation_lag, 5u);
  EXPECT_DOUBLE_EQ(*a.correlation_time_s, 0.05);
}

TEST(AnalyzeTest, AutocorrelationLagsFollowTheGridAcrossExcludedSamples) {
  // +1, -1 alternating on grid 0..9 and 13..22 (3 samples excluded): at lag 1 every counted pair
  // is (+1, -1); counting by position would pair index 9 with 13 (-1, -1) and get it wrong.
  std::vector<double> v;
  std::vector<int64_t> idx;
  for (int64_t i = 0; i < 23; ++i) {
    if (i >= 10 && i < 13) continue;
    idx.push_back(i);
    v.push_back(i % 2 ? -1.0 : 1.0);
  }
  const sim::Autocorrelation a = sim::autocorrelation(v, idx, 3, 0.01);
  // mean = 0 (10 of each sign), sum d^2 = 20. Pairs with both ends used: lag 1: 18, all
  // (+1)(-1); lag 2: 16, all (+1)(+1); lag 3: counted from the definition below.
  EXPECT_DOUBLE_EQ(a.r[0], 1.0);
  EXPECT_DOUBLE_EQ(a.r[1], -18.0 / 20.0);
  EXPECT_DOUBLE_EQ(a.r[2], 16.0 / 20.0);
  int pairs3 = 0;
  for (int64_t i = 0; i + 3 < 23; ++i)
    if ((i < 10 || i >= 13) && (i + 3 < 10 || i + 3 >= 13)) ++pairs3;
  EXPECT_DOUBLE_EQ(a.r[3], -double(pairs3) / 20.0);
}

TEST(AnalyzeTest, HistogramBinsCoverTheRangeWithTheMaximumInTheLastBin) {
  const std::vector<double> v = {0, 1, 2, 3, 4, 5, 6, 7, 8, 10};
  const sim::Histogram h = sim::histogram(v, sim::mean(v), sim::sample_std(v), 5);
  ASSERT_EQ(h.counts.size(), 5u);
  EXPECT_DOUBLE_EQ(h.lo, 0.0);
  EXPECT_DOUBLE_EQ(h.width, 2.0);
  const std::vector<uint64_t> expected = {2, 2, 2, 2, 2};  // [0,2) [2,4) ... [8,10]
  EXPECT_EQ(h.counts, expected);
  EXPECT_DOUBLE_EQ(h.centre(0), 1.0);
  // The Gaussian at the bin nearest the mean is the largest.
  EXPECT_GT(h.gaussian[2], h.gaussian[0]);
  EXPECT_GT(h.gaussian[2], h.gaussian[4]);
}

TEST(AnalyzeTest, RecordedRunIsReadWithCommentsValidColumnAndExtraColumns) {
  const std::string csv =
      "# recorded on the robot, Vicon reference\n"
      "t_s, x_m, y_m, x_ref_m, y_ref_m, valid, heading_rad\n"
      "0.00, 0.101, 0.200, 0.100, 0.200, 1, 0\n"
      "\n"
      "0.01, 0.102, 0.199, 0.100, 0.200, 1, 0\n"
      "# a dropout\n"
      "0.02, 0.000, 0.000, 0.100, 0.200, 0, 0\n"
      "0.03, 0.099, 0.201, 0.100, 0.200, 1, 0\r\n";
  std::vector<std::string> ignored;
  const sim::Track t = sim::parse_recorded_run(csv, "run.csv", &ignored);
  EXPECT_EQ(t.samples, 4u);
  EXPECT_EQ(t.used(), 3u);
  EXPECT_EQ(t.excluded, 1u);
  EXPECT_EQ(t.excluded_by.at("valid=0"), 1u);
  const std::vector<int64_t> idx = {0, 1, 3};  // row numbers: the dropout leaves a hole
  EXPECT_EQ(t.index, idx);
  EXPECT_DOUBLE_EQ(t.dt_s, 0.01);
  EXPECT_DOUBLE_EQ(t.x_m[2], 0.099);
  ASSERT_EQ(ignored.size(), 1u);
  EXPECT_EQ(ignored[0], "heading_rad");
}

TEST(AnalyzeTest, RecordedRunErrorsNameLineColumnAndProblem) {
  EXPECT_EQ(error_of(""),
            "run.csv: no header row (an empty file or only comments); a recorded run starts with "
            "the header t_s,x_m,y_m,x_ref_m,y_ref_m[,valid]");
  EXPECT_EQ(error_of("# only\nt_s,x_m,y_m,x_ref_m\n0,0,0,0\n"),
            "run.csv:2: header lacks column 'y_ref_m' (has t_s,x_m,y_m,x_ref_m; a recorded run "
            "needs t_s,x_m,y_m,x_ref_m,y_ref_m[,valid])");
  EXPECT_EQ(error_of("t_s,x_m,y_m,x_m,x_ref_m,y_ref_m\n"),
            "run.csv:1: header names column 'x_m' twice; keep one of them");
  EXPECT_EQ(error_of(std::string(kHeader) + "0,0,0,0,0\n0.01,0,nan,0,0\n"),
            "run.csv:3: column 3 'y_m': 'nan' is not a finite number; write a number (a row "
            "without an estimate keeps numbers and sets valid=0)");
  EXPECT_EQ(error_of(std::string(kHeader) + "0,0,0,0,0\n0.01,0,0,inf,0\n"),
            "run.csv:3: column 4 'x_ref_m': 'inf' is not a finite number; write a number (a row "
            "without an estimate keeps numbers and sets valid=0)");
  EXPECT_EQ(error_of(std::string(kHeader) + "0,0,0,0,0\n0.01,0,0.5m,0,0\n"),
            "run.csv:3: column 3 'y_m': '0.5m' is not a number");
  EXPECT_EQ(error_of(std::string(kHeader) + "0,0,0,0,0\n0.01,0,,0,0\n"),
            "run.csv:3: column 3 'y_m': empty field");
  EXPECT_EQ(error_of(std::string(kHeader) + "0,0,0,0,0\n0.01,0,0,0\n"),
            "run.csv:3: 4 fields, but the header (line 1) has 5; every row needs one value per "
            "column");
  EXPECT_EQ(error_of(std::string(kHeader) + "0,0,0,0,0\n0,0,0,0,0\n"),
            "run.csv:3: column 1 't_s': 0 is not after the previous row's 0; rows must be in "
            "strictly increasing time");
  EXPECT_EQ(error_of("t_s,x_m,y_m,x_ref_m,y_ref_m,valid\n0,0,0,0,0,1\n0.01,0,0,0,0,2\n"),
            "run.csv:3: column 6 'valid': '2' must be 0 or 1");
  EXPECT_EQ(error_of("t_s,x_m,y_m,x_ref_m,y_ref_m,valid\n0,0,0,0,0,1\n0.01,0,0,0,0,0\n"),
            "run.csv: 1 valid row of 2; the statistics need at least 2 (rows with valid=1)");
  EXPECT_EQ(error_of(kHeader),
            "run.csv: 0 valid rows of 0; the statistics need at least 2 "
            "(rows with valid=1)");
}

TEST(AnalyzeTest, RecordedRunAnalysisGivesTheKnownNumbers) {
  // Four samples with errors (3, 4), (-3, -4), (3, 4), (-3, -4) mm: bias 0, |e| = 5 mm.
  std::string csv = kHeader;
  for (int i = 0; i < 4; ++i) {
    const double s = i % 2 ? -1 : 1;
    csv += std::to_string(0.01 * i) + "," + std::to_string(1 + 0.003 * s) + "," +
           std::to_string(2 + 0.004 * s) + ",1,2\n";
  }
  const sim::Analysis a = sim::analyze_recorded_run(csv, "run.csv", sim::AnalyzeOptions());
  ASSERT_EQ(a.tracks.size(), 1u);
  const sim::TrackStats& s = a.stats[0];
  // Tolerance: the CSV's decimal values (1.003 etc.) and their differences carry ~1e-16 m.
  EXPECT_NEAR(s.x.bias, 0.0, 1e-12);
  EXPECT_NEAR(s.x.sigma, 0.003 * std::sqrt(4.0 / 3.0), 1e-12);
  EXPECT_NEAR(s.mean_error, 0.005, 1e-12);
  EXPECT_NEAR(s.p95_error, 0.005, 1e-12);
  ASSERT_EQ(s.acf_x.r.size(), 4u);          // lags 0..3: the whole span, shorter than 2 s
  EXPECT_NEAR(s.acf_x.r[1], -0.75, 1e-12);  // 3 pairs of -9 over 4 x 9
  const nlohmann::json j = sim::summary_json(a);
  EXPECT_EQ(j["tracks"][0]["name"], "run");
  EXPECT_EQ(j["tracks"][0]["used"], 4);
  EXPECT_NEAR(j["tracks"][0]["error"]["mean_mm"].get<double>(), 5.0, 1e-6);  // rounded to 1 nm
}

namespace {

// frames.csv / truth.csv tables of n frames with carrier 0's (x, y) and flags given.
struct Tables {
  vec::Table frames, truth;
};
Tables tables(const std::vector<int64_t>& x_um, const std::vector<int64_t>& y_um,
              const std::vector<int64_t>& flags) {
  Tables t;
  t.frames.columns = sim::frames_columns();
  t.truth.columns = {"frame", "t_us",         "x_um",      "y_um",
                     "z_um",  "heading_urad", "roll_urad", "pitch_urad"};
  for (size_t i = 0; i < x_um.size(); ++i) {
    std::vector<int64_t> row(t.frames.columns.size(), 0);
    row[t.frames.col("frame")] = static_cast<int64_t>(i);
    row[t.frames.col("c0_flags")] = flags[i];
    row[t.frames.col("c0_x_um")] = x_um[i];
    row[t.frames.col("c0_y_um")] = y_um[i];
    row[t.frames.col("c1_flags")] = fw::kFlagUnlocked;
    t.frames.data.insert(t.frames.data.end(), row.begin(), row.end());
    const int64_t i64 = static_cast<int64_t>(i);
    const std::vector<int64_t> truth = {i64, 5000 + 10000 * i64, 100000 + i64, -50000, 0, 0, 0, 0};
    t.truth.data.insert(t.truth.data.end(), truth.begin(), truth.end());
  }
  return t;
}

}  // namespace

TEST(AnalyzeTest, VectorSetTrackAddsTheLedPositionAndCountsEachFlagBit) {
  // LED at (200000, -100000) um; the firmware's (x, y) is sensor - LED.
  sim::FirmwareSetup setup;
  setup.led_xy_um[0][0] = 200000;
  setup.led_xy_um[0][1] = -100000;
  const int64_t both = fw::kFlagWeak | fw::kFlagUnlocked;
  const Tables t = tables({-100000, -99000, 0, -98000, -97000}, {50000, 50000, 0, 49000, 50000},
                          {0, 0, both, fw::kFlagSaturated, 0});
  const sim::Track tr = sim::vector_set_track(t.frames, t.truth, setup, 0);
  EXPECT_EQ(tr.samples, 5u);
  EXPECT_EQ(tr.used(), 3u);
  EXPECT_EQ(tr.excluded, 2u);
  EXPECT_EQ(tr.excluded_by.at("weak"), 1u);
  EXPECT_EQ(tr.excluded_by.at("unlocked"), 1u);
  EXPECT_EQ(tr.excluded_by.at("saturated"), 1u);
  EXPECT_EQ(tr.excluded_by.size(), 3u);
  const std::vector<int64_t> idx = {0, 1, 4};
  EXPECT_EQ(tr.index, idx);
  EXPECT_DOUBLE_EQ(tr.dt_s, 0.01);
  // Frame 1: estimate (200000 - 99000, -100000 + 50000) um, truth (100001, -50000) um.
  EXPECT_DOUBLE_EQ(tr.x_m[1], 0.101);
  EXPECT_DOUBLE_EQ(tr.y_m[1], -0.05);
  EXPECT_DOUBLE_EQ(tr.x_ref_m[1], 0.100001);
  EXPECT_DOUBLE_EQ(tr.t_s[2], 0.045);
  // Carrier 1 is flagged on every frame: analysing only it is an error naming the counts.
  try {
    sim::analyze_vector_set(t.frames, t.truth, setup, 1, sim::AnalyzeOptions(), "set");
    ADD_FAILURE() << "carrier 1 has no usable frame";
  } catch (const sim::AnalyzeError& e) {
    EXPECT_EQ(std::string(e.what()),
              "set: carrier 1 has 0 of 5 frames with flags == 0 (excluded: unlocked 5); the "
              "statistics need at least 2 (try another --carrier)");
  }
}

TEST(AnalyzeTest, VectorSetTablesThatDoNotLineUpAreRejected) {
  Tables t = tables({0, 0, 0}, {0, 0, 0}, {0, 0, 0});
  t.truth.data[t.truth.columns.size() * 2] = 7;  // truth row 3 claims frame 7
  try {
    sim::vector_set_track(t.frames, t.truth, sim::FirmwareSetup(), 0);
    ADD_FAILURE() << "frame numbers differ";
  } catch (const sim::AnalyzeError& e) {
    EXPECT_EQ(std::string(e.what()),
              "frames.csv row 3 is frame 2 but truth.csv row 3 is frame 7: the set is "
              "inconsistent; regenerate it with `hypercube gen`");
  }
}

namespace {

// The XY table's setup (vectors/scenarios/xy_table.toml) cut to 0.5 s: one 17 kHz LED, the
// second carrier absent.
const char* kXyShort = R"(
[scenario]
name = "xy_short"
description = "one 17 kHz LED 1.5 m ahead, raster, 0.5 s"
duration_s = 0.5
seed = 1

[[led]]
frequency_hz = 17000
offset_ppm = 120
position_m = [0.0, 0.0, 1.5]
axis = [0.0, 0.0, -1.0]
intensity_mw_sr = 60
half_angle_deg = 60

[ambient]
preset = "half_light"

[trajectory]
kind = "raster"
center_m = [0.0, 0.0, 0.0]
boresight = [0.0, 0.0, 1.0]
width_x_m = 0.6
width_y_m = 0.4
rows = 3
speed_m_s = 0.5
)";

}  // namespace

TEST(AnalyzeTest, SummaryOfAGeneratedVectorSetHasTheExpectedFieldsAndCounts) {
  const fs::path root =
      fs::temp_directory_path() / ("hc_analyze_test_" + std::to_string(::getpid()));
  fs::remove_all(root);
  const fs::path dir = root / "xy_short";
  sim::generate_vector_set(sim::parse_scenario(kXyShort, "xy_short.toml"), dir.string(), false);
  const vec::VectorSet set(dir.string());
  const vec::Table frames = set.load("frames");
  const vec::Table truth = set.load("truth");
  const sim::FirmwareSetup fw = sim::firmware_setup_from_json(set.manifest().at("firmware"), "m");
  const sim::Analysis a =
      sim::analyze_vector_set(frames, truth, fw, -1, sim::AnalyzeOptions(), dir.string());
  // What --calibration does, with the set's own configuration: the recomputed frames are
  // frames.csv, row for row, so a re-run's analysis differs only by its coefficients.
  const auto rows = sim::recompute_frames(fw.config, set.load("adc"), frames);
  fs::remove_all(root);
  ASSERT_EQ(rows.size(), frames.rows());
  for (size_t r = 0; r < rows.size(); ++r)
    for (size_t c = 0; c < frames.columns.size(); ++c)
      ASSERT_EQ(rows[r][c], frames.at(r, c)) << "row " << r << " column " << frames.columns[c];
  EXPECT_EQ(frames.rows(), 50u);  // 0.5 s at 100 Hz
  // Carrier 1 has no LED: every frame flagged, so it is skipped with its counts.
  ASSERT_EQ(a.tracks.size(), 1u);
  ASSERT_EQ(a.skipped.size(), 1u);
  EXPECT_EQ(a.tracks[0].carrier, 0);
  EXPECT_EQ(a.skipped[0].carrier, 1);
  EXPECT_EQ(a.skipped[0].excluded, 50u);
  EXPECT_GT(a.skipped[0].excluded_by.at("unlocked"), 0u);
  // Carrier 0: used + excluded = frames, and the exclusions are exactly the flagged frames.
  size_t flagged = 0;
  const size_t fcol = frames.col("c0_flags");
  for (size_t r = 0; r < frames.rows(); ++r) flagged += frames.at(r, fcol) != 0 ? 1 : 0;
  EXPECT_EQ(a.tracks[0].excluded, flagged);
  EXPECT_EQ(a.tracks[0].used() + a.tracks[0].excluded, 50u);
  EXPECT_DOUBLE_EQ(a.tracks[0].dt_s, 0.01);

  const nlohmann::json j = sim::summary_json(a);
  EXPECT_EQ(j["format"], "hypercube-analyze");
  EXPECT_EQ(j["format_version"], 1);
  EXPECT_EQ(j["input"]["kind"], "vector_set");
  EXPECT_EQ(j["input"]["frames_recomputed"], false);
  ASSERT_EQ(j["tracks"].size(), 1u);
  const nlohmann::json& t = j["tracks"][0];
  EXPECT_EQ(t["carrier"], 0);
  EXPECT_EQ(t["samples"], 50);
  EXPECT_EQ(t["used"].get<size_t>(), a.tracks[0].used());
  EXPECT_EQ(t["excluded"].get<size_t>(), flagged);
  for (const char* axis : {"x", "y"})
    for (const char* f : {"bias_mm", "sigma_mm", "rms_mm", "min_mm", "max_mm"})
      EXPECT_TRUE(t[axis][f].is_number()) << axis << "." << f;
  for (const char* f : {"mean_mm", "rms_mm", "median_mm", "p95_mm", "max_mm"})
    EXPECT_TRUE(t["error"][f].is_number()) << f;
  EXPECT_LE(t["error"]["p95_mm"].get<double>(), t["error"]["max_mm"].get<double>());
  EXPECT_EQ(t["autocorrelation"]["x"]["r"].size(), t["autocorrelation"]["lags"].get<size_t>());
  EXPECT_EQ(t["autocorrelation"]["x"]["r"][0], 1.0);
  uint64_t hist_total = 0;
  for (const auto& c : t["histograms"]["y"]["counts"]) hist_total += c.get<uint64_t>();
  EXPECT_EQ(hist_total, a.tracks[0].used());
  EXPECT_EQ(j["skipped"][0]["excluded"], 50);
}
