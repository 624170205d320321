#include "sim/robot_scenario.hpp"

#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "sim/input_file.hpp"

namespace hc::sim::robot {

namespace fs = std::filesystem;

const char* feedback_name(Feedback f) {
  switch (f) {
    case Feedback::MotionCapture:
      return "mocap";
    case Feedback::HyperCube:
      return "hypercube";
    case Feedback::Board:
      return "board";
  }
  return "?";
}

const std::vector<std::string>& robot_scenario_keys() {
  static const std::vector<std::string> keys = [] {
    std::vector<std::string> k = {"run.name",
                                  "run.description",
                                  "run.duration_s",
                                  "run.feedback",
                                  "run.reconstruct",
                                  "run.carrier",
                                  "run.latency_ms",
                                  "run.settle_s",
                                  "sensor.scenario",
                                  "sensor.calibration",
                                  "sensor.set",
                                  "robot.wheel_radius_m",
                                  "robot.half_length_m",
                                  "robot.half_width_m",
                                  "robot.mass_kg",
                                  "robot.iz_kg_m2",
                                  "robot.iw_kg_m2",
                                  "robot.friction_n_m_s",
                                  "robot.torque_limit_n_m",
                                  "wheel_pi.kp_n_m_s",
                                  "wheel_pi.ki_n_m",
                                  "reference.center_m",
                                  "reference.radius_m",
                                  "reference.period_s",
                                  "reference.heading_deg",
                                  "reference.heading_amp_deg",
                                  "reference.heading_period_s",
                                  "reference.start_s",
                                  "reference.ramp_s",
                                  "initial.offset_m",
                                  "initial.heading_offset_deg"};
    for (const char* axis : {"x", "y", "heading"}) {
      for (const char* g : {"a1", "a2", "m1", "m2", "m3"}) {
        k.push_back(std::string("control.") + axis + "." + g);
      }
    }
    return k;
  }();
  return keys;
}

namespace {

size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] != b[j - 1])});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

std::string leaf(const std::string& k) {
  const size_t p = k.rfind('.');
  return p == std::string::npos ? k : k.substr(p + 1);
}

std::string unknown_key(const std::string& key) {
  std::string best;
  size_t bd = SIZE_MAX;
  for (const std::string& k : robot_scenario_keys()) {
    const size_t d = std::min(edit_distance(key, k), edit_distance(leaf(key), leaf(k)) + 1);
    if (d < bd) {
      bd = d;
      best = k;
    }
  }
  return "unknown key '" + key + "': did you mean '" + best + "'? (docs/robot.md lists every key)";
}

bool known(const std::string& k) {
  const auto& ks = robot_scenario_keys();
  return std::find(ks.begin(), ks.end(), k) != ks.end();
}

bool known_table(const std::string& k) {
  for (const std::string& x : robot_scenario_keys()) {
    if (x.size() > k.size() && x.compare(0, k.size(), k) == 0 && x[k.size()] == '.') return true;
  }
  return false;
}

std::string pos(const std::string& origin, const toml::source_position& p) {
  return origin + ":" + std::to_string(p.line) + ":" + std::to_string(p.column);
}

