// Ground truth from a motion-capture system (docs/mocap.md): reading an export of the sensor's
// rigid body (the project's own CSV, a Vicon Nexus "Segments" CSV, an OptiTrack Motive CSV), and
// aligning it in time with a recording of the board's frames, whose clock is not the mocap's.
//
// Alignment. The board's clock and the mocap's run apart: mocap time = offset + (1 + drift) t,
// t a frame's centre on the board's clock. The offset is found by cross-correlating the two
// motions: the board's own position estimates (whatever its calibration: a per-axis gain and bias
// are fitted, so an uncalibrated sensor aligns too) against the mocap's positions. A coarse search
// over every offset that keeps min_overlap of the run inside the mocap track gives the normalised
// correlation rho(offset) (Pearson over both axes); its best peak is refined by Gauss-Newton on
// the least-squares residual r_i - a - b m(t_i + offset), whose Jacobian b m'(t) also gives the
// offset's standard error sigma^2 = s^2 / sum J^2, inflated by the residuals' autocorrelation
// (effective sample size, 1 + 2 sum rho_k over the positive lags). Drift is estimated on runs
// of at least drift_min_span_s: the offset refined in windows, a weighted line through them.
//
// The alignment is refused (MocapAlignError, saying why) when the motion does not fix it: too
// little motion, too little overlap, a peak correlation below min_correlation, a second peak
// (outside the main lobe) within ambiguity_ratio of the best (a path that repeats itself), a
// peak at the edge of the searched range, or windows whose offsets disagree beyond their errors.
//
// What an alignment cannot tell apart: a clock offset and the sensor's latency (the estimates
// trail the motion by the chain's filtering: 3.4 ms on the committed XY-table set, the offset a
// perfect mocap gives). Given the
// latency (sensor_motion's latency_s), the offset is the clocks' and each frame pairs with the
// mocap at its centre, as a vector set pairs it with its truth; without it (0), the offset
// includes the latency and each frame pairs with where the sensor was when it measured.
//
// Pure: inputs are texts and arrays; no file access.
#ifndef HC_SIM_MOCAP_HPP
#define HC_SIM_MOCAP_HPP

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "sim/analyze.hpp"
#include "sim/calibrate.hpp"

namespace hc::sim {

// Bad input: the message names the file, line and column, what is wrong and what to do.
class MocapError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};
// The inputs were read, but they do not fix the alignment (the message says why).
class MocapAlignError : public MocapError {
 public:
  using MocapError::MocapError;
};

enum class MocapFormat { Hypercube, ViconNexus, OptiTrackMotive };
const char* mocap_format_name(MocapFormat f);

// The rigid body's track in the project's world frame (x, y horizontal, z up, metres; heading
// the rotation about z of the body's x axis from the world's x axis, radians, unwrapped), the
// tracked samples only, in strictly increasing time.
struct MocapTrack {
  MocapFormat format = MocapFormat::Hypercube;
  std::string body;  // the rigid body or segment read ("" for the project's CSV)
  std::vector<double> t_s, x_m, y_m, z_m, heading_rad;
  size_t rows = 0;     // data rows read
  size_t dropped = 0;  // rows without a pose (the body was not tracked: empty fields)
  double rate_hz = 0;  // 1 / median sample step
};

// Limits every number read is checked against (a mocap volume is metres, not kilometres).
inline constexpr double kMocapMaxAbsPositionM = 1000;
inline constexpr double kMocapMaxTimeS = 1e7;

// Reads an export (the format is recognised from its first line, docs/mocap.md). `body` picks a
// rigid body (Motive) or segment (Vicon) by name; empty: the file's only one (several: refused,
// naming them). Throws MocapError.
MocapTrack parse_mocap(const std::string& text, const std::string& origin,
                       const std::string& body = "");

struct MocapPose {
  double x_m = 0, y_m = 0, z_m = 0, heading_rad = 0;
};
// The pose at mocap time t by linear interpolation between the two tracked samples around it;
// nullopt outside the track or where they are more than max_gap_s apart (a dropout).
std::optional<MocapPose> mocap_pose_at(const MocapTrack& m, double t, double max_gap_s);

// The sensor's own estimates of its motion: frame centres on the board's clock (s, increasing)
// and world positions (m, any origin), usable frames only.
struct SensorMotion {
  std::vector<double> t_s, x_m, y_m;
};

struct AlignOptions {
  double min_overlap = 0.8;          // of the run's span inside the mocap track, at any offset
  double max_gap_s = 0.1;            // mocap samples further apart: a dropout, not interpolated
  double min_correlation = 0.8;      // peak normalised correlation
  double ambiguity_ratio = 0.9;      // a second peak above this fraction of the best: ambiguous
  double min_motion_m = 0.02;        // RMS spread of the mocap positions over the run
  double drift_min_span_s = 60;      // drift estimated on runs at least this long
  double drift_window_s = 20;        // windows of the drift estimate
  size_t max_search_points = 2000;   // sensor samples used per offset in the coarse search
  size_t max_search_offsets = 6000;  // offsets in the coarse search
};

