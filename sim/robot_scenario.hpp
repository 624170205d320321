// Robot scenario files (vectors/robot/*.toml, docs/robot.md): the closed-loop experiment of
// Sensors 2017, §5.2 - the robot, its autopilot, the reference trajectory, where the position
// feedback comes from - and the sensor scenario (docs/scenarios.md) that gives the world the
// sensor sees: LEDs, ambient light, vibration, receiver chain and firmware configuration. The
// sensor scenario's trajectory is replaced by the robot's simulated path, at the height of its
// trajectory.center_m and with its boresight; its [vibration] tilts the sensor as before.
#ifndef HC_SIM_ROBOT_SCENARIO_HPP
#define HC_SIM_ROBOT_SCENARIO_HPP

#include <string>
#include <vector>

#include "sim/robot_control.hpp"
#include "sim/robot_dynamics.hpp"
#include "sim/robot_reference.hpp"
#include "sim/scenario.hpp"

namespace hc::sim::robot {

// Where the controller's position comes from (§5.2.5-5.2.7).
enum class Feedback {
  MotionCapture,  // (a) the true pose, sampled at each frame's end (Vicon)
  HyperCube,      // (b) the bit-exact chain and the firmware core on the host, Eq. 19 with the
                  //     motion-capture heading; the heading itself from motion capture
  Board,          // (c) the same with the firmware on a board (HIL lockstep): the command's job
};
const char* feedback_name(Feedback f);  // "mocap", "hypercube", "board"

struct RobotScenario {
  std::string name;
  std::string description;
  std::string origin;       // the file (for messages)
  std::string source_toml;  // its text as read
  double duration_s = 20;
  Feedback feedback = Feedback::MotionCapture;
  // With motion-capture feedback: run the HyperCube chain along the path anyway and record its
  // estimate (the open-loop reconstruction of the paper's Fig. 13).
  bool reconstruct = false;
  int carrier = 0;      // the carrier whose position feeds back / is reconstructed
  int latency_ms = 2;   // from a frame's end to its command reaching the wheel loops, >= 2
  double settle_s = 6;  // tracking error counted from here on
  RobotParams robot;
  WheelPiParams wheel_pi;
  ControlParams control;
  ReferenceParams reference;
  double initial_dx_m = 0, initial_dy_m = 0, initial_dpsi_deg = 0;  // from xi_d(0)
  std::string sensor_scenario;  // resolved path of the sensor scenario
  std::string calibration;      // resolved path of a calibration file, or "" (the scenario's own)
  std::vector<std::string> sensor_overrides;  // sensor.set, then --sensor-set
};

// Parses a robot scenario (`origin` names it in messages and resolves relative paths), applying
// `overrides` ("key.path=value", as --set). Throws ScenarioError "FILE:LINE:COLUMN: ..." for a
// syntax error, an unknown key (with the closest known key), a wrong type or a value out of range.
RobotScenario parse_robot_scenario(const std::string& text, const std::string& origin,
                                   const std::vector<std::string>& overrides = {});
RobotScenario load_robot_scenario(const std::string& path,
                                  const std::vector<std::string>& overrides = {});

// The sensor scenario with the robot scenario's overrides and calibration applied, and its
// duration set to the run's. Throws ScenarioError.
Scenario load_sensor_scenario(const RobotScenario& r);

// The keys a robot scenario accepts (dotted paths).
const std::vector<std::string>& robot_scenario_keys();

}  // namespace hc::sim::robot

#endif  // HC_SIM_ROBOT_SCENARIO_HPP
