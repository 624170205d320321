// Calibration of Eq. 1 (sim/calibrate.hpp): the fit of the mean Euclidean error, the held-out
// split, the recorded-CSV and vector-set inputs, calibration files, and every bad input.
#include "sim/calibrate.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "dsp/estimator_ref.hpp"
#include "sim/frames.hpp"
#include "sim/generate.hpp"
#include "sim/scenario.hpp"
#include "sim/vector_set.hpp"

namespace fs = std::filesystem;
using namespace hc;
using sim::CalibrationError;
using sim::CalibrationFitError;

namespace {

// Coefficients that are exact multiples of 2^-24, so their Q7.24 integers are known exactly.
// Shaped like a real sensor's (sim::geometric_calibration: r_phi mostly a2 S_phi, r_psi mostly
// a4 S_psi, small quadratic terms and offsets).
double q24(int64_t raw) {
  return static_cast<double>(raw) / 16777216.0;
}
sim::Eq1Coeffs known_coeffs() {
  sim::Eq1Coeffs c;
  c.phi.a1 = q24(-1234567);
  c.phi.a2 = q24(19876543);
  c.phi.a3 = q24(345678);
  c.phi.a4 = q24(-456789);
  c.phi.b = q24(12345);
  c.psi.a1 = q24(-234567);
  c.psi.a2 = q24(567890);
  c.psi.a3 = q24(2345678);
  c.psi.a4 = q24(20123456);
  c.psi.b = q24(-23456);
  return c;
}

// The point Eq. 1 with `c` predicts at (s_phi, s_psi), Z = z.
sim::CalPoint exact_point(const sim::Eq1Coeffs& c, double s_phi, double s_psi, double z) {
  est::Ratios s;
  s.s_phi = s_phi;
  s.s_psi = s_psi;
  sim::CalPoint p;
  p.s_phi = s_phi;
  p.s_psi = s_psi;
  p.z_m = z;
  p.x_m = -z * est::eq1(c.phi, s);
  p.y_m = -z * est::eq1(c.psi, s);
  return p;
}

// A raster over |S| <= 0.4 (about +-0.4 m at 1.5 m), n points in time order.
std::vector<sim::CalPoint> raster(const sim::Eq1Coeffs& c, size_t n, double z = 1.5) {
  std::vector<sim::CalPoint> pts;
  const size_t rows = 20;
  for (size_t i = 0; i < n; ++i) {
    const double u = static_cast<double>(i % (n / rows)) / static_cast<double>(n / rows - 1);
    const double v = static_cast<double>(i / (n / rows)) / static_cast<double>(rows - 1);
    pts.push_back(exact_point(c, -0.4 + 0.8 * u, -0.4 + 0.8 * v, z));
  }
  return pts;
}

// Uniform [0, 1) and standard normal from mt19937_64, whose output the C++ standard fixes (the
// <random> distributions are not: they differ between standard libraries).
struct Rng {
  std::mt19937_64 g{12345};
  double uniform() { return static_cast<double>(g() >> 11) * 0x1.0p-53; }
  double normal() {
    const double u1 = 1.0 - uniform(), u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
  }
};

std::vector<size_t> all(size_t n) {
  std::vector<size_t> v(n);
  for (size_t i = 0; i < n; ++i) v[i] = i;
  return v;
}

template <typename E, typename F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  }
  return "";
}

void write(const fs::path& p, const std::string& text) {
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f << text;
}

// A recorded CSV of the given points, with a comment and a t_s column.
std::string csv_of(const std::vector<sim::CalPoint>& pts) {
  std::ostringstream s;
  s.precision(17);
  s << "# exported from the motion capture\nt_s,s_phi,s_psi,x_m,y_m,z_m\n";
  for (size_t i = 0; i < pts.size(); ++i) {
    s << static_cast<double>(i) * 0.01 << ',' << pts[i].s_phi << ',' << pts[i].s_psi << ','
      << pts[i].x_m << ',' << pts[i].y_m << ',' << pts[i].z_m << '\n';
  }
  return s.str();
}

class CalibrateTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() /
            ("hc_calibrate_test_" + std::to_string(::getpid()) + "_" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    fs::create_directories(root_);
  }
  void TearDown() override { fs::remove_all(root_); }
  fs::path root_;
};

// ---------------------------------------------------------------------------------------------
// The fit
// ---------------------------------------------------------------------------------------------

