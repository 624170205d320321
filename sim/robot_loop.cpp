#include "sim/robot_loop.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <memory>
#include <numbers>
#include <stdexcept>

#include "sim/firmware_setup.hpp"
#include "sim/frames.hpp"
#include "sim/world.hpp"

namespace hc::sim::robot {

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;  // as sim/world.cpp: headings round-trip
constexpr int kMsPerFrame = 10;

void add_stats(AxisStats& s, double e, double& sum, double& sum2) {
  ++s.n;
  sum += e;
  sum2 += e * e;
  s.max_abs_m = std::max(s.max_abs_m, std::abs(e));
}

void finish_stats(AxisStats& s, double sum, double sum2) {
  if (s.n == 0) return;
  const double n = static_cast<double>(s.n);
  s.bias_m = sum / n;
  s.rms_m = std::sqrt(sum2 / n);
  s.sigma_m = std::sqrt(std::max(0.0, sum2 / n - s.bias_m * s.bias_m));
}

}  // namespace

RobotSummary summarize(const RobotScenario& r, const std::vector<RobotFrame>& frames) {
  RobotSummary s;
  s.frames = frames.size();
  s.bounds = control_bounds(r.control, r.robot.geometry);
  const double off[3] = {r.initial_dx_m, r.initial_dy_m, r.initial_dpsi_deg * kDeg};
  double t2 = 0, rad2 = 0, h2 = 0;
  double hs[2] = {0, 0}, hs2[2] = {0, 0};
  for (const RobotFrame& f : frames) {
    Vec3 e = f.truth - f.ref;
    e[2] = wrap_angle(e[2]);
    for (int i = 0; i < 3; ++i) {
      if (off[i] == 0) continue;
      const double past = off[i] > 0 ? -e[i] : e[i];
      s.overshoot[i] = std::max(s.overshoot[i], past * (i == 2 ? 1 / kDeg : 1.0));
    }
    if (f.t_s >= r.settle_s - 1e-9) {
      ++s.tracked_frames;
      const double d = std::hypot(e[0], e[1]);
      t2 += d * d;
      s.track_max_m = std::max(s.track_max_m, d);
      const double rad =
          std::hypot(f.truth[0] - r.reference.center_x_m, f.truth[1] - r.reference.center_y_m) -
          r.reference.radius_m;
      rad2 += rad * rad;
      s.radial_max_m = std::max(s.radial_max_m, std::abs(rad));
      h2 += e[2] * e[2];
      s.heading_max_deg = std::max(s.heading_max_deg, std::abs(e[2]) / kDeg);
    }
    if (f.hc) {
      ++s.hc_frames;
      if (f.hc_flags != 0) {
        ++s.hc_invalid;
      } else {
        if (s.first_valid_s < 0) s.first_valid_s = f.t_s;
        add_stats(s.hc[0], f.hc_x - f.truth_mid[0], hs[0], hs2[0]);
        add_stats(s.hc[1], f.hc_y - f.truth_mid[1], hs[1], hs2[1]);
      }
    }
    if (f.controlled) {
      for (int i = 0; i < 3; ++i) s.max_r[i] = std::max(s.max_r[i], std::abs(f.control.r[i]));
      s.max_u12 = std::max({s.max_u12, std::abs(f.control.u[0]), std::abs(f.control.u[1])});
      s.max_u3 = std::max(s.max_u3, std::abs(f.control.u[2]));
      s.max_wheel_ref = std::max(s.max_wheel_ref, f.control.omega_ref.cwiseAbs().maxCoeff());
    }
    s.max_wheel = std::max(s.max_wheel, f.omega.cwiseAbs().maxCoeff());
    s.max_tau = std::max(s.max_tau, f.tau.cwiseAbs().maxCoeff());
  }
  if (s.tracked_frames > 0) {
    const double n = static_cast<double>(s.tracked_frames);
    s.track_rms_m = std::sqrt(t2 / n);
    s.radial_rms_m = std::sqrt(rad2 / n);
    s.heading_rms_deg = std::sqrt(h2 / n) / kDeg;
  }
  for (int a = 0; a < 2; ++a) finish_stats(s.hc[a], hs[a], hs2[a]);
  // 1e-9 relative slack: the bounds are sums of the same doubles.
  const double slack = 1 + 1e-9;
  for (int i = 0; i < 3; ++i) s.bounds_ok &= s.max_r[i] <= s.bounds.r[i] * slack;
  s.bounds_ok &= s.max_u12 <= s.bounds.u12 * slack && s.max_u3 <= s.bounds.u3 * slack;
  s.bounds_ok &= s.max_wheel_ref <= s.bounds.wheel[0] * slack;
  return s;
}

