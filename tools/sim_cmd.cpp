// `hypercube sim robot SCENARIO.toml -o DIR`: the mobile robot of Sensors 2017, §5.2 in closed
// loop (sim/robot_loop.hpp) with motion-capture, HyperCube or board feedback. Writes the run's
// frames (frames.csv), its summary (summary.json: tracking error, HyperCube error, command
// bounds) and the paper's Fig. 12/13/16 layout (robot.png: x, y and heading against time, and
// the XY path), and with --vectors the run as a vector set (docs/robot.md).
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <numbers>
#include <sstream>

#include "firmware/core/protocol.hpp"
#include "hil/board_link.hpp"
#include "hil/frame_compare.hpp"
#include "hil/harness.hpp"
#include "hil/session.hpp"
#include "hil/stimulus.hpp"
#include "plot/plot.hpp"
#include "sim/frames.hpp"
#include "sim/robot_loop.hpp"
#include "sim/vector_set.hpp"
#include "tools/command.hpp"
#include "tools/numeric_options.hpp"

namespace hc::tools {

namespace {

namespace fs = std::filesystem;
using namespace hc::sim::robot;

constexpr double kRad2Deg = 180.0 / std::numbers::pi;

struct RobotOpts {
  std::string scenario;
  std::string out;
  std::vector<std::string> overrides;
  std::vector<std::string> sensor_overrides;
  std::string feedback;
  double duration_s = 0;
  std::string vectors;
  std::string format = "png";
  std::string board_elf;
  std::string port;
  bool overwrite = false;
  bool quiet = false;
};

std::string num(double v, int prec = 6) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

std::string frames_csv(const RobotRun& run) {
  std::ostringstream o;
  o << "frame,t_s,ref_x_m,ref_y_m,ref_heading_deg,x_m,y_m,heading_deg,controlled,measured_valid,"
       "meas_x_m,meas_y_m,hc_flags,hc_x_m,hc_y_m,r_x_m_s,r_y_m_s,r_heading_rad_s,"
       "omega_ref_1,omega_ref_2,omega_ref_3,omega_ref_4,omega_1,omega_2,omega_3,omega_4\n";
  for (const RobotFrame& f : run.frames) {
    o << f.frame << "," << num(f.t_s, 3) << "," << num(f.ref[0]) << "," << num(f.ref[1]) << ","
      << num(f.ref[2] * kRad2Deg, 4) << "," << num(f.truth[0]) << "," << num(f.truth[1]) << ","
      << num(f.truth[2] * kRad2Deg, 4) << "," << (f.controlled ? 1 : 0) << ","
      << (f.measured_valid ? 1 : 0) << "," << num(f.measured[0]) << "," << num(f.measured[1])
      << ",";
    if (f.hc) {
      o << int(f.hc_flags) << "," << num(f.hc_x) << "," << num(f.hc_y) << ",";
    } else {
      o << ",,,";
    }
    for (int i = 0; i < 3; ++i) o << num(f.control.r[i]) << ",";
    for (int i = 0; i < 4; ++i) o << num(f.control.omega_ref[i], 4) << ",";
    for (int i = 0; i < 4; ++i) o << num(f.omega[i], 4) << (i < 3 ? "," : "\n");
  }
  return o.str();
}

// The paper's Fig. 12/13/16 layout: (A) x and (B) y against time, (C) heading, (D) y against x.
// Reference in green, the true pose (motion capture) in red, HyperCube (valid frames) in blue.
std::string plot_script(const RobotRun& run) {
  std::ostringstream d;
  d << "$run << EOD\n";
  for (const RobotFrame& f : run.frames) {
    d << num(f.t_s, 3) << " " << num(f.ref[0]) << " " << num(f.ref[1]) << " "
      << num(f.ref[2] * kRad2Deg, 4) << " " << num(f.truth[0]) << " " << num(f.truth[1]) << " "
      << num(f.truth[2] * kRad2Deg, 4) << "\n";
  }
  d << "EOD\n$hc << EOD\n";
  bool any = false;
  for (const RobotFrame& f : run.frames) {
    if (!f.hc || f.hc_flags != 0) continue;
    d << num(f.t_s - 0.005, 3) << " " << num(f.hc_x) << " " << num(f.hc_y) << "\n";
    any = true;
  }
  if (!any) d << "nan nan nan\n";
  d << "EOD\n";
  const RobotScenario& r = run.scenario;
  const std::string fb = r.feedback == Feedback::MotionCapture ? "motion capture"
                         : r.feedback == Feedback::HyperCube   ? "HyperCube (simulated)"
                                                               : "HyperCube (board)";
  const bool hc = run.chain_ran;
  std::ostringstream s;
  s << d.str();
  std::string title;
  for (char ch : r.name) title += ch == '_' ? std::string("\\_") : std::string(1, ch);
  s << "set multiplot layout 2,2 title '" << title << ": feedback from " << fb
    << "' font ',12'\nset grid\nset key outside top center horizontal maxrows 1 font ',9'\n";
  auto series = [&](int col_ref, int col_truth, int col_hc, const char* ylabel) {
    s << "set xlabel 'time (s)'\nset ylabel '" << ylabel << "'\n";
    s << "plot $run u 1:" << col_ref
      << " w l lw 2 lc rgb '#2ca02c' t 'reference', $run u 1:" << col_truth
      << " w l lw 1.5 lc rgb '#d62728' t 'motion capture'";
    if (hc && col_hc > 0) s << ", $hc u 1:" << col_hc << " w l lw 1 lc rgb '#1f77b4' t 'HyperCube'";
    s << "\n";
  };
  series(2, 5, 2, "x (m)");
  series(3, 6, 3, "y (m)");
  series(4, 7, 0, "heading (deg)");
  s << "set xlabel 'x (m)'\nset ylabel 'y (m)'\nset size ratio -1\n";
  s << "plot $run u 2:3 w l lw 2 lc rgb '#2ca02c' t 'reference', $run u 5:6 w l lw 1.5 lc rgb "
       "'#d62728' t 'motion capture'";
  if (hc) s << ", $hc u 2:3 w l lw 1 lc rgb '#1f77b4' t 'HyperCube'";
  s << "\nunset size\nunset multiplot\n";
  return s.str();
}

void print_summary(const RobotRun& run) {
  const RobotScenario& r = run.scenario;
  const RobotSummary& s = run.summary;
  std::printf("%s: feedback %s, %.2f s, %zu frames%s\n", r.name.c_str(), feedback_name(r.feedback),
              r.duration_s, s.frames, r.reconstruct ? ", HyperCube reconstruction" : "");
  std::printf(
      "  tracking (t >= %.1f s, %zu frames): rms %.2f mm, max %.2f mm; radial rms %.2f mm;"
      " heading rms %.3f deg, max %.3f deg\n",
      r.settle_s, s.tracked_frames, s.track_rms_m * 1e3, s.track_max_m * 1e3, s.radial_rms_m * 1e3,
      s.heading_rms_deg, s.heading_max_deg);
  std::printf(
      "  overshoot past the reference (initial offset %.3f m, %.3f m, %.1f deg): x %.2f mm,"
      " y %.2f mm, heading %.3f deg\n",
      r.initial_dx_m, r.initial_dy_m, r.initial_dpsi_deg, s.overshoot[0] * 1e3,
      s.overshoot[1] * 1e3, s.overshoot[2]);
  if (run.chain_ran) {
    std::printf("  HyperCube carrier %d (%s): %zu valid of %zu frames (first valid at %.2f s)\n",
                r.carrier, run.calibration_source.c_str(), s.hc[0].n, s.hc_frames, s.first_valid_s);
    std::printf(
        "    error X: bias %+.2f mm, sigma %.2f mm, max %.2f mm; Y: bias %+.2f mm, sigma"
        " %.2f mm, max %.2f mm\n",
        s.hc[0].bias_m * 1e3, s.hc[0].sigma_m * 1e3, s.hc[0].max_abs_m * 1e3, s.hc[1].bias_m * 1e3,
        s.hc[1].sigma_m * 1e3, s.hc[1].max_abs_m * 1e3);
  }
  std::printf(
      "  commands: |u12| <= %.3f m/s (bound %.3f), |u3| <= %.3f rad/s (bound %.3f), wheel"
      " refs <= %.2f rad/s (bound %.2f), torque <= %.2f N m: %s\n",
      s.max_u12, s.bounds.u12, s.max_u3, s.bounds.u3, s.max_wheel_ref, s.bounds.wheel[0], s.max_tau,
      s.bounds_ok ? "within bounds" : "BOUND EXCEEDED");
}

// The set's frames.csv against the run's HyperCube frames (flags, x, y of the fed carrier).
std::string compare_set(const std::string& dir, const RobotRun& run) {
  const vec::VectorSet set(dir);
  const vec::Table t = set.load("frames");
  const int c = run.scenario.carrier;
  const size_t cf = t.col("c" + std::to_string(c) + "_flags");
  const size_t cx = t.col("c" + std::to_string(c) + "_x_um");
  const size_t cy = t.col("c" + std::to_string(c) + "_y_um");
  if (t.rows() != run.frames.size())
    return "the set has " + std::to_string(t.rows()) + " frames, the run " +
           std::to_string(run.frames.size());
  const sim::FirmwareSetup fs_ = sim::firmware_setup_from_json(set.manifest()["firmware"], dir);
  size_t differ = 0;
  for (size_t k = 0; k < t.rows(); ++k) {
    const RobotFrame& f = run.frames[k];
    const double x = f.hc_x * 1e6, y = f.hc_y * 1e6;
    const double sx = static_cast<double>(fs_.led_xy_um[c][0] + t.at(k, cx));
    const double sy = static_cast<double>(fs_.led_xy_um[c][1] + t.at(k, cy));
    if (t.at(k, cf) != f.hc_flags || std::llround(sx - x) != 0 || std::llround(sy - y) != 0)
      ++differ;
  }
  return differ == 0 ? "" : std::to_string(differ) + " frames differ";
}

// (c) The firmware on a board in the loop, in HIL lockstep (hil/board_link, hil/harness): each
// frame's SAMPLES block (the chain's 60 codes, the lock bits, the Eq. 19 heading) goes out, the
// board's FRAME closes the loop. The host core computes the same frame beside it, so every frame
// is also checked bit for bit against the simulation (hil/frame_compare).
struct BoardFeedback {
  hil::BoardLink link;
  std::unique_ptr<hil::Session> session;
  fw::PipelineConfig config{};
  size_t frames = 0, mismatches = 0;
  int64_t first_mismatch = -1;
  std::chrono::milliseconds timeout{5000};
};

void open_board(BoardFeedback& b, const RobotOpts& o, const fw::PipelineConfig& cfg) {
  hil::BoardLinkOptions bo;
  bo.port = o.port;
  bo.vboard_elf = o.board_elf;
  bo.wait_for_client = true;
  b.link = hil::open_board_link(bo);
  b.session = std::make_unique<hil::Session>(*b.link.transport, b.link.name);
  b.session->handshake(b.link.timing);
  proto::DeviceConfig dc = proto::default_device_config();
  dc.pipeline = cfg;
  dc.heading_source = proto::kHeadingFromHost;
  dc.boot_mode = proto::kModeIdle;
  hil::start_lockstep(*b.session, dc);
  b.config = cfg;
}

std::vector<int64_t> board_frame(BoardFeedback& b, int64_t k,
                                 const std::vector<ChainConversion>& conv, const bool* locked,
                                 uint32_t heading) {
  const proto::SamplesMsg m = hil::samples_block(static_cast<uint32_t>(k), heading, locked, conv);
  const std::optional<proto::FrameMsg> f = b.session->exchange(m, b.timeout);
  if (!f)
    throw std::runtime_error(b.link.name + ": no FRAME for frame " + std::to_string(k) +
                             " within " + std::to_string(b.timeout.count()) +
                             " ms (link lost or board stopped)");
  std::vector<int64_t> row = sim::frame_row(b.config, k, conv, locked, heading);  // host core
  const bool same = hil::compare_frame(static_cast<uint32_t>(k), row, *f).empty();
  hil::put_compared_fields(*f, row);  // the loop runs on the board's numbers
  ++b.frames;
  if (!same) {
    ++b.mismatches;
    if (b.first_mismatch < 0) b.first_mismatch = k;
  }
  return row;
}

int run_sim_robot(const RobotOpts& o) {
  const char* who = "hypercube sim robot";
  std::vector<std::string> ov = o.overrides;
  if (!o.feedback.empty()) ov.push_back("run.feedback=\"" + o.feedback + "\"");
  if (o.duration_s > 0) ov.push_back("run.duration_s=" + num(o.duration_s, 6));
  RobotScenario r;
  sim::Scenario sensor;
  bool have_sensor = false;
  try {
    r = load_robot_scenario(o.scenario, ov);
    for (const std::string& s : o.sensor_overrides) r.sensor_overrides.push_back(s);
    const bool chain = r.feedback != Feedback::MotionCapture || r.reconstruct;
    if (chain || !o.vectors.empty()) {
      sensor = load_sensor_scenario(r);
      have_sensor = true;
    }
  } catch (const sim::ScenarioError& e) {
    std::fprintf(stderr, "%s: %s\n", who, e.what());
    return 2;
  }
  if (r.feedback == Feedback::Board && o.board_elf.empty() == o.port.empty()) {
    std::fprintf(stderr,
                 "%s: run.feedback = \"board\" needs exactly one board: --board FW.elf (the "
                 "virtual board) or --port PORT (a Mega running the firmware)\n",
                 who);
    return 2;
  }
  if (fs::exists(o.out) && !o.overwrite) {
    std::fprintf(stderr, "%s: %s exists: choose another folder or pass --overwrite\n", who,
                 o.out.c_str());
    return 2;
  }
  if (!o.vectors.empty() && fs::exists(o.vectors) && !o.overwrite) {
    std::fprintf(stderr, "%s: %s exists: choose another folder or pass --overwrite\n", who,
                 o.vectors.c_str());
    return 2;
  }
  RunOptions ro;
  const bool tty = !o.quiet && ::isatty(2);
  if (tty) {
    ro.progress = [](uint64_t done, uint64_t all) {
      std::fprintf(stderr, "\r  sim robot: frame %llu/%llu", static_cast<unsigned long long>(done),
                   static_cast<unsigned long long>(all));
      if (done == all) std::fprintf(stderr, "\n");
      std::fflush(stderr);
    };
  }
  RobotRun run;
  BoardFeedback board;
  RobotRun sim_run;  // board feedback: the same loop on the host core, for comparison
  try {
    if (r.feedback == Feedback::Board) {
      const sim::FirmwareSetup fws = sim::firmware_setup(sensor);
      try {
        open_board(board, o, fws.config);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "%s: board: %s\n", who, e.what());
        return 2;
      }
      ro.firmware = [&board](int64_t k, const std::vector<ChainConversion>& conv,
                             const bool* locked, uint32_t heading) {
        return board_frame(board, k, conv, locked, heading);
      };
    }
    run = run_robot(r, have_sensor ? &sensor : nullptr, ro);
    if (r.feedback == Feedback::Board) {
      board.session->set_mode(proto::kModeIdle, false);
      if (board.link.vboard) board.link.vboard->stop();
      RobotScenario rs = r;
      rs.feedback = Feedback::HyperCube;
      RunOptions so;
      so.progress = ro.progress;
      sim_run = run_robot(rs, &sensor, so);
    }
  } catch (const sim::ScenarioError& e) {
    std::fprintf(stderr, "%s: %s\n", who, e.what());
    return 2;
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "%s: %s: %s\n", who, o.scenario.c_str(), e.what());
    return 2;
  }
  nlohmann::json board_json;
  if (r.feedback == Feedback::Board) {
    // The true paths of the board's loop and the simulation's, frame by frame.
    double max_diff = 0;
    for (size_t k = 0; k < run.frames.size() && k < sim_run.frames.size(); ++k) {
      const Vec3 d = run.frames[k].truth - sim_run.frames[k].truth;
      max_diff = std::max(max_diff, std::hypot(d[0], d[1]));
    }
    board_json = {{"board", board.link.name},
                  {"frames", board.frames},
                  {"frames_differing_from_host_core", board.mismatches},
                  {"first_differing_frame", board.first_mismatch},
                  {"simulation_tracking_rms_mm", sim_run.summary.track_rms_m * 1e3},
                  {"simulation_tracking_max_mm", sim_run.summary.track_max_m * 1e3},
                  {"board_tracking_rms_mm", run.summary.track_rms_m * 1e3},
                  {"board_tracking_max_mm", run.summary.track_max_m * 1e3},
                  {"largest_path_difference_mm", max_diff * 1e3},
                  {"link",
                   {{"retries", board.session->counters().retries},
                    {"rx_dropped", board.session->counters().rx_dropped()},
                    {"board_seq_missing", board.session->counters().board_seq_missing}}}};
  }

