// The world a HyperCube sensor sits in: LEDs, the sensor and its pose over time, ambient light.
// It turns a scenario into what the bit-exact chain consumes: one SynthesisPoint (per photodiode
// and carrier, the LED-on photocurrent; per photodiode, the ambient DC) every millisecond, plus
// the ground truth at the 100 Hz frame rate. Floating point (stimulus generation, DESIGN §2): its
// integer output is stored in the vector set, so verification never re-runs it.
#ifndef HC_SIM_WORLD_HPP
#define HC_SIM_WORLD_HPP

#include <Eigen/Dense>
#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "dsp/synthesis.hpp"
#include "sim/optics.hpp"

namespace hc::sim {

// Angular sensitivity of one photodiode: relative response against the angle (deg) between its
// optical axis and the direction to the LED.
enum class SensitivityKind { Cosine, Table };

struct SensorParams {
  PhotodiodeParams photodiode;          // area, responsivity (BPV22F)
  double dark_current_a = 2e-9;         // BPV22F: 2 nA
  SensitivityKind sensitivity = SensitivityKind::Cosine;
  // For Table: (angle_deg, relative response) pairs, angle increasing from 0, response in
  // [0, 1], linearly interpolated, 0 beyond the last angle (the paper's Fig. 3 measured curve).
  std::vector<std::pair<double, double>> table;
};

struct LedParams {
  double frequency_hz = 11000;          // nominal carrier (what the receiver is tuned to)
  double offset_ppm = 0;                // the LED oscillator's error: actual = nominal (1 + ppm)
  Eigen::Vector3d position{0, 0, 2};    // world frame, m
  Eigen::Vector3d axis{0, 0, -1};       // emission axis (normalised on use)
  double intensity_w_sr = 0.06;         // radiant intensity on axis
  double half_angle_deg = 60;           // half-intensity angle (Lambertian order from it)
  bool lit = true;                      // false: the LED is absent (envelope 0)
};

// Ambient light: a named preset sets every field; each field can then be overridden.
struct AmbientParams {
  std::string preset = "dark";          // dark, half_light, daylight, mains_flicker,
                                        // fluorescent, led_lamp
  double dc_a = 0;                      // ambient photocurrent per photodiode (diffuse), A
  FlickerParams flicker = FlickerParams::off();
  BallastParams ballast;                // depth 0 = off
  PwmParams pwm;                        // depth 0 = off
};
// The preset's values (throws std::invalid_argument naming an unknown preset, with the list).
AmbientParams ambient_preset(const std::string& name);

// Where the sensor is over time.
enum class TrajectoryKind { Static, Raster, Circle, Waypoints };

struct TrajectoryParams {
  TrajectoryKind kind = TrajectoryKind::Static;
  Eigen::Vector3d center{0, 0, 0};      // static position / raster centre / circle centre, m
  Eigen::Vector3d boresight{0, 0, 1};   // where the sensor looks (world frame) at zero angles
  // Raster (the XY table): rows along x of length width_x, stepping in y over width_y.
  double width_x_m = 0.6, width_y_m = 0.4;
  int rows = 5;
  double speed_m_s = 0.2;
  // Circle (the robot): radius, period, and heading = heading_amp_deg sin(2 pi t / heading_period_s).
  double radius_m = 0.5, period_s = 20;
  double heading_amp_deg = 0, heading_period_s = 10;
  // Waypoints: CSV with header t_s,x_m,y_m,z_m,heading_deg, linearly interpolated.
  std::string waypoints_csv;
  std::vector<std::array<double, 5>> waypoints;  // filled from the CSV by load_waypoints()
};

// Roll/pitch vibration of the sensor (robot): sinusoid plus seeded random walk-free jitter.
struct VibrationParams {
  double roll_amp_deg = 0, pitch_amp_deg = 0;  // sinusoidal amplitude
  double freq_hz = 8;                          // sinusoid frequency
  double jitter_deg = 0;                       // rms of a white jitter, resampled each 1 ms
};

struct WorldParams {
  SensorParams sensor;
  LedParams led[kNumCarriers];
  AmbientParams ambient;
  TrajectoryParams trajectory;
  VibrationParams vibration;
  uint64_t seed = 1;                    // vibration jitter
};

// Ground truth at one instant, integers (micrometres, microradians) as stored in truth.csv.
struct Truth {
  int64_t t_us;
  int64_t x_um, y_um, z_um;
  int64_t heading_urad, roll_urad, pitch_urad;
};

class World {
 public:
  // Validates (std::invalid_argument naming the parameter: a negative distance, an LED behind
  // the sensor for the whole run, a raster with no rows, ...).
  World(const WorldParams& p, double duration_s);

  Pose pose_at(double t_s) const;
  // Envelope point j (t = j ms): LED-on photocurrents and ambient DC, picoamperes.
  SynthesisPoint point(uint64_t j) const;
  // Truth at t_s.
  Truth truth_at(double t_s) const;

  const WorldParams& params() const { return p_; }

 private:
  WorldParams p_;
  double duration_s_;
};

// Reads a waypoint CSV into p.waypoints (throws std::runtime_error with file:line on bad rows).
void load_waypoints(TrajectoryParams& p);

}  // namespace hc::sim

#endif  // HC_SIM_WORLD_HPP