TEST_F(CalibrateTest, RecoversKnownCoefficientsFromNoiseFreeData) {
  const sim::Eq1Coeffs truth = known_coeffs();
  const auto pts = raster(truth, 400);
  const sim::FitResult r = sim::fit_mean_euclidean(pts, all(pts.size()));
  // Noise-free data: least squares is already exact up to double rounding; the regressors
  // (S^2, S, 1 on |S| <= 0.4) have a condition number of about 20, so a QR solve in double
  // loses at most ~1e-14 on coefficients of order 1. 1e-10 leaves a wide margin and is still
  // far below half a Q7.24 LSB (3e-8), so the fixed-point integers must come out exactly.
  const double got[10] = {r.coeffs.phi.a1, r.coeffs.phi.a2, r.coeffs.phi.a3, r.coeffs.phi.a4,
                          r.coeffs.phi.b,  r.coeffs.psi.a1, r.coeffs.psi.a2, r.coeffs.psi.a3,
                          r.coeffs.psi.a4, r.coeffs.psi.b};
  const double want[10] = {truth.phi.a1, truth.phi.a2, truth.phi.a3, truth.phi.a4, truth.phi.b,
                           truth.psi.a1, truth.psi.a2, truth.psi.a3, truth.psi.a4, truth.psi.b};
  for (int i = 0; i < 10; ++i) EXPECT_NEAR(got[i], want[i], 1e-10) << "coefficient " << i;
  // The residual is double rounding of metres-sized values (~1e-16 m), far below 1 nm.
  EXPECT_LT(r.mean_m, 1e-9);
  const fw::CarrierCalibration q = sim::coeffs_to_q24(r.coeffs, 0);
  EXPECT_EQ(q.phi.a1, -1234567);
  EXPECT_EQ(q.phi.a2, 19876543);
  EXPECT_EQ(q.phi.a3, 345678);
  EXPECT_EQ(q.phi.a4, -456789);
  EXPECT_EQ(q.phi.b, 12345);
  EXPECT_EQ(q.psi.a1, -234567);
  EXPECT_EQ(q.psi.a2, 567890);
  EXPECT_EQ(q.psi.a3, 2345678);
  EXPECT_EQ(q.psi.a4, 20123456);
  EXPECT_EQ(q.psi.b, -23456);
}

TEST_F(CalibrateTest, BeatsLeastSquaresOnMeanEuclideanErrorWithOutliers) {
  // 2 mm Gaussian noise, and 10 % of the points displaced 5..15 cm in one direction (what a
  // reflection or an occluded marker does): least squares is pulled towards the outliers, the
  // mean Euclidean error is not (it is the paper's objective, and an L1-type one).
  const sim::Eq1Coeffs truth = known_coeffs();
  auto pts = raster(truth, 1000);
  Rng rng;
  for (auto& p : pts) {
    p.x_m += 0.002 * rng.normal();
    p.y_m += 0.002 * rng.normal();
    if (rng.uniform() < 0.1) {
      p.x_m += 0.05 + 0.10 * rng.uniform();
      p.y_m += 0.03 * rng.uniform();
    }
  }
  const sim::FitResult r = sim::fit_mean_euclidean(pts, all(pts.size()));
  EXPECT_TRUE(r.converged);
  const double j_ls = sim::mean_euclidean_error(r.least_squares, pts, all(pts.size()));
  EXPECT_EQ(r.initial_mean_m, j_ls);
  // Not just lower: at least 20 % lower (measured: docs/calibration.md), and the coefficients
  // are nearer the truth: on clean points of the same area the error is several times smaller.
  EXPECT_LT(r.mean_m, 0.8 * j_ls);
  const auto clean = raster(truth, 400);
  const double clean_ls = sim::mean_euclidean_error(r.least_squares, clean, all(clean.size()));
  const double clean_fit = sim::mean_euclidean_error(r.coeffs, clean, all(clean.size()));
  EXPECT_LT(clean_fit, clean_ls / 3);
  EXPECT_LT(clean_fit, 0.002);  // within the 2 mm noise
  std::printf(
      "  mean Euclidean error: least squares %.3f mm, fit %.3f mm (%d iterations); on "
      "clean points %.3f mm, %.3f mm\n",
      1e3 * j_ls, 1e3 * r.mean_m, r.iterations, 1e3 * clean_ls, 1e3 * clean_fit);
}

TEST_F(CalibrateTest, EachIterationLowersTheSmoothedObjectiveSoJRisesByAtMostHalfEps) {
  // IRLS with weights 1/max(e, eps) is the majorise-minimise iteration of the Huber-smoothed J,
  // H = mean(h(e)), e <= h(e) <= e + eps/2, and H never increases: J_k <= J_{k-1} + eps/2.
  const sim::Eq1Coeffs truth = known_coeffs();
  auto pts = raster(truth, 600);
  Rng rng;
  for (auto& p : pts) {
    p.x_m += 0.01 * rng.normal() * rng.normal();  // heavy-tailed (product of two normals)
    p.y_m += 0.01 * rng.normal() * rng.normal();
  }
  sim::FitOptions o;
  std::vector<double> j;
  o.progress = [&](int, double v) { j.push_back(v); };
  const sim::FitResult r = sim::fit_mean_euclidean(pts, all(pts.size()), o);
  ASSERT_EQ(j.size(), static_cast<size_t>(r.iterations));
  double prev = r.initial_mean_m;
  for (double v : j) {
    EXPECT_LE(v, prev + o.eps_m / 2);
    prev = v;
  }
  EXPECT_TRUE(r.converged);
  EXPECT_LT(r.iterations, o.max_iterations);
  EXPECT_LE(r.mean_m, r.initial_mean_m);
}

