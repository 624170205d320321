// `hypercube monitor (--port PORT | --vboard FW.elf [--drive SET])`: a board in live mode, shown
// live on a local web page (hil/monitor_server.hpp) and as a one-line terminal status
// (docs/monitor.md). Exit 0 done, 2 bad input, 5 the board or link failed, 130 interrupted.
#include <unistd.h>

#include <cmath>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>

#include "hil/analog.hpp"
#include "hil/board_link.hpp"
#include "hil/monitor.hpp"
#include "hil/monitor_server.hpp"
#include "hil/recording.hpp"
#include "hil/session.hpp"
#include "hil/stimulus.hpp"
#include "sim/scenario.hpp"
#include "sim/vector_set.hpp"
#include "tools/command.hpp"

namespace hc::tools {

namespace {

volatile std::sig_atomic_t g_stop = 0;
extern "C" void on_monitor_signal(int) {
  g_stop = 1;
}

struct MonitorOpts {
  std::string port, vboard_elf, eeprom, drive, record_dir = ".";
  int http_port = 8350;
  bool no_web = false, status_line = false;
  double seconds = 0;  // 0: until Ctrl-C
};

std::string utc_now(const char* fmt) {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, fmt, std::gmtime(&t));
  return buf;
}

// The drive: the set's lock-in millivolts and lock lines on the virtual board's pins, armed on
// the Timer1 start of SET_MODE live (the analog mode's schedule, hil/analog.hpp), mapped with
// the board's own configuration (its channel map and lock pins): the board computes the frames
// with what it has stored.
void arm_drive(hil::VBoard& board, const proto::DeviceConfig& cfg, const std::string& dir) {
  const hil::Stimulus st = hil::load_stimulus(dir);
  const vec::VectorSet set(dir);
  hil::AnalogOptions ao;
  const hil::AnalogSchedule s =
      hil::analog_schedule(st.dir, cfg, st.setup, set.load("lockin"), set.load("adc"),
                           set.load("pll"), st.golden, set.manifest(), ao, board.config().avcc_mv);
  board.schedule_at_trigger(hil::kTimer1StartTrigger, s.adc, s.pins);
}

int run_monitor(const MonitorOpts& o) {
  if (!std::isfinite(o.seconds) || o.seconds < 0 || o.seconds > 1e7)
    throw std::invalid_argument("--seconds: a duration in seconds > 0 (or 0: until Ctrl-C)");
  if (o.http_port < 0 || o.http_port > 65535)
    throw std::invalid_argument("--http-port " + std::to_string(o.http_port) + ": 0..65535");
  if (!std::filesystem::is_directory(o.record_dir))
    throw std::invalid_argument("--record-dir " + o.record_dir + ": not a folder");

  hil::BoardLinkOptions bo;
  bo.port = o.port;
  bo.vboard_elf = o.vboard_elf;
  bo.eeprom_file = o.eeprom;
  bo.realtime = true;  // live mode at the board's 100 Hz, as on a real Mega
  if (!o.vboard_elf.empty()) hil::VBoard::set_simavr_log_level(1);
  hil::BoardLink board = hil::open_board_link(bo);
  hil::Session session(*board.transport, board.name);
  hil::BoardInfo bi;
  proto::DeviceConfig cfg{};
  try {
    bi = session.handshake(board.timing);
    session.set_mode(proto::kModeIdle, true);
    cfg = session.get_config().config;
  } catch (const hil::SessionError& e) {
    std::fprintf(stderr, "monitor: %s\n", e.what());
    return 5;
  }
  if (!o.drive.empty()) arm_drive(*board.vboard, cfg, o.drive);

  hil::MonitorInfo info;
  info.board = board.name;
  info.firmware = bi.firmware_version + " build " + bi.build_id;
  info.configuration = bi.eeprom_status;
  info.drive = o.drive;
  info.z_um = cfg.pipeline.z_um;
  info.coverage_half_angle_deg = sim::FirmwareParams().geometric_half_angle_deg;
  hil::MonitorState state(info);

  // Recording from the page: the HTTP thread opens and closes it, the frame loop writes to it.
  std::mutex rec_mu;
  std::unique_ptr<hil::RecordingWriter> rec;
  auto record = [&](bool start) -> std::string {
    std::lock_guard<std::mutex> l(rec_mu);
    if (start == static_cast<bool>(rec))
      return start ? "a recording is running already" : "no recording is running";
    if (!start) {
      rec->finish(hil::RecordingEnd::Clean, "stopped from the monitor");
      state.set_recording(false, rec->path(), rec->summary().frames);
      state.set_message("recording stopped: " + rec->path());
      rec.reset();
      return "";
    }
    std::string path = o.record_dir + "/monitor-" + utc_now("%Y%m%dT%H%M%SZ") + ".csv";
    for (int k = 2; std::filesystem::exists(path); ++k)
      path =
          o.record_dir + "/monitor-" + utc_now("%Y%m%dT%H%M%SZ") + "-" + std::to_string(k) + ".csv";
    try {
      rec = std::make_unique<hil::RecordingWriter>(
          path, std::vector<std::pair<std::string, std::string>>{
                    {"recording", "hypercube monitor, docs/recording.md"},
                    {"board", board.name},
                    {"firmware", info.firmware},
                    {"protocol", std::to_string(bi.hello.protocol_version)},
                    {"configuration", bi.eeprom_status},
                    {"started", utc_now("%Y-%m-%dT%H:%M:%SZ")}});
    } catch (const hil::RecordingError& e) {
      return e.what();
    }
    state.set_recording(true, path, 0);
    state.set_message("recording to " + path);
    return "";
  };

  std::unique_ptr<hil::MonitorServer> server;
  if (!o.no_web) {
    server = std::make_unique<hil::MonitorServer>(state, record);
    const int port = server->start(o.http_port);
    std::fprintf(stderr, "monitor: %s live at http://127.0.0.1:%d/\n", board.name.c_str(), port);
  }
  std::signal(SIGINT, on_monitor_signal);
  std::signal(SIGTERM, on_monitor_signal);
  const bool tty = isatty(STDERR_FILENO) != 0;
  const bool line = o.status_line || o.no_web;

  int rc = 0;
  try {
    session.set_mode(proto::kModeLive, true);
    const double t0 = session.now_s();
    double shown = t0, last_frame = t0;
    while (!g_stop) {
      const double now = session.now_s();
      if (o.seconds > 0 && now - t0 >= o.seconds) break;
      if (now - last_frame > 2.0) {
        state.set_message("no FRAME from " + board.name + " for 2 s");
        last_frame = now;
      }
      if (line && now - shown >= (tty ? 0.1 : 1.0)) {
        std::fprintf(stderr, tty ? "\r%s\033[K" : "%s\n", state.status_line().c_str());
        shown = now;
      }
      const auto m = session.receive(std::chrono::milliseconds(20));
      if (!m) continue;
      proto::FrameMsg f{};
      if (m->type != proto::msg::kFrame ||
          !proto::parse_frame(m->payload.data(), static_cast<uint16_t>(m->payload.size()), &f))
        continue;
      last_frame = m->host_time_s;
      std::lock_guard<std::mutex> l(rec_mu);
      if (rec) rec->write(f, m->host_time_s, session.counters());
      state.on_frame(f, m->host_time_s, session.counters());
    }
    if (g_stop && o.seconds > 0) rc = 130;
  } catch (const hil::SessionError& e) {
    std::fprintf(stderr, "%smonitor: %s\n", line && tty ? "\n" : "", e.what());
    rc = 5;
  }
  if (line && tty) std::fprintf(stderr, "\n");
  if (server) server->stop();
  {
    std::lock_guard<std::mutex> l(rec_mu);
    if (rec)
      rec->finish(rc == 5 ? hil::RecordingEnd::LinkLost : hil::RecordingEnd::Clean,
                  "monitor ended");
  }
  try {
    if (rc != 5) session.set_mode(proto::kModeIdle, false);
  } catch (const hil::SessionError&) {
  }
  if (board.vboard) board.vboard->stop();
  std::fprintf(stderr, "monitor: %llu frames, %.1f Hz at the end\n",
               static_cast<unsigned long long>(state.frames()), state.frame_rate_hz());
  return rc;
}

const CommandRegistrar kMonitor(68, [](CLI::App& app) {
  auto o = std::make_shared<MonitorOpts>();
  CLI::App* sub = app.add_subcommand(
      "monitor", "a board in live mode on a local web page and a terminal line (docs/monitor.md)");
  add_board_options(sub, o->port, o->vboard_elf);
  add_eeprom_option(sub, o->eeprom);
  sub->add_option("--drive", o->drive,
                  "virtual board: drive its ADC and lock pins with this vector set's lock-in "
                  "outputs (played once)")
      ->needs(sub->get_option("--vboard"));
  sub->add_option("--http-port", o->http_port, "port on 127.0.0.1 (default 8350; 0: any free)");
  sub->add_flag("--no-web", o->no_web, "no web page: the one-line terminal status only");
  sub->add_flag("--status-line", o->status_line, "the terminal status line beside the web page");
  sub->add_option("--record-dir", o->record_dir,
                  "folder of the recordings started from the page (default .)");
  sub->add_option("--seconds", o->seconds, "stop after this long (default: at Ctrl-C)");
  sub->callback([sub] { require_one_board(sub); });
  return std::pair<CLI::App*, Runner>(sub, [o] { return run_monitor(*o); });
});

}  // namespace

}  // namespace hc::tools
