// The error budget: each source isolated by a paired difference, the terms named and ordered.
#include "sim/budget.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

namespace fs = std::filesystem;
using namespace hc;

namespace {

// A static sensor under one 11 kHz LED in daylight, with an ADC noise of 0.5 LSB.
const char* kStatic = R"(
[scenario]
name = "budget_static"
duration_s = 0.5
seed = 9

[[led]]
frequency_hz = 11000
position_m = [0.1, 0.05, 1.5]

[ambient]
preset = "daylight"

[trajectory]
kind = "static"

[chain.adc]
noise_lsb = 0.5
)";

class BudgetTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("hc_budget_test_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    path_ = (dir_ / "budget_static.toml").string();
    std::ofstream(path_) << kStatic;
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
  std::string path_;
};

}  // namespace

TEST_F(BudgetTest, EverySourceIsListedOnceAndTheSumsComeLast) {
  sim::BudgetOptions o;
  o.work_dir = (dir_ / "runs").string();
  const sim::BudgetReport r = sim::error_budget(path_, o);
  const std::vector<std::string> want = {
      "calibration model", "exact inversion", "demodulator dynamics",
      "ADC quantization",  "shot noise",      "TIA noise",
      "ADC noise",         "ambient light",   "carrier crosstalk",
      "PLL phase jitter",  "sensor tilt",     "height error",
      "root-sum-square",   "full simulation"};
  ASSERT_EQ(r.terms.size(), want.size());
  for (size_t i = 0; i < want.size(); ++i) EXPECT_EQ(r.terms[i].source, want[i]);
  EXPECT_EQ(r.scenario, "budget_static");
}

TEST_F(BudgetTest, StaticSensorHasNoModelOrTiltSpreadButNoiseAndAdcNoise) {
  sim::BudgetOptions o;
  o.work_dir = (dir_ / "runs").string();
  const sim::BudgetReport r = sim::error_budget(path_, o);
  // The exact photocurrents of a sensor that does not move are the same every frame, so the
  // calibration model's error is a constant (a bias) and its spread zero; 1e-12 m: the double
  // rounding of the mean of identical values.
  EXPECT_LT(r.term("calibration model").sigma_x_m, 1e-12);
  EXPECT_LT(r.term("calibration model").sigma_y_m, 1e-12);
  EXPECT_EQ(r.term("sensor tilt").frames, 0u);  // no vibration: not run
  EXPECT_EQ(r.term("carrier crosstalk").frames, 0u);
  EXPECT_GT(r.term("shot noise").sigma_x_m, 0.0);
  EXPECT_GT(r.term("ADC noise").sigma_x_m, 0.0);
  // Noise terms are independent here, so their RSS accounts for the full run's spread; 25 %:
  // 50 frames give each sigma a relative standard error of about 10 %.
  const double rss = r.term("root-sum-square").sigma_x_m;
  const double full = r.term("full simulation").sigma_x_m;
  EXPECT_NEAR(rss, full, 0.25 * full) << "rss " << rss << " full " << full;
}

TEST_F(BudgetTest, AbsentCarrierIsRefused) {
  sim::BudgetOptions o;
  o.carrier = 1;  // the scenario has one LED
  EXPECT_THROW(sim::error_budget(path_, o), sim::ScenarioError);
}