TEST_F(CalibrateTest, StopsAtMaxIterationsAndSaysItDidNotConverge) {
  auto pts = raster(known_coeffs(), 300);
  Rng rng;
  for (auto& p : pts) p.x_m += 0.01 * rng.normal();
  sim::FitOptions o;
  o.max_iterations = 2;
  const sim::FitResult r = sim::fit_mean_euclidean(pts, all(pts.size()), o);
  EXPECT_EQ(r.iterations, 2);
  EXPECT_FALSE(r.converged);
}

TEST_F(CalibrateTest, TooFewOrCollinearPointsAreFitErrors) {
  const auto pts = raster(known_coeffs(), 400);
  const std::string few = error_of<CalibrationFitError>([&] {
    sim::fit_mean_euclidean(pts, {0, 1, 2, 3, 4, 5, 6, 7, 8});
  });
  EXPECT_NE(few.find("only 9 usable point(s)"), std::string::npos) << few;
  EXPECT_NE(few.find("at least 10"), std::string::npos) << few;
  // A static sensor: the ratios vary by noise only, the reference not at all.
  std::vector<sim::CalPoint> still(50, exact_point(known_coeffs(), 0.1, 0.05, 1.5));
  Rng rng;
  for (size_t i = 0; i < still.size(); ++i) {
    still[i].s_phi += 1e-3 * rng.normal();
    still[i].s_psi += 1e-3 * rng.normal();
    still[i].y_m += 0.02 * static_cast<double>(i) / 49.0;  // moving along Y only is not enough
  }
  const std::string st =
      error_of<CalibrationFitError>([&] { sim::fit_mean_euclidean(still, all(50)); });
  EXPECT_NE(st.find("the reference positions span only 0.0 mm in X and 20.0 mm in Y"),
            std::string::npos)
      << st;
  // One row of the raster: S_psi constant, so a3, a4 and b cannot be told apart.
  std::vector<size_t> row;
  for (size_t i = 0; i < 20; ++i) row.push_back(i);
  const std::string line =
      error_of<CalibrationFitError>([&] { sim::fit_mean_euclidean(pts, row); });
  EXPECT_NE(line.find("rank"), std::string::npos) << line;
}

// ---------------------------------------------------------------------------------------------
// Held-out split and statistics
// ---------------------------------------------------------------------------------------------

TEST_F(CalibrateTest, HoldoutSplitTakesEveryFifthBlockDeterministicallyAndDisjointly) {
  const sim::CalSplit s = sim::holdout_split(1000, 0.2, 50);
  ASSERT_EQ(s.held_out.size(), 200u);
  EXPECT_EQ(s.train.size(), 800u);
  // Blocks 4, 9, 14, 19 of 50 points: 200..249, 450..499, 700..749, 950..999.
  EXPECT_EQ(s.held_out.front(), 200u);
  EXPECT_EQ(s.held_out[49], 249u);
  EXPECT_EQ(s.held_out[50], 450u);
  EXPECT_EQ(s.held_out.back(), 999u);
  std::vector<int> seen(1000, 0);
  for (size_t i : s.train) ++seen[i];
  for (size_t i : s.held_out) ++seen[i];
  for (int c : seen) ASSERT_EQ(c, 1);  // disjoint and covering
  const sim::CalSplit again = sim::holdout_split(1000, 0.2, 50);
  EXPECT_EQ(again.train, s.train);
  EXPECT_EQ(again.held_out, s.held_out);
  EXPECT_TRUE(sim::holdout_split(1000, 0.0, 50).held_out.empty());
  EXPECT_EQ(sim::holdout_split(1000, 0.5, 10).held_out.size(), 500u);
  EXPECT_NE(error_of<CalibrationError>([] { sim::holdout_split(10, 1.0, 5); }).find("[0, 1)"),
            std::string::npos);
  EXPECT_NE(error_of<CalibrationError>([] { sim::holdout_split(10, 0.2, 0); }).find(">= 1"),
            std::string::npos);
}

TEST_F(CalibrateTest, ErrorStatsAreTheDocumentedFigures) {
  // A calibration that is 3 mm off in X and 4 mm in Y on two points, 0 on the other two.
  sim::Eq1Coeffs c = known_coeffs();
  std::vector<sim::CalPoint> pts = {exact_point(c, 0.1, 0.1, 1.5), exact_point(c, 0.2, 0.1, 1.5),
                                    exact_point(c, 0.1, 0.2, 1.5), exact_point(c, 0.2, 0.2, 1.5)};
  pts[0].x_m -= 0.003;
  pts[0].y_m -= 0.004;
  pts[1].x_m += 0.003;
  pts[1].y_m += 0.004;
  const sim::ErrorStats s = sim::error_stats(c, pts, all(4));
  EXPECT_EQ(s.points, 4u);
  // Double arithmetic on metre-sized values: 1e-12 m is a billion times below the figures.
  EXPECT_NEAR(s.mean_m, 0.0025, 1e-12);                 // (5 + 5 + 0 + 0) / 4 mm
  EXPECT_NEAR(s.rms_m, std::sqrt(0.5) * 0.005, 1e-12);  // sqrt((25 + 25) / 4) mm
  EXPECT_NEAR(s.max_m, 0.005, 1e-12);
  EXPECT_NEAR(s.bias_x_m, 0.0, 1e-12);
  EXPECT_NEAR(s.sigma_x_m, std::sqrt(18e-6 / 3), 1e-12);  // sample standard deviation (n - 1)
  EXPECT_NEAR(s.sigma_y_m, std::sqrt(32e-6 / 3), 1e-12);
  const sim::ErrorStats none = sim::error_stats(c, pts, {});
  EXPECT_EQ(none.points, 0u);
  EXPECT_TRUE(std::isnan(none.mean_m));
}

