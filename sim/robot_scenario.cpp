#include "sim/robot_scenario.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "sim/input_file.hpp"
#include "sim/toml_reader.hpp"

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

// The key table handed to the shared reader (sim/toml_reader.hpp).
const TomlSchema& schema() {
  static const TomlSchema s{robot_scenario_keys(),    {}, "docs/robot.md",
                            "run.feedback=hypercube", "", 0};
  return s;
}

std::string resolve(const std::string& origin, const std::string& p) {
  if (p.empty() || fs::path(p).is_absolute()) return p;
  return (fs::path(origin).parent_path() / p).lexically_normal().string();
}

}  // namespace

RobotScenario parse_robot_scenario(const std::string& text, const std::string& origin,
                                   const std::vector<std::string>& overrides) {
  const TomlReader r(schema(), text, origin, overrides);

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