  // Everything into a temporary folder, renamed into place at the end.
  const std::string tmp = o.out + ".tmp-" + std::to_string(::getpid());
  fs::remove_all(tmp);
  fs::create_directories(tmp);
  try {
    plot::write_file_atomic(tmp + "/frames.csv", frames_csv(run));
    nlohmann::json j = summary_json(run);
    if (!board_json.is_null()) j["board"] = board_json;
    plot::write_file_atomic(tmp + "/summary.json", j.dump(1) + "\n");
    const std::string plot = tmp + "/robot." + o.format;
    const std::string script = plot_script(run);
    const std::string err =
        o.format == "svg" ? plot::gnuplot_svg(plot, script) : plot::gnuplot_png(plot, script);
    if (!err.empty()) std::fprintf(stderr, "%s: warning: %s\n", who, err.c_str());
    fs::remove(tmp + "/robot." + o.format + ".gp");
    plot::write_file_atomic(tmp + "/robot.gp", script);
  } catch (...) {
    fs::remove_all(tmp);
    throw;
  }
  if (fs::exists(o.out)) fs::remove_all(o.out);
  fs::rename(tmp, o.out);
  print_summary(run);
  if (!board_json.is_null()) {
    std::printf("  board %s: %zu frames in lockstep, %zu differ from the host core%s\n",
                board.link.name.c_str(), board.frames, board.mismatches,
                board.mismatches
                    ? (" (first: frame " + std::to_string(board.first_mismatch) + ")").c_str()
                    : " (bit-exact)");
    std::printf(
        "  tracking: board rms %.2f mm, max %.2f mm; simulation rms %.2f mm, max %.2f mm;"
        " largest difference of the two true paths %.3f mm\n",
        run.summary.track_rms_m * 1e3, run.summary.track_max_m * 1e3,
        sim_run.summary.track_rms_m * 1e3, sim_run.summary.track_max_m * 1e3,
        board_json["largest_path_difference_mm"].get<double>());
  }
  std::printf("  wrote %s/{frames.csv,summary.json,robot.%s}\n", o.out.c_str(), o.format.c_str());