// ---------------------------------------------------------------------------------------------
// Recorded CSV
// ---------------------------------------------------------------------------------------------

TEST_F(CalibrateTest, RecordedCsvReadsCommentsOptionalColumnsAndCarriers) {
  const std::string text =
      "# Vicon export, LED 1 at the origin\r\n"
      "\r\n"
      "frame_id, t_s, carrier, s_phi, s_psi, x_m, y_m\r\n"
      "7, 0.00, 0, 0.125, -0.25, 0.1875, 0.375\r\n"
      "# a comment between rows\r\n"
      "8, 0.01, 1, +1e-1, 0, -0.15, 0\r\n"
      "9, 0.02, 0, -0.5, 0.5, 0.75, -0.75\r\n";
  const sim::CalInput in = sim::parse_recorded_csv(text, "rec.csv", 2.0);
  EXPECT_EQ(in.kind, "recorded-csv");
  EXPECT_EQ(in.rows, 3u);
  EXPECT_EQ(in.z_um, 2000000);
  ASSERT_EQ(in.carriers.size(), 2u);
  EXPECT_EQ(in.carriers[0].carrier, 0);
  ASSERT_EQ(in.carriers[0].points.size(), 2u);
  EXPECT_EQ(in.carriers[0].points[1].s_phi, -0.5);
  EXPECT_EQ(in.carriers[0].points[0].y_m, 0.375);
  EXPECT_EQ(in.carriers[0].points[0].z_m, 2.0);
  EXPECT_EQ(in.carriers[1].carrier, 1);
  EXPECT_EQ(in.carriers[1].points[0].s_phi, 0.1);
  // Per-row z_m: used per point, and its mean is the file's Z.
  const sim::CalInput z = sim::parse_recorded_csv(
      "s_phi,s_psi,x_m,y_m,z_m\n0,0,0,0,1.5\n0.1,0,0,0,1.7\n", "z.csv", std::nullopt);
  EXPECT_EQ(z.carriers[0].points[1].z_m, 1.7);
  EXPECT_EQ(z.z_um, 1600000);
}

TEST_F(CalibrateTest, RecordedCsvBadInputNamesFileLineAndColumn) {
  auto err = [](const std::string& text, std::optional<double> z = 1.5) {
    return error_of<CalibrationError>([&] { sim::parse_recorded_csv(text, "rec.csv", z); });
  };
  auto has = [](const std::string& msg, const std::string& part) {
    return msg.find(part) != std::string::npos;
  };
  std::string m = err("# c\ns_phi,s_psi,y_m\n0,0,0\n");
  EXPECT_TRUE(has(m, "rec.csv:2: missing column 'x_m'")) << m;
  EXPECT_TRUE(has(m, "the header names: s_phi, s_psi, y_m")) << m;
  m = err("s_phi,s_psi,x_m,y_m\n0,0,0,0\n0.1,0.2,nan,0\n");
  EXPECT_TRUE(has(m, "rec.csv:3: column 'x_m': 'nan' is not a finite number")) << m;
  m = err("s_phi,s_psi,x_m,y_m\n0,inf,0,0\n");
  EXPECT_TRUE(has(m, "rec.csv:2: column 's_psi': 'inf' is not a finite number")) << m;
  m = err("s_phi,s_psi,x_m,y_m\n0,0,0,0\n0,0,0.1m,0\n");
  EXPECT_TRUE(has(m, "rec.csv:3: column 'x_m': '0.1m' is not a number")) << m;
  m = err("s_phi,s_psi,x_m,y_m\n0,0,,0\n");
  EXPECT_TRUE(has(m, "rec.csv:2: column 'x_m': '' is not a number")) << m;
  m = err("s_phi,s_psi,x_m,y_m\n0,0,0\n");
  EXPECT_TRUE(has(m, "rec.csv:2: 3 field(s), the header has 4")) << m;
  m = err("s_phi,s_psi,x_m,y_m\n536870912,0,0,0\n");
  EXPECT_TRUE(has(m, "rec.csv:2: column 's_phi': 536870912 is outside [-1, 1]")) << m;
  m = err("s_phi,s_psi,x_m,y_m\n0,0,0,0\n", std::nullopt);
  EXPECT_TRUE(has(m, "no z_m column")) << m;
  EXPECT_TRUE(has(m, "--z-m")) << m;
  m = err("s_phi,s_psi,x_m,y_m,z_m\n0,0,0,0,-1.5\n", std::nullopt);
  EXPECT_TRUE(has(m, "rec.csv:2: column 'z_m': -1.5 is not > 0")) << m;
  m = err("s_phi,s_psi,x_m,y_m,carrier\n0,0,0,0,2\n");
  EXPECT_TRUE(has(m, "rec.csv:2: column 'carrier': 2 is not a carrier number")) << m;
  m = err("t_s,s_phi,s_psi,x_m,y_m\n0.5,0,0,0,0\n0.4,0,0,0,0\n");
  EXPECT_TRUE(has(m, "rec.csv:3: column 't_s': 0.4 is earlier")) << m;
  m = err("s_phi,s_psi,x_m,x_m,y_m\n");
  EXPECT_TRUE(has(m, "column 'x_m' appears twice")) << m;
  m = err("# only comments\n\n");
  EXPECT_TRUE(has(m, "rec.csv: no header line")) << m;
  m = err("s_phi,s_psi,x_m,y_m\n", -2.0);
  EXPECT_TRUE(has(m, "--z-m -2")) << m;
}