// toml++ 3.3 reaches undefined behaviour on a few malformed inputs (docs/scenarios.md): a table
// header not starting with a key character, a non-ASCII byte outside a string or comment, '}'
// after '[' or ','. Robot files are plain ASCII, so this conservative check refuses any
// non-ASCII byte outside comments, and those bracket forms anywhere.
void check_safe_toml(const std::string& text, const std::string& origin) {
  size_t line = 1, col = 0;
  bool comment = false, at_start = true;
  char prev = 0;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    ++col;
    if (c == '\n') {
      ++line;
      col = 0;
      comment = false;
      at_start = true;
      continue;
    }
    if (comment) continue;
    auto fail = [&](const std::string& what) {
      throw ScenarioError(origin + ":" + std::to_string(line) + ":" + std::to_string(col) +
                          ": TOML syntax error: " + what);
    };
    if (static_cast<unsigned char>(c) >= 0x80) fail("a non-ASCII character outside a comment");
    if (c == '#') {
      comment = true;
      continue;
    }
    if (c == ' ' || c == '\t' || c == '\r') continue;
    if (at_start && c == '[') {
      size_t j = i + 1;
      if (j < text.size() && text[j] == '[') ++j;
      while (j < text.size() && (text[j] == ' ' || text[j] == '\t')) ++j;
      const char n = j < text.size() ? text[j] : '\n';
      const bool ok = (n >= 'a' && n <= 'z') || (n >= 'A' && n <= 'Z') || (n >= '0' && n <= '9') ||
                      n == '_' || n == '-' || n == '"' || n == '\'';
      if (!ok) fail("expected a table name after '['");
    }
    if (c == '}' && (prev == ',' || prev == '[')) fail("expected a value or ']', saw '}'");
    prev = c;
    at_start = false;
  }
}

std::vector<std::string> split(const std::string& k) {
  std::vector<std::string> out;
  std::stringstream ss(k);
  std::string part;
  while (std::getline(ss, part, '.')) out.push_back(part);
  return out;
}

std::string trim(const std::string& s) {
  const size_t a = s.find_first_not_of(" \t");
  if (a == std::string::npos) return "";
  return s.substr(a, s.find_last_not_of(" \t") - a + 1);
}

class Reader {
 public:
  Reader(std::string origin, toml::table root, std::map<std::string, std::string> over)
      : origin_(std::move(origin)), root_(std::move(root)), over_(std::move(over)) {}

  void check_keys() const {
    std::string m;
    walk(root_, "", m);
    if (!m.empty()) throw ScenarioError(m);
  }

  const toml::node* find(const std::string& key) const {
    const toml::node* n = &root_;
    for (const std::string& p : split(key)) {
      const toml::table* t = n->as_table();
      if (t == nullptr) return nullptr;
      n = t->get(p);
      if (n == nullptr) return nullptr;
    }
    return n;
  }