struct Alignment {
  double offset_s = 0, offset_sigma_s = 0;  // mocap time of board time 0
  double drift = 0, drift_sigma = 0;        // mocap seconds per board second, minus 1
  bool drift_estimated = false;
  std::string drift_note;         // why not, or the windows used
  double correlation = 0;         // at the best peak (coarse search)
  double second_correlation = 0;  // the best other peak (0: none)
  double second_offset_s = 0;     // where
  double search_step_s = 0;       // the coarse search's step
  size_t points = 0;              // sensor samples in the final fit
  double residual_rms_m = 0;      // of the affine fit at the offset, both axes
  double gain_x = 0, gain_y = 0;  // fitted estimate-per-mocap gains (1: calibrated sensor)
  double mocap_time(double t) const { return offset_s + (1 + drift) * t; }
};

// Throws MocapAlignError (why the alignment is refused) or MocapError (empty inputs).
Alignment align_mocap(const SensorMotion& sensor, const MocapTrack& mocap,
                      const AlignOptions& o = AlignOptions());

// One frame of a recording, as far as calibration and analysis need it.
struct SensorFrame {
  double t_s = 0;              // the board's clock at the frame's end (recording t_s)
  uint32_t frame_index = 0;    // the board's frame counter
  uint32_t heading_turns = 0;  // the heading the board used (Q0.32 turns)
  std::array<uint8_t, 2> flags{};
  std::array<int32_t, 2> s_phi_q29{}, s_psi_q29{}, x_um{}, y_um{};
};

// An LED in the mocap's world frame (metres; z its height).
struct LedPosition {
  double x_m = 0, y_m = 0, z_m = 0;
};
using LedPositions = std::array<std::optional<LedPosition>, 2>;

// The frame period (median step of t_s).
double frame_period_s(const std::vector<SensorFrame>& frames);
// Each frame's centre on the board's clock: t_s - period / 2, with t_s taken from the straight
// line t_s = a + b frame_index fitted to the frames (least squares) when every frame lies within
// 50 us of it: the board's frames are on its crystal's grid, and the microsecond timestamp's
// rounding (its phase differs from run to run) is noise that would otherwise move the results'
// last digits. A board restart or a clock jump (a frame off the line) keeps the raw t_s.
std::vector<double> frame_centres_s(const std::vector<SensorFrame>& frames);

// The motion of carrier k (usable frames: flags 0): world positions led + (x_um, y_um) at the
// frame centres minus the sensor's latency (its estimates trail the motion by latency_s), so the
// alignment's offset is the clocks' alone and a frame pairs with the mocap at its centre.
SensorMotion sensor_motion(const std::vector<SensorFrame>& frames, int carrier,
                           const LedPosition& led, double latency_s = 0);
// The carrier with an LED and the most usable frames (ties: the lower); -1 if none has 10.
int alignment_carrier(const std::vector<SensorFrame>& frames, const LedPositions& leds);

// Calibration points of each carrier with an LED: the frame's ratios, the target (X_s, Y_s) =
// R(-heading) (mocap - led) of the mocap pose at the frame's aligned centre, Z = led z - mocap z;
// the point's use_x_m, use_y_m are the board's own X_s, Y_s (R(-board heading) (x_um, y_um)).
// Flagged frames are excluded (counted), frames without a mocap pose are counted in *no_pose.
CalInput calibration_input_from_mocap(const std::vector<SensorFrame>& frames,
                                      const MocapTrack& mocap, const Alignment& a,
                                      const LedPositions& leds, double max_gap_s,
                                      std::array<size_t, 2>* no_pose = nullptr);

// Carrier k's analysis track: estimate led + (x_um, y_um), reference the mocap's (x, y) at the
// aligned centre; flagged frames excluded by flag bit, frames without a pose as "no-mocap".
Track mocap_analysis_track(const std::vector<SensorFrame>& frames, const MocapTrack& mocap,
                           const Alignment& a, int carrier, const LedPosition& led,
                           double max_gap_s);

// A simulated export in the project's CSV from a vector set's truth (frame centres t_us, x_um,
// y_um, heading_urad; the sensor at z = 0): samples at rate_hz of the mocap's clock, each at set
// time (t_m - offset) / (1 + drift), truth linearly interpolated (held at its ends: the pads),
// Gaussian noise of noise_m on x, y, z (dsp/prng.hpp's Irwin-Hall generator, so the file is the
// same on every platform), and dropouts: runs of dropout_run samples, each sample
// starting one with probability dropout_fraction / dropout_run, written as rows with the time
// and empty pose fields.
struct MocapSimOptions {
  double rate_hz = 120, offset_s = 0, drift = 0, noise_m = 0.15e-3;
  double pad_s = 1.0;  // static samples before and after the set's span
  double dropout_fraction = 0.03;
  size_t dropout_run = 5;
  uint64_t seed = 1;
};
std::string simulate_mocap_csv(const std::vector<double>& truth_t_s,
                               const std::vector<double>& truth_x_m,
                               const std::vector<double>& truth_y_m,
                               const std::vector<double>& truth_heading_rad,
                               const MocapSimOptions& o);

}  // namespace hc::sim

#endif  // HC_SIM_MOCAP_HPP