TEST_F(CalibrateTest, RecordedCsvWithTooFewPointsIsAFitErrorNamingTheCarrier) {
  const auto pts = raster(known_coeffs(), 400);
  const sim::CalInput in = sim::parse_recorded_csv(
      csv_of(std::vector<sim::CalPoint>(pts.begin(), pts.begin() + 12)), "few.csv", std::nullopt);
  ASSERT_EQ(in.carriers.size(), 1u);
  // 12 points, blocks of 5: block 4 (points 20..) does not exist, so all 12 train; with 0.5 held
  // out only 7 are left to train on.
  const std::string m = error_of<CalibrationFitError>(
      [&] { sim::calibrate_carrier(in.carriers[0], in.z_um, 0.5, 5); });
  EXPECT_NE(m.find("carrier 0 (12 points, 7 for training): only 7 usable point(s)"),
            std::string::npos)
      << m;
}

TEST_F(CalibrateTest, RecordedCsvFitMatchesTheDirectFit) {
  const sim::Eq1Coeffs truth = known_coeffs();
  const auto pts = raster(truth, 500);
  const sim::CalInput in = sim::parse_recorded_csv(csv_of(pts), "rec.csv", std::nullopt);
  ASSERT_EQ(in.carriers.size(), 1u);
  const sim::CarrierCalibrationFit f = sim::calibrate_carrier(in.carriers[0], in.z_um, 0.2, 50);
  EXPECT_EQ(f.train.points, 400u);
  EXPECT_EQ(f.held_out.points, 100u);
  EXPECT_EQ(f.q24.phi.a2, 19876543);
  EXPECT_EQ(f.q24.psi.a4, 20123456);
  EXPECT_LT(f.held_out.max_m, 1e-9);  // noise-free: the held-out part is predicted exactly too
}

// ---------------------------------------------------------------------------------------------
// Calibration files
// ---------------------------------------------------------------------------------------------

sim::CalibrationFile noisy_calibration() {
  auto pts = raster(known_coeffs(), 800);
  Rng rng;
  for (auto& p : pts) {
    p.x_m += 0.003 * rng.normal();
    p.y_m += 0.003 * rng.normal();
  }
  sim::CalData d;
  d.carrier = 1;
  d.points = pts;
  d.excluded = 3;
  sim::CalibrationFile f;
  f.z_um = 1500000;
  f.source = {{"kind", "test"}};
  f.carriers.push_back(sim::calibrate_carrier(d, f.z_um, 0.2, 50));
  return f;
}

TEST_F(CalibrateTest, CalibrationFileRoundTripIsExact) {
  const sim::CalibrationFile f = noisy_calibration();
  const fs::path p = root_ / "cal.json";
  write(p, sim::calibration_to_json(f).dump(2) + "\n");
  const sim::CalibrationFile g = sim::load_calibration_file(p.string());
  EXPECT_EQ(g.format_version, 1);
  EXPECT_EQ(g.z_um, 1500000);
  EXPECT_EQ(g.source, f.source);
  ASSERT_EQ(g.carriers.size(), 1u);
  const auto& a = f.carriers[0];
  const auto& b = g.carriers[0];
  EXPECT_EQ(b.carrier, 1);
  EXPECT_EQ(b.q24.phi.a1, a.q24.phi.a1);
  EXPECT_EQ(b.q24.phi.a2, a.q24.phi.a2);
  EXPECT_EQ(b.q24.phi.a3, a.q24.phi.a3);
  EXPECT_EQ(b.q24.phi.a4, a.q24.phi.a4);
  EXPECT_EQ(b.q24.phi.b, a.q24.phi.b);
  EXPECT_EQ(b.q24.psi.a1, a.q24.psi.a1);
  EXPECT_EQ(b.q24.psi.a2, a.q24.psi.a2);
  EXPECT_EQ(b.q24.psi.a3, a.q24.psi.a3);
  EXPECT_EQ(b.q24.psi.a4, a.q24.psi.a4);
  EXPECT_EQ(b.q24.psi.b, a.q24.psi.b);
  // Doubles too: nlohmann-json writes the shortest decimal that reads back to the same double.
  EXPECT_EQ(b.coeffs.phi.a2, a.coeffs.phi.a2);
  EXPECT_EQ(b.coeffs.psi.b, a.coeffs.psi.b);
  EXPECT_EQ(b.method, "irls-mean-euclidean");
  EXPECT_EQ(b.iterations, a.iterations);
  EXPECT_EQ(b.excluded, 3u);
  EXPECT_EQ(b.held_out.points, 150u);  // 16 blocks of 50: blocks 4, 9 and 14
  EXPECT_EQ(b.held_out.sigma_x_m, a.held_out.sigma_x_m);
  EXPECT_EQ(b.ls_train.mean_m, a.ls_train.mean_m);
  // Written again, the same bytes.
  EXPECT_EQ(sim::calibration_to_json(g).dump(2), sim::calibration_to_json(f).dump(2));
}

