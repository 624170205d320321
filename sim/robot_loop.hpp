// The closed loop of Sensors 2017, §5.2 (Fig. 9): the robot (sim/robot_dynamics.hpp) with its
// wheel PI loops at 1 kHz, the sliding-mode controller (sim/robot_control.hpp) at the 100 Hz
// frame rate, and the position feedback from motion capture or from HyperCube: the world
// (sim/world.hpp: the LEDs, the ambient light, the sensor's vibration) seen from the robot's
// simulated pose feeds the bit-exact chain (dsp/chain.hpp), whose ADC codes go through the
// firmware core (fw::process_frame, via sim/frames.hpp's frame_row) or through a board.
//
// Timing (1 ms plant steps, frame k = [10k, 10k + 10) ms):
//   * the chain's frame k reads the sensor's pose at every millisecond of the frame (the envelope
//     points j = 10k .. 10k + 10, as generate does from a fixed trajectory);
//   * its estimate, or the motion-capture pose at the frame's end, reaches the controller and its
//     wheel-speed references reach the wheel loops latency_ms after the frame's end (>= 2 ms:
//     the frame's processing and the link; it also lets the chain look ahead one point);
//   * Eq. 19 uses the motion-capture heading at the frame's centre (as generate's frames do); the
//     controller's heading is the motion-capture heading at the frame's end (§5.2.7).
// A HyperCube frame with flags (PLL not locked, weak, saturated...) is not a measurement: the
// controller then dead-reckons from its previous estimate with its own velocity command, and the
// robot stands still until the first valid frame.
#ifndef HC_SIM_ROBOT_LOOP_HPP
#define HC_SIM_ROBOT_LOOP_HPP

#include <array>
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <vector>

#include "dsp/chain.hpp"
#include "sim/generate.hpp"
#include "sim/robot_scenario.hpp"

namespace hc::sim::robot {

// The firmware for one frame: frame index, the chain's conversions, the firmware's lock inputs
// and the Eq. 19 heading (Q0.32 turns) in; the frames.csv row (sim/frames.hpp) out. The default
// is frame_row() with the sensor scenario's configuration; `hypercube sim robot` plugs in a board.
typedef std::function<std::vector<int64_t>(int64_t frame,
                                           const std::vector<ChainConversion>& conversions,
                                           const bool locked[kNumCarriers], uint32_t heading_turns)>
    FirmwareFn;

struct RobotFrame {
  int64_t frame = 0;
  double t_s = 0;                 // the frame's end
  Vec3 ref = Vec3::Zero();        // xi_d at the frame's end
  Vec3 truth = Vec3::Zero();      // the pose at the frame's end
  Vec3 truth_mid = Vec3::Zero();  // the pose at the frame's centre
  bool controlled = false;        // the controller ran on this frame
  bool measured_valid = false;    // ... on a measurement (not dead reckoning)
  Vec3 measured = Vec3::Zero();   // the pose the controller used
  bool hc = false;                // the chain ran: the HyperCube estimate below exists
  uint8_t hc_flags = 0;           // the firmware's flags for the carrier (0: valid)
  double hc_x = 0, hc_y = 0;      // its world position, m
  ControlOutput control;
  Vec4 omega = Vec4::Zero();  // wheel speeds at the frame's end
  Vec4 tau = Vec4::Zero();    // torques of the frame's last millisecond
};

struct AxisStats {
  size_t n = 0;
  double bias_m = 0, sigma_m = 0, rms_m = 0, max_abs_m = 0;
};

struct RobotSummary {
  size_t frames = 0;
  size_t tracked_frames = 0;  // t >= settle_s
  // Tracking: the true pose against the reference, frames with t >= settle_s.
  double track_rms_m = 0, track_max_m = 0;    // Euclidean position error
  double radial_rms_m = 0, radial_max_m = 0;  // distance to the circle
  double heading_rms_deg = 0, heading_max_deg = 0;
  // Overshoot: per axis x, y, heading, the largest error of the sign opposite to the initial
  // offset, over the whole run (0 when there is no offset on that axis).
  double overshoot[3] = {0, 0, 0};  // m, m, deg
  // The HyperCube estimate against the true pose at the frame's centre, valid frames.
  AxisStats hc[2];
  size_t hc_frames = 0, hc_invalid = 0;
  double first_valid_s = -1;  // end of the first valid HyperCube frame
  // Largest commands against the bounds the controller keeps (control_bounds).
  double max_r[3] = {0, 0, 0}, max_u12 = 0, max_u3 = 0, max_wheel_ref = 0, max_wheel = 0;
  double max_tau = 0;
  ControlBounds bounds{};
  bool bounds_ok = true;
};

struct RobotRun {
  RobotScenario scenario;
  std::vector<RobotFrame> frames;
  // The sensor's pose every millisecond (t_s, x_m, y_m, z_m, heading_deg): the waypoints that
  // reproduce the run's stimulus (path_scenario).
  std::vector<std::array<double, 5>> path;
  bool chain_ran = false;
  std::string calibration_source;  // the firmware's calibration (when the chain ran)
  RobotSummary summary;
};

struct RunOptions {
  FirmwareFn firmware;  // empty: the firmware core on the host
  Progress progress;    // frames done, frames in all
};

// Runs the loop. `sensor` is the sensor scenario (load_sensor_scenario) and is needed when the
// chain runs (HyperCube or board feedback, or reconstruct); with Feedback::Board, `opts.firmware`
// is required. Throws ScenarioError for an unusable combination, std::invalid_argument for a bad
// parameter (naming it).
RobotRun run_robot(const RobotScenario& r, const Scenario* sensor, const RunOptions& opts = {});

// The summary on its own (from the frames; run_robot fills it).
RobotSummary summarize(const RobotScenario& r, const std::vector<RobotFrame>& frames);

// The sensor scenario with its trajectory replaced by the run's path (1 ms waypoints, in
// memory): generate_vector_set on it reproduces the run's stimulus, codes and frames.
Scenario path_scenario(const Scenario& sensor, const RobotRun& run);

// Summary as JSON (docs/robot.md).
nlohmann::json summary_json(const RobotRun& run);

}  // namespace hc::sim::robot

#endif  // HC_SIM_ROBOT_LOOP_HPP
