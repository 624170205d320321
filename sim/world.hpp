// The world a HyperCube sensor sits in: LEDs, the sensor and its pose over time, ambient light.
// It turns a scenario into what the bit-exact chain consumes: one SynthesisPoint (per photodiode
// and carrier, the LED-on photocurrent; per photodiode, the ambient DC) every millisecond, plus
// the ground truth at the 100 Hz frame rate. Floating point (stimulus generation,
// docs/architecture.md): its integer output is stored in the vector set, so verification never
// re-runs it.
#ifndef HC_SIM_WORLD_HPP
#define HC_SIM_WORLD_HPP

#include <Eigen/Core>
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
  PhotodiodeParams photodiode;   // area, responsivity (BPV22F)
  double dark_current_a = 2e-9;  // BPV22F: 2 nA
  SensitivityKind sensitivity = SensitivityKind::Cosine;
  // For Table: (angle_deg, relative response) pairs, angle increasing from 0, response in
  // [0, 1], linearly interpolated, 0 beyond the last angle (the paper's Fig. 3 measured curve).
  std::vector<std::pair<double, double>> table;
};

// Relative response (0..1) of one photodiode at `angle_deg` off its optical axis: cos(angle)
// clipped at 0 for Cosine, the linearly interpolated table for Table (0 beyond its last angle).
double sensitivity(const SensorParams& s, double angle_deg);

// A default table for SensitivityKind::Table: a bell close to the cosine (FWHM 120 deg),
// slightly flatter near the axis and steeper beyond 60 deg, shaped after the paper's Fig. 3
// measured curve. An approximation (see docs/world.md), not measured data.
std::vector<std::pair<double, double>> fig3_sensitivity_table();

struct LedParams {
  double frequency_hz = 11000;        // nominal carrier (what the receiver is tuned to)
  double offset_ppm = 0;              // the LED oscillator's error: actual = nominal (1 + ppm)
  Eigen::Vector3d position{0, 0, 2};  // world frame, m
  Eigen::Vector3d axis{0, 0, -1};     // emission axis (normalised on use)
  double intensity_w_sr = 0.06;       // radiant intensity on axis
  double half_angle_deg = 60;         // half-intensity angle (Lambertian order from it)
  bool lit = true;                    // false: the LED is absent (envelope 0)
};

// Ambient light: a named preset sets every field; each field can then be overridden.
struct AmbientParams {
  std::string preset = "dark";  // dark, half_light, daylight, mains_flicker,
                                // fluorescent, led_lamp
  double dc_a = 0;              // ambient photocurrent per photodiode (diffuse), A
  FlickerParams flicker = FlickerParams::off();
  BallastParams ballast;  // depth 0 = off
  PwmParams pwm;          // depth 0 = off
};
// The preset's values (throws std::invalid_argument naming an unknown preset, with the list).
AmbientParams ambient_preset(const std::string& name);
// The preset names, in the order above.
const std::vector<std::string>& ambient_preset_names();

// Where the sensor is over time.
enum class TrajectoryKind { Static, Raster, Circle, Waypoints };

struct TrajectoryParams {
  TrajectoryKind kind = TrajectoryKind::Static;
  Eigen::Vector3d center{0, 0, 0};     // static position / raster centre / circle centre, m
  Eigen::Vector3d boresight{0, 0, 1};  // where the sensor looks (world frame) at zero angles
  double heading_deg = 0;              // constant heading, added to every kind's own heading
  // Raster (the XY table): `rows` rows along x of length width_x, spaced evenly over width_y
  // (one row: at center.y), boustrophedon at speed_m_s from (cx - wx/2, cy - wy/2); the steps
  // between rows are travelled at the same speed; at the end the path is retraced backwards,
  // so the motion is continuous with period 2 (rows width_x + width_y) / speed_m_s.
  double width_x_m = 0.6, width_y_m = 0.4;
  int rows = 5;
  double speed_m_s = 0.2;
  // Circle (the robot): center + radius (cos, sin, 0)(2 pi t / period_s), counter-clockwise from
  // +x, and heading = heading_deg + heading_amp_deg sin(2 pi t / heading_period_s).
  double radius_m = 0.5, period_s = 20;
  double heading_amp_deg = 0, heading_period_s = 10;
  // Waypoints: CSV with header t_s,x_m,y_m,z_m,heading_deg, linearly interpolated (heading too,
  // without wrap-around), the first row held before its time and the last after it.
  std::string waypoints_csv;
  std::vector<std::array<double, 5>> waypoints;  // filled from the CSV by load_waypoints()
};