TEST_F(CalibrateTest, CalibrationFileBadInputGivesSpecificErrors) {
  const nlohmann::json good = sim::calibration_to_json(noisy_calibration());
  auto err = [&](const nlohmann::json& j) {
    const fs::path p = root_ / "bad.json";
    write(p, j.dump());
    return error_of<CalibrationError>([&] { sim::load_calibration_file(p.string()); });
  };
  auto has = [](const std::string& msg, const std::string& part) {
    return msg.find(part) != std::string::npos;
  };
  nlohmann::json j = good;
  j["format_version"] = 2;
  std::string m = err(j);
  EXPECT_TRUE(has(m, "format_version 2 is not supported (this build reads 1)")) << m;
  j = good;
  j["format"] = "hypercube-vector-set";
  m = err(j);
  EXPECT_TRUE(has(m, "not a HyperCube calibration file")) << m;
  j = good;
  j["carriers"][0]["psi"].erase("a3");
  m = err(j);
  EXPECT_TRUE(has(m, "missing field carriers[0].psi.a3")) << m;
  j = good;
  j["carriers"][0]["q24"]["phi"][1] = j["carriers"][0]["q24"]["phi"][1].get<int64_t>() + 1;
  m = err(j);
  EXPECT_TRUE(has(m, "carriers[0].q24.phi[1] = ")) << m;
  EXPECT_TRUE(has(m, "disagree")) << m;
  j = good;
  j["carriers"][0]["q24"]["psi"][4] = int64_t{1} << 31;
  m = err(j);
  EXPECT_TRUE(has(m, "carriers[0].q24.psi[4] = 2147483648 overflows")) << m;
  j = good;
  j["carriers"][0]["phi"]["a1"] = 200.0;
  j["carriers"][0]["q24"]["phi"][0] = est::coeff_raw_q24(200.0);
  m = err(j);
  EXPECT_TRUE(has(m, "overflows")) << m;
  j = good;
  j["carriers"][0]["phi"]["b"] = "0.1";
  m = err(j);
  EXPECT_TRUE(has(m, "carriers[0].phi.b must be a number")) << m;
  j = good;
  j["carriers"].push_back(good["carriers"][0]);
  m = err(j);
  EXPECT_TRUE(has(m, "carriers[1]: carrier 1 appears twice")) << m;
  j = good;
  j["z_um"] = 2000000000;  // 2 km: the coefficients times Z could overflow int32 um
  m = err(j);
  EXPECT_TRUE(has(m, "the firmware would refuse")) << m;
  j = good;
  j.erase("carriers");
  m = err(j);
  EXPECT_TRUE(has(m, "missing field .carriers")) << m;
  const fs::path p = root_ / "not.json";
  write(p, "{\"format\": ");
  m = error_of<CalibrationError>([&] { sim::load_calibration_file(p.string()); });
  EXPECT_TRUE(has(m, "not.json: not a JSON calibration file")) << m;
  m = error_of<CalibrationError>([&] { sim::load_calibration_file((root_ / "none").string()); });
  EXPECT_TRUE(has(m, "cannot open")) << m;
}

TEST_F(CalibrateTest, CoefficientsOverflowingQ724AreRefused) {
  // Targets 200 times larger than the ratios can give: a2 = -200 does not fit [-128, 128).
  std::vector<sim::CalPoint> pts = raster(known_coeffs(), 200);
  for (auto& p : pts) p.x_m = 200.0 * p.s_phi * p.z_m;
  sim::CalData d;
  d.points = pts;
  const std::string m =
      error_of<CalibrationFitError>([&] { sim::calibrate_carrier(d, 1500000, 0.2, 10); });
  EXPECT_NE(m.find("carrier 0 phi a2 = -"), std::string::npos) << m;
  EXPECT_NE(m.find("does not fit the firmware's Q7.24 range"), std::string::npos) << m;
}