  if (!o.vectors.empty()) {
    const sim::Scenario ps = path_scenario(sensor, run);
    sim::Progress gp;
    if (tty) {
      gp = [](uint64_t done, uint64_t all) {
        std::fprintf(stderr, "\r  vector set: frame %llu/%llu",
                     static_cast<unsigned long long>(done), static_cast<unsigned long long>(all));
        if (done == all) std::fprintf(stderr, "\n");
        std::fflush(stderr);
      };
    }
    try {
      sim::generate_vector_set(
          ps, o.vectors, o.overwrite, gp,
          "closed-loop run of " + o.scenario + " (hypercube sim robot): " + r.description);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "%s: vector set: %s\n", who, e.what());
      return 2;
    }
    std::printf("  wrote the vector set %s", o.vectors.c_str());
    if (run.chain_ran) {
      const std::string d = compare_set(o.vectors, run);
      if (!d.empty()) {
        std::printf("\n");
        std::fprintf(stderr, "%s: the vector set's frames differ from the run's: %s\n", who,
                     d.c_str());
        return 1;
      }
      std::printf(": its frames are the closed loop's, frame for frame");
    }
    std::printf("\n");
  }
  return 0;
}

const CommandRegistrar reg(70, [](CLI::App& app) {
  auto o = std::make_shared<RobotOpts>();
  CLI::App* sim = app.add_subcommand("sim", "Closed-loop simulations (the mobile robot)");
  sim->require_subcommand(1);
  CLI::App* c = sim->add_subcommand(
      "robot",
      "The mecanum robot of the paper's Sec. 5.2 tracking its circle in closed loop, with "
      "motion-capture or HyperCube feedback (docs/robot.md)");
  c->add_option("scenario", o->scenario, "Robot scenario file (TOML, vectors/robot/)")
      ->required()
      ->check(CLI::ExistingFile);
  c->add_option("-o,--out", o->out, "Output folder (frames.csv, summary.json, robot.png)")
      ->required();
  c->add_option("--set", o->overrides, "Override a robot scenario key: --set run.duration_s=5");
  c->add_option("--sensor-set", o->sensor_overrides,
                "Override a key of the sensor scenario: --sensor-set chain.adc.noise_lsb=1");
  c->add_option("--feedback", o->feedback, "Shortcut for --set run.feedback=...")
      ->check(CLI::IsMember({"mocap", "hypercube", "board"}));
  c->add_option("--duration", o->duration_s, "Shortcut for --set run.duration_s=...")
      ->check(NumberIn(0.01, 600.0));
  c->add_option("--vectors", o->vectors, "Also write the run as a vector set to this folder");
  c->add_option("--format", o->format, "Plot format")
      ->capture_default_str()
      ->check(CLI::IsMember({"png", "svg"}));
  c->add_option("--board", o->board_elf,
                "Board feedback on the virtual board running this firmware ELF "
                "(build/<preset>/firmware/hypercube_fw.elf)")
      ->check(CLI::ExistingFile);
  c->add_option("--port", o->port, "Board feedback on a Mega running the firmware at this port");
  c->add_flag("--overwrite", o->overwrite, "Replace existing output folders");
  c->add_flag("--quiet", o->quiet, "No progress on stderr");
  return std::make_pair(sim, Runner([o, c] {
                          if (!c->parsed()) return 2;
                          return run_sim_robot(*o);
                        }));
});

}  // namespace

}  // namespace hc::tools