// Roll/pitch vibration of the sensor (robot): a sinusoid plus a seeded white jitter (no random
// walk). roll = roll_amp sin(2 pi f t) + j_roll[k], pitch = pitch_amp cos(2 pi f t) + j_pitch[k],
// k = floor(t / 1 ms): the jitter is held for 1 ms, then resampled.
struct VibrationParams {
  double roll_amp_deg = 0, pitch_amp_deg = 0;  // sinusoidal amplitude, [0, 45]
  double freq_hz = 8;                          // sinusoid frequency, (0, 500]
  double jitter_deg = 0;                       // rms of the white jitter, [0, 10]
};

struct WorldParams {
  SensorParams sensor;
  LedParams led[kNumCarriers];
  AmbientParams ambient;
  TrajectoryParams trajectory;
  VibrationParams vibration;
  uint64_t seed = 1;  // vibration jitter
};

// Ground truth at one instant, integers (micrometres, microradians) as stored in truth.csv.
struct Truth {
  int64_t t_us;
  int64_t x_um, y_um, z_um;
  int64_t heading_urad, roll_urad, pitch_urad;
};

// A photocurrent in amperes as the synthesis's int32 picoamperes: rounded to nearest, 0 for
// negative or NaN, saturated at kSynthesisMaxPointPa (what World::point gives every stream).
int32_t photocurrent_pa(double amperes);

class World {
 public:
  // Validates (std::invalid_argument naming the parameter: a negative distance, an LED behind
  // the sensor for the whole run, a raster with no rows, ...).
  World(const WorldParams& p, double duration_s);

  // Position, heading (Pose::yaw), roll and pitch at t_s (any t: the trajectory holds or repeats
  // beyond the run; the jitter holds its last value).
  Pose pose_at(double t_s) const;
  // Envelope point j (t = j ms): LED-on photocurrents and ambient DC, picoamperes.
  SynthesisPoint point(uint64_t j) const;
  // Truth at t_s.
  Truth truth_at(double t_s) const;

  const WorldParams& params() const { return p_; }
  double duration_s() const { return duration_s_; }

 private:
  Eigen::Vector3d position_at(double t_s) const;
  double heading_at(double t_s) const;  // rad

  WorldParams p_;  // as given, with trajectory.waypoints loaded from the CSV if it was empty
  double duration_s_;
  std::vector<double> jitter_roll_, jitter_pitch_;  // rad, one per millisecond (empty: no jitter)
};

// Peak photocurrent (A) of each photodiode while the LED is on, with the sensor's angular
// sensitivity (0 for an unlit LED).
std::array<double, 3> led_photocurrents(const Pose& pose, const LedParams& led,
                                        const SensorParams& sensor);

// Reads a waypoint CSV into p.waypoints (throws std::runtime_error with file:line on bad rows).
void load_waypoints(TrajectoryParams& p);
// Parses waypoint CSV text (`origin` names it in messages): the header t_s,x_m,y_m,z_m,
// heading_deg, then rows of five finite numbers with strictly increasing t_s. Blank lines and
// lines starting with '#' are skipped. Throws std::runtime_error "origin:line: ...".
std::vector<std::array<double, 5>> parse_waypoints(const std::string& text,
                                                   const std::string& origin);

}  // namespace hc::sim

#endif  // HC_SIM_WORLD_HPP
