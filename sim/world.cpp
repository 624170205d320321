#include "sim/world.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <system_error>

#include "dsp/prng.hpp"
#include "dsp/units.hpp"
#include "sim/input_file.hpp"

namespace hc::sim {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;  // rad per degree

// Independent vibration jitter streams (Xoshiro256ss(seed, stream)); distinct from the chain's
// noise streams 0..2 even when the seeds coincide.
constexpr uint64_t kStreamRoll = 0x5649425230000001ull;   // "VIBR0..1"
constexpr uint64_t kStreamPitch = 0x5649425230000002ull;  // "VIBR0..2"

// Closest approach allowed between an LED and the sensor.
constexpr double kMinLedDistanceM = 1e-3;
// The trajectory is sampled this often for the whole-run geometric checks.
constexpr double kCheckStepS = 0.01;

std::string num(double v) {
  std::ostringstream o;
  o.precision(9);
  o << v;
  return o.str();
}

std::string vec(const Eigen::Vector3d& v) {
  return "(" + num(v.x()) + ", " + num(v.y()) + ", " + num(v.z()) + ")";
}

[[noreturn]] void bad(const std::string& name, const std::string& expected,
                      const std::string& got) {
  throw std::invalid_argument("world." + name + " must be " + expected + ", got " + got);
}

void check_positive(const std::string& name, double v, const std::string& unit) {
  if (!(std::isfinite(v) && v > 0)) bad(name, "a finite value > 0 " + unit, num(v));
}

void check_range(const std::string& name, double v, double lo, double hi, const std::string& unit) {
  if (!(std::isfinite(v) && v >= lo && v <= hi))
    bad(name, "in [" + num(lo) + ", " + num(hi) + "] " + unit, num(v));
}

void check_finite(const std::string& name, double v) {
  if (!std::isfinite(v)) bad(name, "finite", num(v));
}

void check_finite(const std::string& name, const Eigen::Vector3d& v) {
  if (!v.allFinite()) bad(name, "finite", vec(v));
}

void check_direction(const std::string& name, const Eigen::Vector3d& v) {
  if (!v.allFinite() || v.norm() < 1e-9) bad(name, "a finite non-zero direction", vec(v));
}

int64_t to_micro(double v) {
  return static_cast<int64_t>(std::llround(v * 1e6));
}

std::string trim(const std::string& s) {
  const char* ws = " \t\r\n";
  const size_t a = s.find_first_not_of(ws);
  if (a == std::string::npos) return "";
  const size_t b = s.find_last_not_of(ws);
  return s.substr(a, b - a + 1);
}

const char* const kWaypointColumns[5] = {"t_s", "x_m", "y_m", "z_m", "heading_deg"};
const char* const kWaypointHeader = "t_s,x_m,y_m,z_m,heading_deg";

// Fields of one CSV line with the 1-based column (character) where each starts, trimmed.
std::vector<std::pair<std::string, size_t>> split_csv(const std::string& line) {
  std::vector<std::pair<std::string, size_t>> f;
  size_t start = 0;
  while (true) {
    const size_t comma = line.find(',', start);
    const size_t end = comma == std::string::npos ? line.size() : comma;
    const std::string raw = line.substr(start, end - start);
    const size_t lead = raw.find_first_not_of(" \t");
    f.emplace_back(trim(raw), start + 1 + (lead == std::string::npos ? 0 : lead));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return f;
}

void validate_table(const std::vector<std::pair<double, double>>& t) {
  if (t.size() < 2)
    bad("sensor.table", "at least two (angle_deg, response) pairs for sensitivity = table",
        std::to_string(t.size()) + " pairs");
  for (size_t i = 0; i < t.size(); ++i) {
    const std::string n = "sensor.table[" + std::to_string(i) + "]";
    check_range(n + ".angle_deg", t[i].first, 0, 180, "deg");
    check_range(n + ".response", t[i].second, 0, 1, "(relative)");
    if (i == 0 && t[i].first != 0)
      bad(n + ".angle_deg", "0 (the table starts on the axis)", num(t[i].first));
    if (i > 0 && !(t[i].first > t[i - 1].first))
      bad(n + ".angle_deg", "greater than the previous angle " + num(t[i - 1].first),
          num(t[i].first));
  }
}

}  // namespace

int32_t photocurrent_pa(double amperes) {
  const double v = amperes * 1e12;
  if (!(v > 0)) return 0;  // also NaN
  if (v >= static_cast<double>(kSynthesisMaxPointPa)) return kSynthesisMaxPointPa;
  return static_cast<int32_t>(std::llround(v));
}

// ---------------------------------------------------------------------------------------------
// Sensitivity

double sensitivity(const SensorParams& s, double angle_deg) {
  const double a = std::fabs(angle_deg);
  if (s.sensitivity == SensitivityKind::Cosine) return std::max(0.0, std::cos(a * kDeg));
  const auto& t = s.table;
  if (t.empty() || a > t.back().first) return 0.0;
  if (a == t.back().first) return t.back().second;
  if (a <= t.front().first) return t.front().second;
  const auto hi =
      std::upper_bound(t.begin(), t.end(), a,
                       [](double x, const std::pair<double, double>& e) { return x < e.first; });
  const auto lo = hi - 1;
  return lo->second + (hi->second - lo->second) * (a - lo->first) / (hi->first - lo->first);
}

std::vector<std::pair<double, double>> fig3_sensitivity_table() {
  // Half response at 60 deg (FWHM 120 deg); a little above the cosine inside 60 deg and below
  // it outside (cos: 0.985 0.940 0.866 0.766 0.643 0.5 0.342 0.174 0 at 10..90 deg).
  return {{0, 1.00},  {10, 0.99}, {20, 0.96}, {30, 0.89}, {40, 0.79},
          {50, 0.66}, {60, 0.50}, {70, 0.32}, {80, 0.14}, {90, 0.00}};
}

std::array<double, 3> led_photocurrents(const Pose& pose, const LedParams& led,
                                        const SensorParams& sensor) {
  std::array<double, 3> i{};
  if (!led.lit) return i;
  LedEmitter e;
  e.position = led.position;
  e.axis = led.axis.normalized();
  e.intensity_w_sr = led.intensity_w_sr;
  e.half_angle_deg = led.half_angle_deg;
  const double w_m2 = irradiance(pose.position, e);
  const std::array<double, 3> c = incidence_cosines(pose, led.position);
  for (size_t k = 0; k < 3; ++k) {
    const double s = sensor.sensitivity == SensitivityKind::Cosine
                         ? std::max(0.0, c[k])
                         : sensitivity(sensor, std::acos(std::clamp(c[k], -1.0, 1.0)) / kDeg);
    i[k] = w_m2 * sensor.photodiode.area_m2 * sensor.photodiode.responsivity_a_w * s;
  }
  return i;
}

// ---------------------------------------------------------------------------------------------
// Ambient presets

const std::vector<std::string>& ambient_preset_names() {
  static const std::vector<std::string> names = {"dark",          "half_light",  "daylight",
                                                 "mains_flicker", "fluorescent", "led_lamp"};
  return names;
}

AmbientParams ambient_preset(const std::string& name) {
  AmbientParams a;
  a.preset = name;
  a.flicker = FlickerParams::off();
  a.ballast = BallastParams();
  a.pwm = PwmParams();
  if (name == "dark") {
    a.dc_a = 0;
  } else if (name == "half_light") {
    a.dc_a = 0.5e-6;
    a.flicker = FlickerParams::incandescent();  // 10 % at 100 Hz, harmonics 0.1, 0.03
  } else if (name == "daylight") {
    a.dc_a = 5e-6;
  } else if (name == "mains_flicker") {
    a.dc_a = 1e-6;
    a.flicker = FlickerParams();
    a.flicker.depth_q15 = 9830;  // 30 %
    // Harmonic ratios of a full-wave rectified sine, 1 : 1/5 : 3/35 : 1/21.
    a.flicker.harmonics_q15 = {32768, 6554, 2809, 1560};
  } else if (name == "fluorescent") {
    a.dc_a = 1e-6;
    a.ballast = BallastParams::fluorescent();  // 40 kHz, 10 %
    a.flicker = FlickerParams();
    a.flicker.depth_q15 = 1638;  // 5 % residual 100 Hz ripple of the ballast's DC bus
  } else if (name == "led_lamp") {
    a.dc_a = 1e-6;
    a.pwm = PwmParams::led_lamp();  // 1 kHz, 50 % duty, light between 0.5 and 1.5 of its mean
  } else {
    std::string list;
    for (const auto& n : ambient_preset_names()) list += (list.empty() ? "" : ", ") + n;
    throw std::invalid_argument("unknown ambient preset '" + name + "'; valid presets: " + list);
  }
  return a;
}

// ---------------------------------------------------------------------------------------------
// Waypoints

std::vector<std::array<double, 5>> parse_waypoints(const std::string& text,
                                                   const std::string& origin) {
  std::vector<std::array<double, 5>> out;
  std::istringstream in(text);
  std::string raw;
  int line_no = 0;
  bool header = false;
  while (std::getline(in, raw)) {
    ++line_no;
    const std::string line = trim(raw);
    if (line.empty() || line[0] == '#') continue;
    const std::string where = origin + ":" + std::to_string(line_no);
    const auto fields = split_csv(raw);
    if (!header) {
      bool ok = fields.size() == 5;
      for (size_t c = 0; ok && c < 5; ++c) ok = fields[c].first == kWaypointColumns[c];
      if (!ok)
        throw std::runtime_error(where + ": the header must be '" + kWaypointHeader + "', got '" +
                                 line + "'");
      header = true;
      continue;
    }
    if (fields.size() != 5)
      throw std::runtime_error(where + ": expected 5 fields (" + kWaypointHeader + "), got " +
                               std::to_string(fields.size()));
    std::array<double, 5> row{};
    for (size_t c = 0; c < 5; ++c) {
      const std::string& f = fields[c].first;
      const std::string at =
          where + ":" + std::to_string(fields[c].second) + ": column " + kWaypointColumns[c] + ": ";
      const char* b = f.data();
      const char* e = f.data() + f.size();
      if (b != e && *b == '+') ++b;
      double v = 0;
      const auto r = std::from_chars(b, e, v);
      if (f.empty() || r.ec != std::errc() || r.ptr != e)
        throw std::runtime_error(at + "'" + f + "' is not a number");
      if (!std::isfinite(v)) throw std::runtime_error(at + "'" + f + "' is not finite");
      row[c] = v;
    }
    if (!out.empty() && !(row[0] > out.back()[0]))
      throw std::runtime_error(where + ": t_s = " + num(row[0]) +
                               " is not greater than the previous row's t_s = " +
                               num(out.back()[0]) + " (times must strictly increase)");
    out.push_back(row);
  }
  if (!header)
    throw std::runtime_error(origin + ": no header: expected '" + kWaypointHeader +
                             "' then one row per waypoint");
  if (out.empty())
    throw std::runtime_error(origin + ":" + std::to_string(line_no) +
                             ": no waypoints after the header (need at least one row)");
  return out;
}

void load_waypoints(TrajectoryParams& p) {
  if (p.waypoints_csv.empty())
    throw std::runtime_error("trajectory.waypoints_csv is empty: name the waypoint CSV file");
  p.waypoints = parse_waypoints(read_input_file(p.waypoints_csv, "waypoint file"), p.waypoints_csv);
}

// ---------------------------------------------------------------------------------------------
// World

World::World(const WorldParams& p, double duration_s) : p_(p), duration_s_(duration_s) {
  if (!(std::isfinite(duration_s) && duration_s > 0 && duration_s <= 3600))
    throw std::invalid_argument("duration_s must be in (0, 3600] s, got " + num(duration_s));

  // Sensor.
  const SensorParams& s = p_.sensor;
  check_positive("sensor.photodiode.area_m2", s.photodiode.area_m2, "m^2");
  check_positive("sensor.photodiode.responsivity_a_w", s.photodiode.responsivity_a_w, "A/W");
  check_range("sensor.dark_current_a", s.dark_current_a, 0,
              static_cast<double>(kSynthesisMaxDarkPa) * 1e-12, "A");
  if (s.sensitivity == SensitivityKind::Table) {
    validate_table(s.table);
  } else if (!s.table.empty()) {
    bad("sensor.table", "empty for sensitivity = cosine (set sensitivity = table to use it)",
        std::to_string(s.table.size()) + " pairs");
  }

  // LEDs.
  for (int k = 0; k < kNumCarriers; ++k) {
    const LedParams& l = p_.led[k];
    const std::string n = "led[" + std::to_string(k) + "].";
    check_range(n + "frequency_hz", l.frequency_hz, 1e-3, kFs / 2.0 - 1e-3, "Hz (below Nyquist)");
    check_range(n + "offset_ppm", l.offset_ppm, -1e5, 1e5, "ppm");
    check_finite(n + "position", l.position);
    check_direction(n + "axis", l.axis);
    check_positive(n + "intensity_w_sr", l.intensity_w_sr, "W/sr");
    if (!(std::isfinite(l.half_angle_deg) && l.half_angle_deg > 0 && l.half_angle_deg < 90))
      bad(n + "half_angle_deg", "in (0, 90) deg", num(l.half_angle_deg));
  }

  // Ambient.
  const AmbientParams& a = p_.ambient;
  {
    const auto& names = ambient_preset_names();
    if (std::find(names.begin(), names.end(), a.preset) == names.end()) {
      try {
        (void)ambient_preset(a.preset);
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument(std::string("world.ambient.preset: ") + e.what());
      }
    }
    check_range("ambient.dc_a", a.dc_a, 0, static_cast<double>(kSynthesisMaxPointPa) * 1e-12, "A");
    SynthesisParams sp;
    sp.flicker = a.flicker;
    sp.ballast = a.ballast;
    sp.pwm = a.pwm;
    try {
      validate(sp);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(std::string("world.ambient: ") + e.what());
    }
  }

  // Trajectory.
  TrajectoryParams& t = p_.trajectory;
  check_finite("trajectory.center", t.center);
  check_direction("trajectory.boresight", t.boresight);
  check_finite("trajectory.heading_deg", t.heading_deg);
  switch (t.kind) {
    case TrajectoryKind::Static:
      break;
    case TrajectoryKind::Raster:
      if (t.rows < 1) bad("trajectory.rows", ">= 1", std::to_string(t.rows));
      if (t.rows > 100000) bad("trajectory.rows", "<= 100000", std::to_string(t.rows));
      check_positive("trajectory.width_x_m", t.width_x_m, "m");
      if (t.rows > 1)
        check_positive("trajectory.width_y_m", t.width_y_m, "m (rows > 1)");
      else
        check_range("trajectory.width_y_m", t.width_y_m, 0, 1e6, "m");
      check_positive("trajectory.speed_m_s", t.speed_m_s, "m/s");
      break;
    case TrajectoryKind::Circle:
      check_positive("trajectory.radius_m", t.radius_m, "m");
      check_positive("trajectory.period_s", t.period_s, "s");
      check_finite("trajectory.heading_amp_deg", t.heading_amp_deg);
      check_positive("trajectory.heading_period_s", t.heading_period_s, "s");
      break;
    case TrajectoryKind::Waypoints:
      if (t.waypoints.empty()) {
        if (t.waypoints_csv.empty())
          bad("trajectory.waypoints_csv", "the path of a waypoint CSV for kind = waypoints",
              "an empty path");
        load_waypoints(t);  // std::runtime_error "file:line: ..."
      }
      for (size_t i = 0; i < t.waypoints.size(); ++i) {
        const std::string n = "trajectory.waypoints[" + std::to_string(i) + "]";
        for (size_t c = 0; c < 5; ++c)
          check_finite(n + "." + kWaypointColumns[c], t.waypoints[i][c]);
        if (i > 0 && !(t.waypoints[i][0] > t.waypoints[i - 1][0]))
          bad(n + ".t_s", "greater than the previous waypoint's " + num(t.waypoints[i - 1][0]),
              num(t.waypoints[i][0]));
      }
      break;
    default:
      bad("trajectory.kind", "static, raster, circle or waypoints",
          std::to_string(static_cast<int>(t.kind)));
  }

  // Vibration.
  const VibrationParams& v = p_.vibration;
  check_range("vibration.roll_amp_deg", v.roll_amp_deg, 0, 45, "deg");
  check_range("vibration.pitch_amp_deg", v.pitch_amp_deg, 0, 45, "deg");
  check_range("vibration.freq_hz", v.freq_hz, 1e-6, 500, "Hz (the 1 kHz points' Nyquist)");
  check_range("vibration.jitter_deg", v.jitter_deg, 0, 10, "deg");
  if (v.jitter_deg > 0) {
    // One value per millisecond of the run, plus the chain's look-ahead point.
    const size_t n = static_cast<size_t>(std::floor(duration_s_ * 1000.0)) + 2;
    const double scale =
        v.jitter_deg * kDeg / (static_cast<double>(prng::kGaussSigmaQ16) / 65536.0);
    prng::Xoshiro256ss roll(p_.seed, kStreamRoll), pitch(p_.seed, kStreamPitch);
    jitter_roll_.resize(n);
    jitter_pitch_.resize(n);
    for (size_t i = 0; i < n; ++i) jitter_roll_[i] = roll.gauss_raw() * scale;
    for (size_t i = 0; i < n; ++i) jitter_pitch_[i] = pitch.gauss_raw() * scale;
  }

  // Geometry over the whole run: no LED may coincide with the sensor; each lit LED must be seen
  // by some photodiode at some sampled instant.
  const size_t steps = static_cast<size_t>(std::floor(duration_s_ / kCheckStepS + 1e-9));
  for (int k = 0; k < kNumCarriers; ++k) {
    const LedParams& l = p_.led[k];
    if (!l.lit) continue;
    const std::string n = "led[" + std::to_string(k) + "]";
    bool seen = false;
    // t = 0, 10 ms, ... and the end of the run if it falls between two of those.
    const bool end_extra = duration_s_ > static_cast<double>(steps) * kCheckStepS + 1e-9;
    const size_t samples = steps + 1 + (end_extra ? 1 : 0);
    for (size_t i = 0; i < samples; ++i) {
      const double ts = i <= steps ? static_cast<double>(i) * kCheckStepS : duration_s_;
      const Pose pose = pose_at(ts);
      const double d = (l.position - pose.position).norm();
      if (d < kMinLedDistanceM)
        bad(n + ".position",
            "at least 1 mm from the sensor (it is " + num(d) + " m away at t = " + num(ts) +
                " s, sensor at " + vec(pose.position) + ")",
            vec(l.position));
      if (!seen) {
        const auto i_a = led_photocurrents(pose, l, p_.sensor);
        seen = i_a[0] > 0 || i_a[1] > 0 || i_a[2] > 0;
      }
    }
    if (!seen) {
      const Pose p0 = pose_at(0);
      const Eigen::Vector3d u = (l.position - p0.position).normalized();
      const Eigen::Vector3d bore = sensor_to_world(p0).col(2);
      const double off = std::acos(std::clamp(u.dot(bore), -1.0, 1.0)) / kDeg;
      const double emit = std::acos(std::clamp((-u).dot(l.axis.normalized()), -1.0, 1.0)) / kDeg;
      throw std::invalid_argument(
          "world." + n + " is behind the sensor for the whole run: no photodiode sees it at any " +
          "of the " + std::to_string(samples) + " instants sampled every " +
          num(kCheckStepS * 1000) + " ms (at t = 0 the LED is " + num(off) +
          " deg off the boresight, where the photodiodes see up to about 125 deg, and the " +
          "sensor is " + num(emit) + " deg off the LED's emission axis, which must be below 90 " +
          "deg). Move the LED (world." + n + ".position " + vec(l.position) + ", .axis " +
          vec(l.axis) + "), turn the sensor (world.trajectory.boresight), or set world." + n +
          ".lit = false");
    }
  }
}

Eigen::Vector3d World::position_at(double t_s) const {
  const TrajectoryParams& t = p_.trajectory;
  switch (t.kind) {
    case TrajectoryKind::Static:
      break;
    case TrajectoryKind::Raster: {
      const int rows = t.rows;
      const double wx = t.width_x_m;
      const double wy = rows > 1 ? t.width_y_m : 0.0;
      const double dy = rows > 1 ? wy / (rows - 1) : 0.0;
      const double len = rows * wx + wy;  // one pass: every row and every step
      double s = std::fmod(t.speed_m_s * t_s, 2 * len);
      if (s < 0) s += 2 * len;
      if (s > len) s = 2 * len - s;  // the return pass retraces the path
      const double seg = wx + dy;    // a row and the step after it
      int r = static_cast<int>(std::floor(s / seg));
      r = std::clamp(r, 0, rows - 1);
      const double u = s - r * seg;
      const double x0 = t.center.x() - wx / 2;
      double y = t.center.y() - wy / 2 + r * dy;
      double x;
      if (u <= wx) {
        x = r % 2 == 0 ? x0 + u : x0 + wx - u;
      } else {
        x = r % 2 == 0 ? x0 + wx : x0;
        y += u - wx;
      }
      return {x, y, t.center.z()};
    }
    case TrajectoryKind::Circle: {
      const double th = 2 * kPi * t_s / t.period_s;
      return t.center + t.radius_m * Eigen::Vector3d(std::cos(th), std::sin(th), 0);
    }
    case TrajectoryKind::Waypoints: {
      const auto& w = t.waypoints;
      if (t_s <= w.front()[0]) return {w.front()[1], w.front()[2], w.front()[3]};
      if (t_s >= w.back()[0]) return {w.back()[1], w.back()[2], w.back()[3]};
      const auto hi =
          std::upper_bound(w.begin(), w.end(), t_s,
                           [](double x, const std::array<double, 5>& e) { return x < e[0]; });
      const auto& b = *hi;
      const auto& a = *(hi - 1);
      const double f = (t_s - a[0]) / (b[0] - a[0]);
      return {a[1] + f * (b[1] - a[1]), a[2] + f * (b[2] - a[2]), a[3] + f * (b[3] - a[3])};
    }
  }
  return t.center;
}

double World::heading_at(double t_s) const {
  const TrajectoryParams& t = p_.trajectory;
  double h = t.heading_deg;
  if (t.kind == TrajectoryKind::Circle) {
    h += t.heading_amp_deg * std::sin(2 * kPi * t_s / t.heading_period_s);
  } else if (t.kind == TrajectoryKind::Waypoints) {
    const auto& w = t.waypoints;
    if (t_s <= w.front()[0]) {
      h += w.front()[4];
    } else if (t_s >= w.back()[0]) {
      h += w.back()[4];
    } else {
      const auto hi =
          std::upper_bound(w.begin(), w.end(), t_s,
                           [](double x, const std::array<double, 5>& e) { return x < e[0]; });
      const auto& b = *hi;
      const auto& a = *(hi - 1);
      h += a[4] + (t_s - a[0]) / (b[0] - a[0]) * (b[4] - a[4]);
    }
  }
  return h * kDeg;
}

Pose World::pose_at(double t_s) const {
  Pose pose;
  pose.position = position_at(t_s);
  pose.yaw = heading_at(t_s);
  pose.boresight_world = p_.trajectory.boresight.normalized();
  const VibrationParams& v = p_.vibration;
  const double w = 2 * kPi * v.freq_hz * t_s;
  pose.roll = v.roll_amp_deg * kDeg * std::sin(w);
  pose.pitch = v.pitch_amp_deg * kDeg * std::cos(w);
  if (!jitter_roll_.empty()) {
    // Millisecond k = floor(t / 1 ms); the 1 ns slack keeps t = j * 1e-3 in millisecond j.
    const double kf = std::floor(t_s * 1000.0 + 1e-6);
    const size_t last = jitter_roll_.size() - 1;
    const size_t k = kf <= 0 ? 0 : kf >= static_cast<double>(last) ? last : static_cast<size_t>(kf);
    pose.roll += jitter_roll_[k];
    pose.pitch += jitter_pitch_[k];
  }
  return pose;
}

SynthesisPoint World::point(uint64_t j) const {
  SynthesisPoint pt{};
  const Pose pose = pose_at(static_cast<double>(j) / 1000.0);
  for (int k = 0; k < kNumCarriers; ++k) {
    const std::array<double, 3> i = led_photocurrents(pose, p_.led[k], p_.sensor);
    for (int pd = 0; pd < kNumPhotodiodes; ++pd)
      pt.env[pd][k] = photocurrent_pa(i[static_cast<size_t>(pd)]);
  }
  const int32_t amb = photocurrent_pa(p_.ambient.dc_a);
  for (int pd = 0; pd < kNumPhotodiodes; ++pd) pt.ambient[pd] = amb;
  return pt;
}

Truth World::truth_at(double t_s) const {
  const Pose pose = pose_at(t_s);
  Truth tr;
  tr.t_us = to_micro(t_s);
  tr.x_um = to_micro(pose.position.x());
  tr.y_um = to_micro(pose.position.y());
  tr.z_um = to_micro(pose.position.z());
  tr.heading_urad = to_micro(pose.yaw);
  tr.roll_urad = to_micro(pose.roll);
  tr.pitch_urad = to_micro(pose.pitch);
  return tr;
}

}  // namespace hc::sim
