#include "sim/robot_scenario.hpp"

#include <gtest/gtest.h>

#include <string>

using namespace hc::sim::robot;
using hc::sim::ScenarioError;

namespace {

std::string error_of(const std::string& text, const std::vector<std::string>& ov = {}) {
  try {
    parse_robot_scenario(text, "dir/r.toml", ov);
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "";
}

const char* const kMinimal = "[sensor]\nscenario = \"../accuracy/paper_robot.toml\"\n";

}  // namespace

TEST(RobotScenarioTest, MinimalFileTakesTheDefaults) {
  const RobotScenario s = parse_robot_scenario(kMinimal, "dir/r.toml");
  EXPECT_EQ(s.name, "r");
  EXPECT_EQ(s.feedback, Feedback::MotionCapture);
  EXPECT_EQ(s.sensor_scenario, "accuracy/paper_robot.toml");  // from the file's folder
  EXPECT_EQ(s.latency_ms, 2);
  EXPECT_EQ(s.reference.radius_m, 0.5);
}

TEST(RobotScenarioTest, EveryKeyIsRead) {
  const RobotScenario s = parse_robot_scenario(std::string(kMinimal) +
                                                   "[run]\nfeedback = \"hypercube\"\n"
                                                   "duration_s = 3\n"
                                                   "[control.heading]\na1 = 7\n"
                                                   "[reference]\ncenter_m = [1, 2]\n"
                                                   "[initial]\noffset_m = [0.1, -0.2]\n",
                                               "dir/r.toml");
  EXPECT_EQ(s.feedback, Feedback::HyperCube);
  EXPECT_EQ(s.duration_s, 3);
  EXPECT_EQ(s.control.axis[2].a1, 7);
  EXPECT_EQ(s.reference.center_y_m, 2);
  EXPECT_EQ(s.initial_dy_m, -0.2);
}

TEST(RobotScenarioTest, UnknownKeyNamesTheClosestOne) {
  const std::string e = error_of(std::string(kMinimal) + "[reference]\nradius = 1\n");
  EXPECT_NE(e.find("dir/r.toml:4:1"), std::string::npos) << e;
  EXPECT_NE(e.find("did you mean 'reference.radius_m'"), std::string::npos) << e;
}

TEST(RobotScenarioTest, BadValuesAreNamedWithTheirPlace) {
  EXPECT_NE(error_of(std::string(kMinimal) + "[run]\nfeedback = \"vicon\"\n")
                .find("dir/r.toml:4:12: run.feedback must be one of"),
            std::string::npos);
  EXPECT_NE(
      error_of(std::string(kMinimal) + "[robot]\nmass_kg = -1\n").find("robot.mass_kg must be"),
      std::string::npos);
  EXPECT_NE(error_of("[run]\nduration_s = 1\n").find("sensor.scenario is required"),
            std::string::npos);
  EXPECT_NE(error_of("[run\n").find("TOML syntax error"), std::string::npos);
  EXPECT_NE(error_of("[ #\n").find("expected a table name"), std::string::npos);
}

TEST(RobotScenarioTest, OverridesApplyAndAreNamedInErrors) {
  const RobotScenario s =
      parse_robot_scenario(kMinimal, "dir/r.toml", {"run.feedback=hypercube", "run.latency_ms=5"});
  EXPECT_EQ(s.feedback, Feedback::HyperCube);
  EXPECT_EQ(s.latency_ms, 5);
  EXPECT_NE(error_of(kMinimal, {"run.latency_ms=1"}).find("--set 'run.latency_ms=1'"),
            std::string::npos);
  EXPECT_NE(error_of(kMinimal, {"run.latncy_ms=3"}).find("did you mean 'run.latency_ms'"),
            std::string::npos);
}