  std::string where(const std::string& key) const {
    auto it = over_.find(key);
    if (it != over_.end()) return it->second;
    const toml::node* n = find(key);
    if (n == nullptr || !n->source().begin) return origin_;
    return pos(origin_, n->source().begin);
  }
  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw ScenarioError(where(key) + ": " + what);
  }

  double number(const std::string& key, double def, double lo, double hi,
                const std::string& unit) const {
    const toml::node* n = find(key);
    if (n == nullptr) return def;
    double v = 0;
    if (auto i = n->value_exact<int64_t>()) {
      v = static_cast<double>(*i);
    } else if (auto d = n->value_exact<double>()) {
      v = *d;
    } else {
      fail(key, "expected a number for " + key + ", got " + type(*n));
    }
    if (!std::isfinite(v)) fail(key, "expected a finite number for " + key);
    if (v < lo || v > hi) {
      std::ostringstream m;
      m << key << " must be >= " << lo << " and <= " << hi << " (" << unit << "), got " << v;
      fail(key, m.str());
    }
    return v;
  }
  int64_t integer(const std::string& key, int64_t def, int64_t lo, int64_t hi) const {
    const toml::node* n = find(key);
    if (n == nullptr) return def;
    auto i = n->value_exact<int64_t>();
    if (!i) fail(key, "expected an integer for " + key + ", got " + type(*n));
    if (*i < lo || *i > hi)
      fail(key, key + " must be >= " + std::to_string(lo) + " and <= " + std::to_string(hi) +
                    ", got " + std::to_string(*i));
    return *i;
  }
  std::string string(const std::string& key, const std::string& def) const {
    const toml::node* n = find(key);
    if (n == nullptr) return def;
    auto s = n->value_exact<std::string>();
    if (!s) fail(key, "expected a string for " + key + ", got " + type(*n));
    return *s;
  }
  bool boolean(const std::string& key, bool def) const {
    const toml::node* n = find(key);
    if (n == nullptr) return def;
    auto b = n->value_exact<bool>();
    if (!b) fail(key, "expected true or false for " + key + ", got " + type(*n));
    return *b;
  }
  std::vector<double> numbers(const std::string& key, size_t count, const std::vector<double>& def,
                              double lo, double hi) const {
    const toml::node* n = find(key);
    if (n == nullptr) return def;
    const toml::array* a = n->as_array();
    if (a == nullptr || a->size() != count)
      fail(key, "expected an array of " + std::to_string(count) + " numbers for " + key);
    std::vector<double> v;
    for (const toml::node& e : *a) {
      double x = 0;
      if (auto i = e.value_exact<int64_t>()) {
        x = static_cast<double>(*i);
      } else if (auto d = e.value_exact<double>()) {
        x = *d;
      } else {
        fail(key, "expected numbers in " + key + ", got " + type(e));
      }
      if (!std::isfinite(x) || x < lo || x > hi) {
        std::ostringstream m;
        m << "each value of " << key << " must be finite, >= " << lo << " and <= " << hi;
        fail(key, m.str());
      }
      v.push_back(x);
    }
    return v;
  }
  std::vector<std::string> strings(const std::string& key) const {
    const toml::node* n = find(key);
    if (n == nullptr) return {};
    const toml::array* a = n->as_array();
    if (a == nullptr) fail(key, "expected an array of strings for " + key);
    std::vector<std::string> v;
    for (const toml::node& e : *a) {
      auto s = e.value_exact<std::string>();
      if (!s) fail(key, "expected strings in " + key + " (\"key=value\"), got " + type(e));
      v.push_back(*s);
    }
    return v;
  }

 private:
  static std::string type(const toml::node& n) {
    switch (n.type()) {
      case toml::node_type::string:
        return "a string";
      case toml::node_type::integer:
        return "an integer";
      case toml::node_type::floating_point:
        return "a number";
      case toml::node_type::boolean:
        return "a boolean";
      case toml::node_type::array:
        return "an array";
      case toml::node_type::table:
        return "a table";
      default:
        return "a date or time";
    }
  }
  void walk(const toml::table& t, const std::string& prefix, std::string& m) const {
    for (const auto& [k, v] : t) {
      const std::string key =
          prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
      if (v.is_table() && known_table(key)) {
        walk(*v.as_table(), key, m);
      } else if (!known(key)) {
        if (!m.empty()) m += "\n";
        const toml::source_position p = k.source().begin;
        m += (p ? pos(origin_, p) : where(key)) + ": " + unknown_key(key);
      }
    }
  }

  std::string origin_;
  toml::table root_;
  std::map<std::string, std::string> over_;
};

void apply_override(toml::table& root, const std::string& text,
                    std::map<std::string, std::string>& where) {
  const std::string ctx = "--set '" + text + "'";
  const size_t eq = text.find('=');
  if (eq == std::string::npos)
    throw ScenarioError(ctx + ": expected key.path=value (e.g. run.feedback=hypercube)");
  const std::string key = trim(text.substr(0, eq));
  const std::string val = trim(text.substr(eq + 1));
  if (!known(key)) throw ScenarioError(ctx + ": " + unknown_key(key));
  if (val.empty()) throw ScenarioError(ctx + ": no value after '=' for " + key);
  toml::table vt;
  bool ok = false;
  if (val.find_first_of("\r\n") == std::string::npos) {
    try {
      check_safe_toml("v = " + val, "--set");
      vt = toml::parse(std::string_view("v = " + val), std::string_view("--set"));
      ok = vt.size() == 1 && vt.contains("v");
    } catch (const toml::parse_error&) {
      ok = false;
    } catch (const ScenarioError&) {
      ok = false;
    }
  }
  if (!ok) {
    vt = toml::table{};
    vt.insert_or_assign("v", val);
  }
  const std::vector<std::string> parts = split(key);
  toml::table* t = &root;
  for (size_t i = 0; i + 1 < parts.size(); ++i) {
    toml::node* n = t->get(parts[i]);
    if (n == nullptr) {
      t->insert(parts[i], toml::table{});
      n = t->get(parts[i]);
    }
    if (!n->is_table())
      throw ScenarioError(ctx + ": '" + parts[i] + "' in the file is not a table");
    t = n->as_table();
  }
  t->insert_or_assign(parts.back(), *vt.get("v"));
  where[key] = ctx;
}

