#include "sim/robot_loop.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "sim/frames.hpp"
#include "sim/vector_set.hpp"

using namespace hc::sim::robot;
namespace fs = std::filesystem;

namespace {

const fs::path kRepo = fs::path(__FILE__).parent_path().parent_path().parent_path();

// The Fig. 12 experiment with motion-capture feedback: the 1 m circle in 16 s, heading
// 30 deg sin(2 pi t / 8 s), from rest at the documented offset (docs/robot.md).
RobotScenario fig12(double dx, double dy, double dpsi_deg, double duration_s = 20) {
  RobotScenario r;
  r.name = "test";
  r.origin = "test";
  r.duration_s = duration_s;
  r.settle_s = 8;
  r.reference.heading_amp_deg = 30;
  r.reference.heading_period_s = 8;
  r.reference.start_s = 3;
  r.initial_dx_m = dx;
  r.initial_dy_m = dy;
  r.initial_dpsi_deg = dpsi_deg;
  return r;
}

}  // namespace

TEST(RobotLoopTest, MotionCaptureTracksTheCircleWithSinusoidalHeading) {
  const RobotRun run = run_robot(fig12(0.05, -0.05, 10), nullptr);
  const RobotSummary& s = run.summary;
  EXPECT_EQ(s.frames, 2000u);
  EXPECT_LT(s.track_rms_m, 2e-3);  // tracking with velocity feed-forward: lag of the wheel loops
  EXPECT_LT(s.track_max_m, 3e-3);
  EXPECT_LT(s.heading_max_deg, 0.5);
  // No overshoot: nothing past the reference beyond the steady tracking error.
  EXPECT_LT(s.overshoot[0], 2e-3);
  EXPECT_LT(s.overshoot[1], 2e-3);
  EXPECT_LT(s.overshoot[2], 0.5);
  EXPECT_TRUE(s.bounds_ok);
}

TEST(RobotLoopTest, ClosedLoopStableFromDocumentedOffsets) {
  // docs/robot.md: offsets up to 0.3 m on each axis and 45 deg of heading, any sign.
  const double offsets[][3] = {{0.3, 0.3, 45},   {-0.3, 0.3, -45}, {0.3, -0.3, 0},
                               {-0.3, -0.3, 45}, {0, 0, -45},      {0.1, 0, 0}};
  for (const auto& o : offsets) {
    const RobotRun run = run_robot(fig12(o[0], o[1], o[2]), nullptr);
    const RobotSummary& s = run.summary;
    SCOPED_TRACE("offset " + std::to_string(o[0]) + ", " + std::to_string(o[1]) + ", " +
                 std::to_string(o[2]));
    EXPECT_LT(s.track_max_m, 3e-3);
    EXPECT_LT(s.heading_max_deg, 0.5);
    EXPECT_TRUE(s.bounds_ok);
    EXPECT_LE(s.max_tau, run.scenario.robot.torque_limit_n_m);
  }
}

TEST(RobotLoopTest, CommandsStayWithinTheBoundsAndTheWheelsFollow) {
  const RobotRun run = run_robot(fig12(0.3, -0.3, 45), nullptr);
  const RobotSummary& s = run.summary;
  EXPECT_TRUE(s.bounds_ok);
  for (int i = 0; i < 3; ++i) EXPECT_LE(s.max_r[i], s.bounds.r[i]);
  EXPECT_LE(s.max_wheel_ref, s.bounds.wheel[0]);
  EXPECT_LE(s.max_wheel, 1.05 * s.bounds.wheel[0]);  // the PI loop overshoots its reference little
}

TEST(RobotLoopTest, PathHoldsEveryMillisecond) {
  const RobotRun run = run_robot(fig12(0, 0, 0, 1), nullptr);
  ASSERT_GE(run.path.size(), 1001u);
  EXPECT_EQ(run.path[0][0], 0.0);
  EXPECT_EQ(run.path[1000][0], 1.0);
  EXPECT_DOUBLE_EQ(run.path[0][1], 0.5);  // the circle's first point
}

TEST(RobotLoopTest, BoardFeedbackWithoutABoardIsRefused) {
  RobotScenario r = fig12(0, 0, 0, 1);
  r.feedback = Feedback::Board;
  hc::sim::Scenario s;
  EXPECT_THROW(run_robot(r, &s), hc::sim::ScenarioError);
}

TEST(RobotLoopTest, HyperCubeFeedbackKeepsTheRobotOnTheCircle) {
  // The Fig. 16 scenario, shortened: the bit-exact chain and the firmware core close the loop.
  const RobotScenario r = load_robot_scenario(
      (kRepo / "vectors/robot/fig16_hypercube_loop.toml").string(), {"run.duration_s=5"});
  const hc::sim::Scenario sensor = load_sensor_scenario(r);
  const RobotRun run = run_robot(r, &sensor);
  const RobotSummary& s = run.summary;
  EXPECT_EQ(s.frames, 500u);
  EXPECT_GE(s.hc[0].n, 490u);  // every frame valid once the PLL has locked
  // The robot follows HyperCube's estimate, so its error is HyperCube's slowly varying Eq. 1
  // model error (docs/robot.md): bounded by the estimate's own worst case, about 5 cm.
  EXPECT_LT(s.track_max_m, 0.06);
  EXPECT_TRUE(s.bounds_ok);
}

TEST(RobotLoopTest, VectorSetOfThePathReproducesTheLoopsFrames) {
  const RobotScenario r = load_robot_scenario(
      (kRepo / "vectors/robot/fig16_hypercube_loop.toml").string(), {"run.duration_s=1"});
  const hc::sim::Scenario sensor = load_sensor_scenario(r);
  const RobotRun run = run_robot(r, &sensor);
  const fs::path dir =
      fs::temp_directory_path() / ("robot_loop_test_" + std::to_string(::getpid()));
  hc::sim::generate_vector_set(path_scenario(sensor, run), dir.string(), true);
  const hc::vec::VectorSet set(dir.string());
  const hc::vec::Table t = set.load("frames");
  ASSERT_EQ(t.rows(), run.frames.size());
  const hc::sim::FirmwareSetup f = hc::sim::firmware_setup(sensor);
  for (size_t k = 0; k < t.rows(); ++k) {
    const RobotFrame& rf = run.frames[k];
    EXPECT_EQ(t.at(k, hc::sim::frames_col(0, "flags")), rf.hc_flags) << "frame " << k;
    EXPECT_EQ(f.led_xy_um[0][0] + t.at(k, hc::sim::frames_col(0, "x_um")),
              std::llround(rf.hc_x * 1e6))
        << "frame " << k;
    EXPECT_EQ(f.led_xy_um[0][1] + t.at(k, hc::sim::frames_col(0, "y_um")),
              std::llround(rf.hc_y * 1e6))
        << "frame " << k;
  }
  fs::remove_all(dir);
}