RobotRun run_robot(const RobotScenario& r, const Scenario* sensor, const RunOptions& opts) {
  check_reference_params(r.reference);
  const bool chain_needed = r.feedback != Feedback::MotionCapture || r.reconstruct;
  if (chain_needed && sensor == nullptr)
    throw ScenarioError(r.origin + ": the HyperCube chain runs, but no sensor scenario was given");
  if (r.feedback == Feedback::Board && !opts.firmware)
    throw ScenarioError(r.origin +
                        ": run.feedback = \"board\" needs a board (hypercube sim robot --board "
                        "ELF or --port PORT)");
  const double dt = 1e-3;
  const int64_t frames = std::llround(r.duration_s * 100.0);
  const int latency = r.latency_ms;

  RobotRun run;
  run.scenario = r;
  run.chain_ran = chain_needed;

  const ReferencePoint ref0 = reference_at(r.reference, 0);
  RobotState init;
  init.x = ref0.pos[0] + r.initial_dx_m;
  init.y = ref0.pos[1] + r.initial_dy_m;
  init.psi = ref0.pos[2] + r.initial_dpsi_deg * kDeg;
  RobotPlant plant(r.robot, init);
  SlidingModeController ctrl(r.control, r.robot.geometry);
  WheelPi pi(r.wheel_pi, r.robot.torque_limit_n_m);

  // The sensor: its height and boresight from the sensor scenario, its tilt from the scenario's
  // vibration (a World on a static trajectory gives the same roll and pitch at every instant).
  double z = 0;
  Eigen::Vector3d boresight(0, 0, 1);
  std::unique_ptr<World> vib;
  std::unique_ptr<Chain> chain;
  FirmwareSetup fws;
  if (chain_needed) {
    z = sensor->world.trajectory.center.z();
    boresight = sensor->world.trajectory.boresight.normalized();
    WorldParams wp = sensor->world;
    wp.trajectory = TrajectoryParams();
    wp.trajectory.kind = TrajectoryKind::Static;
    wp.trajectory.center = Eigen::Vector3d(init.x, init.y, z);
    wp.trajectory.boresight = sensor->world.trajectory.boresight;
    vib = std::make_unique<World>(wp, r.duration_s);
    chain = std::make_unique<Chain>(chain_params(*sensor));
    fws = firmware_setup(*sensor);
    run.calibration_source = fws.calibration_source;
  }
  const int c = r.carrier;
  if (chain_needed && !sensor->world.led[c].lit)
    throw ScenarioError(r.origin + ": run.carrier = " + std::to_string(c) + " but led." +
                        std::to_string(c) + " of " + r.sensor_scenario +
                        " is absent: feed back a lit LED's carrier");

  // The sensor's pose every millisecond; the heading goes through degrees as a waypoint's does.
  std::vector<std::array<double, 5>>& path = run.path;
  path.reserve(static_cast<size_t>(frames * kMsPerFrame + latency + 2));
  auto record = [&](int64_t m) {
    const RobotState& s = plant.state();
    path.push_back({static_cast<double>(m) / 1000.0, s.x, s.y, z, s.psi / kDeg});
  };
  std::deque<std::pair<int64_t, Vec4>> pending;  // (ms it applies from, wheel references)
  Vec4 omega_ref = Vec4::Zero();
  Vec4 tau = Vec4::Zero();
  int64_t m = 0;
  record(0);
  auto advance_to = [&](int64_t end) {
    while (m < end) {
      while (!pending.empty() && pending.front().first <= m) {
        omega_ref = pending.front().second;
        pending.pop_front();
      }
      tau = pi.update(omega_ref, plant.state().omega, dt);
      plant.step(tau, dt);
      ++m;
      record(m);
    }
  };
  auto pose_of = [&](int64_t ms) {
    const auto& p = path[static_cast<size_t>(ms)];
    return Vec3(p[1], p[2], p[4] * kDeg);
  };

  PointSource src;
  if (chain_needed) {
    src = [&](uint64_t j) {
      if (j >= path.size()) throw std::logic_error("robot loop: envelope point past the plant");
      const auto& p = path[j];
      Pose pose = vib->pose_at(static_cast<double>(j) / 1000.0);  // roll, pitch
      pose.position = Eigen::Vector3d(p[1], p[2], p[3]);
      pose.yaw = p[4] * kDeg;
      pose.boresight_world = boresight;
      SynthesisPoint pt{};
      for (int k = 0; k < kNumCarriers; ++k) {
        const std::array<double, 3> i =
            led_photocurrents(pose, sensor->world.led[k], sensor->world.sensor);
        for (int pd = 0; pd < kNumPhotodiodes; ++pd)
          pt.env[pd][k] = photocurrent_pa(i[static_cast<size_t>(pd)]);
      }
      const int32_t amb = photocurrent_pa(sensor->world.ambient.dc_a);
      for (int pd = 0; pd < kNumPhotodiodes; ++pd) pt.ambient[pd] = amb;
      return pt;
    };
  }
  FirmwareFn firmware = opts.firmware;
  if (!firmware && chain_needed) {
    const fw::PipelineConfig cfg = fws.config;
    firmware = [cfg](int64_t k, const std::vector<ChainConversion>& conv, const bool* locked,
                     uint32_t heading) { return frame_row(cfg, k, conv, locked, heading); };
  }

  run.frames.reserve(static_cast<size_t>(frames));
  ChainFrame cf;
  FrameLock lock;
  bool have_measurement = false;
  Vec3 estimate = Vec3::Zero();
  Vec3 last_r = Vec3::Zero();
  for (int64_t k = 0; k < frames; ++k) {
    const int64_t end_ms = (k + 1) * kMsPerFrame;
    advance_to(end_ms + latency);
    RobotFrame f;
    f.frame = k;
    f.t_s = static_cast<double>(end_ms) / 1000.0;
    f.truth = pose_of(end_ms);
    f.truth_mid = pose_of(end_ms - kMsPerFrame / 2);
    f.omega = Vec4::Zero();
    bool valid = false;
    if (chain_needed) {
      chain->run_frame(src, cf);
      const int64_t heading_urad = std::llround(f.truth_mid[2] * 1e6);
      const std::vector<int64_t> row = firmware(k, cf.conversions, lock.update(cf.locked),
                                                heading_turns_from_urad(heading_urad));
      f.hc = true;
      f.hc_flags = static_cast<uint8_t>(row[frames_col(c, "flags")]);
      f.hc_x = static_cast<double>(fws.led_xy_um[c][0] + row[frames_col(c, "x_um")]) * 1e-6;
      f.hc_y = static_cast<double>(fws.led_xy_um[c][1] + row[frames_col(c, "y_um")]) * 1e-6;
      valid = f.hc_flags == 0;
    }
    const ReferencePoint ref = reference_at(r.reference, f.t_s);
    f.ref = ref.pos;
    Vec3 meas;
    bool measured = false;
    if (r.feedback == Feedback::MotionCapture) {
      meas = f.truth;
      measured = true;
    } else if (valid) {
      meas = Vec3(f.hc_x, f.hc_y, f.truth[2]);  // heading from motion capture (§5.2.7)
      measured = true;
    }
    if (measured) {
      estimate = meas;
      have_measurement = true;
    } else if (have_measurement) {
      estimate += last_r * 0.01;  // dead reckoning on the last command
      estimate[2] = f.truth[2];
    }
    if (have_measurement) {
      f.controlled = true;
      f.measured_valid = measured;
      f.measured = estimate;
      f.control = ctrl.update(estimate, ref.pos, ref.vel, 0.01);
      last_r = f.control.r;
      pending.emplace_back(end_ms + latency, f.control.omega_ref);
    }
    f.omega = plant.state().omega;
    f.tau = tau;
    run.frames.push_back(f);
    if (opts.progress && ((k + 1) % 50 == 0 || k + 1 == frames))
      opts.progress(static_cast<uint64_t>(k + 1), static_cast<uint64_t>(frames));
  }
  run.summary = summarize(r, run.frames);
  return run;
}