TEST_F(CalibrateTest, ConfigurationTheFirmwareRefusesWithThatZIsAFitError) {
  // Fine coefficients (sum of |.| about 2.6), but Z = 1000 m: 2.6 km > int32 um.
  sim::CalData d;
  d.points = raster(known_coeffs(), 200, 1000.0);
  const std::string m =
      error_of<CalibrationFitError>([&] { sim::calibrate_carrier(d, 1000000000, 0.2, 10); });
  EXPECT_NE(m.find("the firmware would refuse this calibration"), std::string::npos) << m;
  EXPECT_NE(m.find("Z = 1000000000 um"), std::string::npos) << m;
}

TEST_F(CalibrateTest, RangeCheckJudgesOnlyTheFittedCarrier) {
  // Coefficients a tenth of a real sensor's (sum of |.| about 0.26) at Z = 1500 m: |X| + |Y| <=
  // 390 m, fine; the other carrier's default identity calibration (sum 2, 3000 m) is not part of
  // the file and must not make the check fail.
  sim::Eq1Coeffs small = known_coeffs();
  for (double* v : {&small.phi.a1, &small.phi.a2, &small.phi.a3, &small.phi.a4, &small.phi.b,
                    &small.psi.a1, &small.psi.a2, &small.psi.a3, &small.psi.a4, &small.psi.b}) {
    *v /= 10;
  }
  sim::CalData d;
  d.carrier = 1;
  d.points = raster(small, 200, 1500.0);
  sim::CalibrationFile f;
  f.z_um = 1500000000;
  f.carriers.push_back(sim::calibrate_carrier(d, f.z_um, 0.2, 10));
  const sim::CalibrationFile g = sim::calibration_from_json(sim::calibration_to_json(f), "mem");
  EXPECT_EQ(g.carriers[0].q24.phi.a2, f.carriers[0].q24.phi.a2);
}

TEST_F(CalibrateTest, ApplyCalibrationSetsOnlyTheFileCarriers) {
  const sim::CalibrationFile f = noisy_calibration();  // carrier 1
  fw::PipelineConfig cfg = fw::default_config();
  const fw::PipelineConfig before = cfg;
  sim::apply_calibration(f, cfg);
  EXPECT_EQ(cfg.cal[1].phi.a2, f.carriers[0].q24.phi.a2);
  EXPECT_EQ(cfg.cal[1].psi.b, f.carriers[0].q24.psi.b);
  EXPECT_EQ(cfg.cal[0].phi.a2, before.cal[0].phi.a2);
  EXPECT_EQ(cfg.z_um, before.z_um);
  fw::PipelineConfig high = fw::default_config();
  high.z_um = 2000000000;
  const std::string m = error_of<CalibrationError>([&] { sim::apply_calibration(f, high); });
  EXPECT_NE(m.find("could make |X| + |Y| exceed"), std::string::npos) << m;
  EXPECT_EQ(high.cal[1].phi.a2, fw::default_config().cal[1].phi.a2);  // unchanged on error
}

// ---------------------------------------------------------------------------------------------
// A generated vector set
// ---------------------------------------------------------------------------------------------

const char* kTable = R"(
[scenario]
name = "cal_table"
description = "XY table raster, 17 kHz LED 1.5 m above, 1.2 s"
duration_s = 1.2
seed = 3

[[led]]
frequency_hz = 17000
position_m = [0.0, 0.0, 1.5]
axis = [0.0, 0.0, -1.0]

[ambient]
preset = "half_light"

[trajectory]
kind = "raster"
center_m = [0.0, 0.0, 0.0]
boresight = [0.0, 0.0, 1.0]
width_x_m = 0.4
width_y_m = 0.2
rows = 3
speed_m_s = 0.5
)";

TEST_F(CalibrateTest, CalibratesAGeneratedVectorSetBetterThanItsGeometricCalibration) {
  const fs::path dir = root_ / "set";
  sim::generate_vector_set(sim::parse_scenario(kTable, "cal_table.toml"), dir.string(), false);
  const vec::VectorSet set(dir.string());
  const sim::CalInput in = sim::calibration_input_from_vector_set(set);
  EXPECT_EQ(in.kind, "vector-set");
  EXPECT_EQ(in.rows, 120u);
  EXPECT_EQ(in.z_um, 1500000);
  ASSERT_EQ(in.carriers.size(), 2u);
  // Carrier 0 (17 kHz) is lit; carrier 1 has no LED: every frame flagged and excluded.
  const sim::CalData& c0 = in.carriers[0];
  EXPECT_EQ(c0.points.size() + c0.excluded, 120u);
  EXPECT_GE(c0.points.size(), 80u);
  EXPECT_EQ(in.carriers[1].points.size(), 0u);
  EXPECT_EQ(in.carriers[1].excluded, 120u);
  const sim::CarrierCalibrationFit f = sim::calibrate_carrier(c0, in.z_um, 0.2, 20);
  // The fitted calibration must do better than the firmware's own (geometric) one on the
  // training points it was fitted to, and better than a few cm everywhere.
  const sim::Eq1Coeffs geo = sim::geometric_calibration(20.0);
  const double j_geo = sim::mean_euclidean_error(
      geo, c0.points, sim::holdout_split(c0.points.size(), 0.2, 20).train);
  EXPECT_LE(f.train.mean_m, j_geo);
  EXPECT_LT(f.train.mean_m, 0.02);
  EXPECT_GT(f.held_out.points, 0u);
  EXPECT_LT(f.held_out.max_m, 0.1);
}

