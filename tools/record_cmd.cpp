// `hypercube record (--port PORT | --vboard FW.elf [--drive SET]) -o RUN [--seconds S]`: puts
// the board in live mode and writes every FRAME to RUN as it arrives (hil/recording.hpp,
// docs/recording.md). Ends on --seconds (host clock), Ctrl-C/SIGTERM, a board that stops
// sending, or a lost link; the recording's end line says which. Exit 0 clean, 2 bad input, 5 the
// board or link failed, 130 interrupted before --seconds ran out. With --drive, the set's
// lock-in millivolts and lock lines drive the virtual board's pins (hil/analog.hpp) and the
// recording is checked end to end: exit 1 if a frame differs from the host core on the codes the
// board converted, 4 if its accuracy against the set's truth differs from the set's own.
#include <unistd.h>

#include <cmath>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "hil/analog.hpp"
#include "hil/board_config.hpp"
#include "hil/board_link.hpp"
#include "hil/harness.hpp"
#include "hil/recording.hpp"
#include "hil/session.hpp"
#include "hil/stimulus.hpp"
#include "sim/analyze.hpp"
#include "tools/command.hpp"

namespace hc::tools {

namespace {

volatile std::sig_atomic_t g_stop = 0;
extern "C" void on_record_signal(int) {
  g_stop = 1;
}

struct RecordOpts {
  std::string port, vboard_elf, eeprom, out, drive;
  std::string calibration = "set";  // --drive: the set's calibration, or the board's stored one
  double seconds = 0;               // 0: until Ctrl-C
  double silence_s = 1.0;
  bool quiet = false;
};

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

// The statistics analyze computes on a frames table against its truth: carrier 0's.
sim::TrackStats carrier0_stats(const vec::Table& frames, const vec::Table& truth,
                               const hil::Stimulus& st, const std::string& what) {
  const sim::Analysis a = sim::analyze_vector_set(frames, truth, st.setup, 0, {}, what);
  return a.stats.at(0);
}

vec::Table rows_of(const vec::Table& t, size_t first, size_t n) {
  vec::Table out;
  out.columns = t.columns;
  const size_t w = t.columns.size();
  out.data.assign(t.data.begin() + static_cast<long>(first * w),
                  t.data.begin() + static_cast<long>((first + n) * w));
  return out;
}

// --drive: the set's part drives the pins (hil::run_analog), each FRAME written as it arrives;
// then the end-to-end check. Returns the exit code.
int record_driven(const RecordOpts& o, hil::BoardLink& board, hil::Session& session,
                  const hil::Stimulus& st, hil::RecordingWriter& rec, bool tty) {
  const uint32_t frames =
      o.seconds > 0 ? static_cast<uint32_t>(std::llround(o.seconds * 100)) : 0;  // 100 Hz frames
  hil::HarnessOptions ho;
  ho.mode = hil::HilMode::Analog;
  ho.max_frames = frames;
  ho.should_stop = [] { return g_stop != 0; };
  hil::AnalogOptions ao;
  double shown_s = 0;
  ao.on_frame = [&](const proto::FrameMsg& f, double host_t) {
    rec.write(f, host_t, session.counters());
    if (tty && host_t - shown_s >= 0.5) {
      std::fprintf(stderr, "\rrecord: %llu frames driven by %s   ",
                   static_cast<unsigned long long>(rec.summary().frames), st.name.c_str());
      shown_s = host_t;
    }
  };
  hil::SetResult r;
  std::string reason;
  hil::RecordingEnd end = hil::RecordingEnd::Clean;
  try {
    r = hil::run_analog(*board.vboard, session, st, ho, ao);
  } catch (const hil::SessionError& e) {
    end = e.kind() == hil::SessionErrorKind::Closed ? hil::RecordingEnd::LinkLost
                                                    : hil::RecordingEnd::BoardSilent;
    reason = e.what();
  }
  if (tty) std::fprintf(stderr, "\n");
  if (end == hil::RecordingEnd::Clean && g_stop) {
    end = hil::RecordingEnd::Interrupted;
    reason = "stopped by a signal";
  } else if (end == hil::RecordingEnd::Clean && r.link.frames_lost > 0) {
    end = hil::RecordingEnd::BoardSilent;
    reason = r.link.failure;
  }
  rec.finish(end, reason);
  board.vboard->stop();
  const auto& s = rec.summary();
  std::fprintf(stderr, "record: %s: %llu frames (%llu missing) in %.3f s of board time%s%s -> %s\n",
               hil::recording_end_word(end), static_cast<unsigned long long>(s.frames),
               static_cast<unsigned long long>(s.frames_missing), s.board_s,
               reason.empty() ? "" : "; ", reason.c_str(), o.out.c_str());
  if (end != hil::RecordingEnd::Clean) return end == hil::RecordingEnd::Interrupted ? 130 : 5;
  // 1. Every recorded frame against the host core on the codes the board converted.
  std::printf("drive %s: %u of %u recorded frames equal the host core on the board's ADC codes\n",
              st.name.c_str(), r.frames_exact, r.frames_compared);
  // 2. Accuracy against the set's truth: the board's frames and the set's own, same frames.
  vec::Table bf, bt;
  hil::board_frame_tables(r.records, st, &bf, &bt);
  const size_t n = r.records.size();
  const sim::TrackStats b = carrier0_stats(bf, bt, st, o.out);
  const sim::TrackStats g =
      carrier0_stats(rows_of(st.golden, 0, n), rows_of(st.truth, 0, n), st, st.dir);
  std::printf("  carrier 0 (mm)      used  sigmaX  sigmaY    mean     p95\n");
  for (const auto& [name, t] : {std::pair<const char*, const sim::TrackStats*>{"recording", &b},
                                std::pair<const char*, const sim::TrackStats*>{"set frames", &g}})
    std::printf("  %-16s %7zu %7.3f %7.3f %7.3f %7.3f\n", name, t->n, 1e3 * t->x.sigma,
                1e3 * t->y.sigma, 1e3 * t->mean_error, 1e3 * t->p95_error);
  // The board converts whole millivolts with simavr's transfer, not the set's ADC model, so its
  // codes (and frames) are not the golden ones: the statistics agree within 5 % each.
  if (o.calibration == "board") {
    // The board's own calibration is not the one the set's frames were made with: its accuracy
    // is the figure to read, not a match to check.
    std::printf("  accuracy of the board's calibration above; the set frames' is the set's\n");
    return r.frames_exact == r.frames_compared && r.frames_compared == n ? 0 : 1;
  }
  auto close = [](double a, double e) { return std::abs(a - e) <= 0.05 * std::abs(e) + 1e-6; };
  const bool acc = b.n == g.n && close(b.x.sigma, g.x.sigma) && close(b.y.sigma, g.y.sigma) &&
                   close(b.mean_error, g.mean_error) && close(b.p95_error, g.p95_error);
  std::printf("  accuracy %s the set's own within 5 %%\n", acc ? "matches" : "DIFFERS from");
  if (r.frames_exact != r.frames_compared || r.frames_compared != n) return 1;
  return acc ? 0 : 4;
}

int run_record(const RecordOpts& o) {
  if (!std::isfinite(o.seconds) || o.seconds < 0 || o.seconds > 1e7)
    throw std::invalid_argument("--seconds " + std::to_string(o.seconds) +
                                ": a duration in seconds, > 0 (or 0: until Ctrl-C)");
  if (!std::isfinite(o.silence_s) || o.silence_s < 0.05 || o.silence_s > 3600)
    throw std::invalid_argument("--silence " + std::to_string(o.silence_s) +
                                ": seconds in [0.05, 3600]");
  if (std::filesystem::exists(o.out))
    throw std::invalid_argument(o.out +
                                ": exists; a recording is never overwritten, give another name");

  std::optional<hil::Stimulus> drive;
  if (!o.drive.empty()) {
    if (o.vboard_elf.empty())
      throw std::invalid_argument("--drive drives the virtual board's ADC pins: it needs --vboard");
    drive = hil::load_stimulus(o.drive);
  }
  hil::BoardLinkOptions bo;
  bo.port = o.port;
  bo.vboard_elf = o.vboard_elf;
  bo.eeprom_file = o.eeprom;
  // Live mode: frames at the board's 100 Hz, as on a real Mega; driven, the injection is on the
  // emulated clock and the board runs as fast as the host can.
  bo.realtime = !drive;
  if (!o.vboard_elf.empty()) hil::VBoard::set_simavr_log_level(1);
  hil::BoardLink board = hil::open_board_link(bo);
  hil::Session session(*board.transport, board.name);
  if (!o.quiet) std::fprintf(stderr, "record: handshake with %s ...\n", board.name.c_str());
  hil::BoardInfo bi;
  try {
    bi = session.handshake(board.timing);
    session.set_mode(proto::kModeIdle, true);
  } catch (const hil::SessionError& e) {
    std::fprintf(stderr, "record: %s\n", e.what());
    return 5;
  }

  std::string configuration = drive ? "the set's (" + o.drive + ")" : bi.eeprom_status;
  if (drive && o.calibration == "board") {
    // The set drives the pins; the calibration and Z are the ones the board holds (its EEPROM,
    // e.g. after `board push`), so the recording shows what that calibration measures and the
    // host core checks the frames with it.
    try {
      const proto::DeviceConfig held = session.get_config().config;
      const sim::CalibrationFile cal = hil::calibration_of(held, nlohmann::json::object());
      drive->config = hil::with_calibration(drive->config, cal);
      drive->setup.config = drive->config.pipeline;
      char crc[16];
      std::snprintf(crc, sizeof crc, "0x%04X", hil::config_crc(held));
      configuration = "the set's (" + o.drive + ") with the board's calibration and Z (CRC " + crc +
                      ", " + bi.eeprom_status + ")";
    } catch (const hil::SessionError& e) {
      std::fprintf(stderr, "record: reading the board's calibration: %s\n", e.what());
      return 5;
    }
  }
  std::vector<std::pair<std::string, std::string>> meta = {
      {"recording", "hypercube record, docs/recording.md"},
      {"board", board.name},
      {"firmware", bi.firmware_version + " build " + bi.build_id},
      {"protocol", std::to_string(bi.hello.protocol_version)},
      {"configuration", configuration}};
  if (drive)
    meta.emplace_back("drive", o.drive +
                                   ": its lock-in voltages and lock lines on the ADC pins, "
                                   "set frame n as live frame n");
  meta.emplace_back("started", utc_now());
  hil::RecordingWriter rec(o.out, meta);
  std::signal(SIGINT, on_record_signal);
  std::signal(SIGTERM, on_record_signal);
  const bool tty = !o.quiet && isatty(STDERR_FILENO) != 0;
  if (drive) return record_driven(o, board, session, *drive, rec, tty);
  const auto silence = std::chrono::milliseconds(static_cast<long>(o.silence_s * 1000));

  hil::RecordingEnd end = hil::RecordingEnd::Clean;
  std::string reason;
  double t_start = 0, last_frame_s = 0, shown_s = 0;
  uint64_t shown_frames = 0;
  try {
    session.set_mode(proto::kModeLive, true);
    t_start = last_frame_s = shown_s = session.now_s();
    while (true) {
      if (g_stop) {
        end = o.seconds > 0 ? hil::RecordingEnd::Interrupted : hil::RecordingEnd::Clean;
        reason = "stopped by a signal";
        break;
      }
      const double now = session.now_s();
      if (o.seconds > 0 && now - t_start >= o.seconds) break;
      if (now - last_frame_s > o.silence_s) {
        end = hil::RecordingEnd::BoardSilent;
        char buf[64];
        std::snprintf(buf, sizeof buf, " for %g s", o.silence_s);
        reason =
            "no FRAME from " + board.name + buf + " (board reset, unpowered, or left live mode?)";
        break;
      }
      // Short waits: a signal or the end of --seconds is seen within 50 ms.
      const auto m = session.receive(std::min(silence, std::chrono::milliseconds(50)));
      if (!m) continue;
      proto::FrameMsg f{};
      if (m->type != proto::msg::kFrame ||
          !proto::parse_frame(m->payload.data(), static_cast<uint16_t>(m->payload.size()), &f))
        continue;
      last_frame_s = m->host_time_s;
      rec.write(f, m->host_time_s, session.counters());
      if (tty && m->host_time_s - shown_s >= 0.5) {
        const uint64_t n = rec.summary().frames;
        std::fprintf(stderr, "\rrecord: %llu frames, %.1f Hz, %.1f s, %llu missing   ",
                     static_cast<unsigned long long>(n),
                     static_cast<double>(n - shown_frames) / (m->host_time_s - shown_s),
                     m->host_time_s - t_start,
                     static_cast<unsigned long long>(rec.summary().frames_missing));
        shown_s = m->host_time_s;
        shown_frames = n;
      }
    }
  } catch (const hil::SessionError& e) {
    end = e.kind() == hil::SessionErrorKind::Closed ? hil::RecordingEnd::LinkLost
                                                    : hil::RecordingEnd::BoardSilent;
    reason = e.what();
  }
  if (tty) std::fprintf(stderr, "\n");
  if (end != hil::RecordingEnd::LinkLost) {
    try {
      session.set_mode(proto::kModeIdle, false);  // leave the board quiet; best effort
    } catch (const hil::SessionError&) {
    }
  }
  rec.finish(end, reason);
  if (board.vboard) board.vboard->stop();
  const auto& s = rec.summary();
  std::fprintf(stderr, "record: %s: %llu frames (%llu missing) in %.3f s of board time%s%s -> %s\n",
               hil::recording_end_word(end), static_cast<unsigned long long>(s.frames),
               static_cast<unsigned long long>(s.frames_missing), s.board_s,
               reason.empty() ? "" : "; ", reason.c_str(), o.out.c_str());
  switch (end) {
    case hil::RecordingEnd::Clean:
      return 0;
    case hil::RecordingEnd::Interrupted:
      return 130;
    default:
      return 5;
  }
}

const CommandRegistrar kRecord(65, [](CLI::App& app) {
  auto o = std::make_shared<RecordOpts>();
  CLI::App* sub = app.add_subcommand(
      "record",
      "record a board in live mode: every FRAME as it arrives, flushed line by line "
      "(docs/recording.md)");
  add_board_options(sub, o->port, o->vboard_elf);
  add_eeprom_option(sub, o->eeprom);
  sub->add_option("--drive", o->drive,
                  "--vboard: the vector set whose lock-in voltages and lock lines drive the ADC "
                  "pins; the recording is then checked against the host core and the set's "
                  "accuracy (--seconds: that much of the set)")
      ->check(CLI::ExistingDirectory);
  sub->add_option("--calibration", o->calibration,
                  "--drive: run the set's calibration (set, the default) or the one stored on "
                  "the board (board: what `board push` wrote), checked against the host core "
                  "with it")
      ->check(CLI::IsMember({"set", "board"}));
  sub->add_option("-o,--out", o->out, "the recording to create (never overwritten)")->required();
  sub->add_option("--seconds", o->seconds, "stop after this long (default: at Ctrl-C)");
  sub->add_option("--silence", o->silence_s,
                  "end the recording when no FRAME comes for this long, s (default 1)");
  sub->add_flag("-q,--quiet", o->quiet, "no progress on stderr");
  sub->callback([sub, o] {
    require_one_board(sub);
    if (o->calibration != "set" && o->drive.empty())
      throw CLI::ValidationError("--calibration", "chooses the calibration of a --drive run");
  });
  return std::pair<CLI::App*, Runner>(sub, [o] { return run_record(*o); });
});

}  // namespace

}  // namespace hc::tools