Scenario path_scenario(const Scenario& sensor, const RobotRun& run) {
  Scenario s = sensor;
  s.name = run.scenario.name;
  s.description = "closed-loop run of " + run.scenario.origin + " (hypercube sim robot, feedback " +
                  feedback_name(run.scenario.feedback) + "): " + run.scenario.description;
  s.duration_s = run.scenario.duration_s;
  TrajectoryParams& t = s.world.trajectory;
  t.kind = TrajectoryKind::Waypoints;
  t.heading_deg = 0;
  t.waypoints_csv = "(the robot's simulated path, 1 ms waypoints)";
  t.waypoints = run.path;
  return s;
}

nlohmann::json summary_json(const RobotRun& run) {
  const RobotScenario& r = run.scenario;
  const RobotSummary& s = run.summary;
  nlohmann::json j;
  j["scenario"] = {{"name", r.name},
                   {"file", r.origin},
                   {"description", r.description},
                   {"feedback", feedback_name(r.feedback)},
                   {"reconstruct", r.reconstruct},
                   {"carrier", r.carrier},
                   {"duration_s", r.duration_s},
                   {"latency_ms", r.latency_ms},
                   {"settle_s", r.settle_s},
                   {"sensor_scenario", r.sensor_scenario},
                   {"initial_offset", {r.initial_dx_m, r.initial_dy_m, r.initial_dpsi_deg}}};
  if (run.chain_ran) j["scenario"]["calibration"] = run.calibration_source;
  j["frames"] = s.frames;
  j["tracking"] = {{"frames", s.tracked_frames},
                   {"rms_mm", s.track_rms_m * 1e3},
                   {"max_mm", s.track_max_m * 1e3},
                   {"radial_rms_mm", s.radial_rms_m * 1e3},
                   {"radial_max_mm", s.radial_max_m * 1e3},
                   {"heading_rms_deg", s.heading_rms_deg},
                   {"heading_max_deg", s.heading_max_deg},
                   {"overshoot_mm", {s.overshoot[0] * 1e3, s.overshoot[1] * 1e3}},
                   {"overshoot_heading_deg", s.overshoot[2]}};
  if (run.chain_ran) {
    auto axis = [](const AxisStats& a) {
      return nlohmann::json{{"frames", a.n},
                            {"bias_mm", a.bias_m * 1e3},
                            {"sigma_mm", a.sigma_m * 1e3},
                            {"rms_mm", a.rms_m * 1e3},
                            {"max_abs_mm", a.max_abs_m * 1e3}};
    };
    j["hypercube"] = {{"frames", s.hc_frames},
                      {"invalid_frames", s.hc_invalid},
                      {"first_valid_s", s.first_valid_s},
                      {"x", axis(s.hc[0])},
                      {"y", axis(s.hc[1])}};
  }
  j["bounds"] = {{"ok", s.bounds_ok},
                 {"max_r", {s.max_r[0], s.max_r[1], s.max_r[2]}},
                 {"bound_r", {s.bounds.r[0], s.bounds.r[1], s.bounds.r[2]}},
                 {"max_u12_m_s", s.max_u12},
                 {"bound_u12_m_s", s.bounds.u12},
                 {"max_u3_rad_s", s.max_u3},
                 {"bound_u3_rad_s", s.bounds.u3},
                 {"max_wheel_ref_rad_s", s.max_wheel_ref},
                 {"bound_wheel_rad_s", s.bounds.wheel[0]},
                 {"max_wheel_rad_s", s.max_wheel},
                 {"max_torque_n_m", s.max_tau}};
  return j;
}

}  // namespace hc::sim::robot