const char* kRobot = R"(
[scenario]
name = "cal_robot"
description = "robot: two LEDs 0.5 m apart at 2 m, circle, heading +-20 deg, 2 s"
duration_s = 2.0
seed = 4

[[led]]
frequency_hz = 5000
position_m = [-0.25, 0.0, 2.0]
axis = [0.0, 0.0, -1.0]

[[led]]
frequency_hz = 11000
position_m = [0.25, 0.0, 2.0]
axis = [0.0, 0.0, -1.0]

[ambient]
preset = "half_light"

[trajectory]
kind = "circle"
center_m = [0.0, 0.0, 0.0]
boresight = [0.0, 0.0, 1.0]
radius_m = 0.5
period_s = 8.0
heading_amp_deg = 20
heading_period_s = 2.0
)";

TEST_F(CalibrateTest, VectorSetTargetsAreTheOffsetFromEachLedInTheRotatingSensorFrame) {
  // Two LEDs at x = -+0.25 m and a heading swinging +-20 deg: a target taken in world axes, or
  // from the wrong LED, would be off by up to 0.5 m sin(20 deg) = 17 cm or 0.5 m; in the sensor
  // frame from the right LED, Eq. 1 fits the set to about a centimetre (docs/calibration.md).
  const fs::path dir = root_ / "robot";
  sim::generate_vector_set(sim::parse_scenario(kRobot, "cal_robot.toml"), dir.string(), false);
  const sim::CalInput in = sim::calibration_input_from_vector_set(vec::VectorSet(dir.string()));
  EXPECT_EQ(in.z_um, 2000000);
  ASSERT_EQ(in.carriers.size(), 2u);
  for (const sim::CalData& d : in.carriers) {
    ASSERT_GE(d.points.size(), 150u) << "carrier " << d.carrier;
    const sim::CarrierCalibrationFit f = sim::calibrate_carrier(d, in.z_um, 0.2, 20);
    EXPECT_LT(f.train.mean_m, 0.03) << "carrier " << d.carrier;
    EXPECT_LT(f.held_out.mean_m, 0.03) << "carrier " << d.carrier;
  }
}

TEST_F(CalibrateTest, FirmwareCoreWithTheFileReproducesTheDoubleFitToAMicrometre) {
  // The calibration file applied to the firmware core (sim::recompute_frames on the set's ADC
  // codes) must give what the double fit predicts: per axis, Q7.24 rounding of 5 coefficients
  // (<= 5 2^-25 = 1.5e-7 in r, times Z = 2 m: 0.3 um) plus the core's rounding to whole um
  // (0.5 um) stays below 1 um.
  const fs::path dir = root_ / "robot";
  sim::generate_vector_set(sim::parse_scenario(kRobot, "cal_robot.toml"), dir.string(), false);
  const vec::VectorSet set(dir.string());
  const sim::CalInput in = sim::calibration_input_from_vector_set(set);
  sim::CalibrationFile file;
  file.z_um = in.z_um;
  for (const sim::CalData& d : in.carriers) {
    file.carriers.push_back(sim::calibrate_carrier(d, in.z_um, 0.2, 20));
  }
  sim::FirmwareSetup fws = sim::firmware_setup_from_json(set.manifest()["firmware"], "manifest");
  sim::apply_calibration(file, fws.config);
  const vec::Table frames = set.load("frames");
  const auto rows = sim::recompute_frames(fws.config, set.load("adc"), frames);
  ASSERT_EQ(rows.size(), frames.rows());
  size_t compared = 0;
  for (const sim::CarrierCalibrationFit& c : file.carriers) {
    const int k = c.carrier;
    for (const auto& row : rows) {
      if (row[sim::frames_col(k, "flags")] != 0) continue;
      est::Ratios s;
      s.s_phi = static_cast<double>(row[sim::frames_col(k, "s_phi_q29")]) / 536870912.0;
      s.s_psi = static_cast<double>(row[sim::frames_col(k, "s_psi_q29")]) / 536870912.0;
      const double xs = -2e6 * est::eq1(c.coeffs.phi, s), ys = -2e6 * est::eq1(c.coeffs.psi, s);
      EXPECT_LE(std::fabs(static_cast<double>(row[sim::frames_col(k, "xs_um")]) - xs), 1.0);
      EXPECT_LE(std::fabs(static_cast<double>(row[sim::frames_col(k, "ys_um")]) - ys), 1.0);
      ++compared;
    }
  }
  EXPECT_GE(compared, 300u);
}

}  // namespace