std::string resolve(const std::string& origin, const std::string& p) {
  if (p.empty() || fs::path(p).is_absolute()) return p;
  return (fs::path(origin).parent_path() / p).lexically_normal().string();
}

}  // namespace

RobotScenario parse_robot_scenario(const std::string& text, const std::string& origin,
                                   const std::vector<std::string>& overrides) {
  check_safe_toml(text, origin);
  toml::table root;
  try {
    root = toml::parse(std::string_view(text), std::string_view(origin));
  } catch (const toml::parse_error& e) {
    throw ScenarioError(pos(origin, e.source().begin) +
                        ": TOML syntax error: " + std::string(e.description()));
  }
  std::map<std::string, std::string> over;
  for (const std::string& o : overrides) apply_override(root, o, over);
  const Reader r(origin, std::move(root), over);
  r.check_keys();

  RobotScenario s;
  s.origin = origin;
  s.source_toml = text;
  s.name = r.string("run.name", fs::path(origin).stem().string());
  if (s.name.empty() ||
      s.name.find_first_not_of(
          "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-.") != std::string::npos)
    r.fail("run.name", "run.name must be letters, digits, '_', '-' or '.', got '" + s.name + "'");
  s.description = r.string("run.description", "");
  s.duration_s = r.number("run.duration_s", s.duration_s, 0.01, 600, "s");
  const std::string fb = r.string("run.feedback", "mocap");
  if (fb == "mocap") {
    s.feedback = Feedback::MotionCapture;
  } else if (fb == "hypercube") {
    s.feedback = Feedback::HyperCube;
  } else if (fb == "board") {
    s.feedback = Feedback::Board;
  } else {
    r.fail("run.feedback",
           "run.feedback must be one of \"mocap\", \"hypercube\", \"board\", got \"" + fb + "\"");
  }
  s.reconstruct = r.boolean("run.reconstruct", false);
  s.carrier = static_cast<int>(r.integer("run.carrier", 0, 0, 1));
  s.latency_ms = static_cast<int>(r.integer("run.latency_ms", 2, 2, 1000));
  s.settle_s = r.number("run.settle_s", s.settle_s, 0, 600, "s");

  const std::string sc = r.string("sensor.scenario", "");
  if (sc.empty())
    r.fail("sensor.scenario",
           "sensor.scenario is required: the sensor scenario (TOML) whose LEDs, ambient light, "
           "vibration, chain and firmware the robot carries, e.g. "
           "\"../accuracy/paper_robot.toml\"");
  s.sensor_scenario = resolve(origin, sc);
  s.calibration = resolve(origin, r.string("sensor.calibration", ""));
  s.sensor_overrides = r.strings("sensor.set");

  RobotParams& p = s.robot;
  p.geometry.wheel_radius_m =
      r.number("robot.wheel_radius_m", p.geometry.wheel_radius_m, 1e-3, 1, "m");
  p.geometry.half_length_m =
      r.number("robot.half_length_m", p.geometry.half_length_m, 1e-3, 10, "m");
  p.geometry.half_width_m = r.number("robot.half_width_m", p.geometry.half_width_m, 1e-3, 10, "m");
  p.mass_kg = r.number("robot.mass_kg", p.mass_kg, 1e-3, 1e4, "kg");
  p.iz_kg_m2 = r.number("robot.iz_kg_m2", p.iz_kg_m2, 1e-6, 1e4, "kg m^2");
  p.iw_kg_m2 = r.number("robot.iw_kg_m2", p.iw_kg_m2, 1e-8, 10, "kg m^2");
  p.friction_n_m_s = r.number("robot.friction_n_m_s", p.friction_n_m_s, 0, 100, "N m s/rad");
  p.torque_limit_n_m = r.number("robot.torque_limit_n_m", p.torque_limit_n_m, 1e-3, 1e3, "N m");
  s.wheel_pi.kp_n_m_s = r.number("wheel_pi.kp_n_m_s", s.wheel_pi.kp_n_m_s, 1e-6, 1e3, "N m s/rad");
  s.wheel_pi.ki_n_m = r.number("wheel_pi.ki_n_m", s.wheel_pi.ki_n_m, 0, 1e5, "N m/rad");

  const char* axes[3] = {"x", "y", "heading"};
  for (int i = 0; i < 3; ++i) {
    AxisGains& g = s.control.axis[i];
    const std::string b = std::string("control.") + axes[i] + ".";
    const std::string u = i < 2 ? "m/s" : "rad/s";
    g.a1 = r.number(b + "a1", g.a1, 1e-6, 1e3, "1/s");
    g.a2 = r.number(b + "a2", g.a2, 1e-6, 1e3, "1/s");
    g.m1 = r.number(b + "m1", g.m1, 1e-6, 1e3, u);
    g.m2 = r.number(b + "m2", g.m2, 1e-6, 1e3, u);
    g.m3 = r.number(b + "m3", g.m3, 1e-6, 1e3, u);
  }

  ReferenceParams& f = s.reference;
  const std::vector<double> c = r.numbers("reference.center_m", 2, {0, 0}, -1000, 1000);
  f.center_x_m = c[0];
  f.center_y_m = c[1];
  f.radius_m = r.number("reference.radius_m", f.radius_m, 0, 100, "m");
  f.period_s = r.number("reference.period_s", f.period_s, 0.1, 1e6, "s");
  f.heading_deg = r.number("reference.heading_deg", f.heading_deg, -360, 360, "deg");
  f.heading_amp_deg = r.number("reference.heading_amp_deg", f.heading_amp_deg, 0, 180, "deg");
  f.heading_period_s = r.number("reference.heading_period_s", f.heading_period_s, 0.1, 1e6, "s");
  f.start_s = r.number("reference.start_s", f.start_s, 0, 600, "s");
  f.ramp_s = r.number("reference.ramp_s", f.ramp_s, 0, 600, "s");
  const std::vector<double> o = r.numbers("initial.offset_m", 2, {0, 0}, -10, 10);
  s.initial_dx_m = o[0];
  s.initial_dy_m = o[1];
  s.initial_dpsi_deg = r.number("initial.heading_offset_deg", 0, -180, 180, "deg");
  return s;
}

RobotScenario load_robot_scenario(const std::string& path,
                                  const std::vector<std::string>& overrides) {
  std::string text;
  try {
    text = read_input_file(path, "robot scenario file");
  } catch (const InputFileError& e) {
    throw ScenarioError(e.what());
  }
  return parse_robot_scenario(text, path, overrides);
}

Scenario load_sensor_scenario(const RobotScenario& r) {
  std::vector<std::string> ov = r.sensor_overrides;
  if (!r.calibration.empty()) {
    if (!fs::exists(r.calibration))
      throw ScenarioError(r.origin + ": sensor.calibration: '" + r.calibration +
                          "' does not exist (a relative path is taken from the robot scenario's "
                          "folder); make one with hypercube calibrate");
    // Absolute: the sensor scenario resolves a relative path against its own folder.
    const std::string abs = fs::absolute(r.calibration).lexically_normal().string();
    std::string esc;
    for (char ch : abs) {
      if (ch == '"' || ch == '\\') esc += '\\';
      esc += ch;
    }
    ov.push_back("firmware.calibration=\"" + esc + "\"");
  }
  std::ostringstream d;
  d.precision(17);
  d << r.duration_s;
  ov.push_back("scenario.duration_s=" + d.str());
  return load_scenario(r.sensor_scenario, ov);
}

}  // namespace hc::sim::robot
