// `hypercube record (--port PORT | --vboard FW.elf) -o RUN [--seconds S]`: puts the board in live
// mode and writes every FRAME to RUN as it arrives (hil/recording.hpp, docs/recording.md). Ends
// on --seconds (host clock), Ctrl-C/SIGTERM, a board that stops sending, or a lost link; the
// recording's end line says which. Exit 0 clean, 2 bad input, 5 the board or link failed,
// 130 interrupted before --seconds ran out.
#include <unistd.h>

#include <cmath>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <memory>
#include <string>

#include "hil/board_link.hpp"
#include "hil/recording.hpp"
#include "hil/session.hpp"
#include "tools/command.hpp"

namespace hc::tools {

namespace {

volatile std::sig_atomic_t g_stop = 0;
extern "C" void on_record_signal(int) {
  g_stop = 1;
}

struct RecordOpts {
  std::string port, vboard_elf, out;
  double seconds = 0;  // 0: until Ctrl-C
  double silence_s = 1.0;
  bool quiet = false;
};

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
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

  hil::BoardLinkOptions bo;
  bo.port = o.port;
  bo.vboard_elf = o.vboard_elf;
  bo.realtime = true;  // live mode: frames at the board's 100 Hz, as on a real Mega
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

  hil::RecordingWriter rec(o.out, {{"recording", "hypercube record, docs/recording.md"},
                                   {"board", board.name},
                                   {"firmware", bi.firmware_version + " build " + bi.build_id},
                                   {"protocol", std::to_string(bi.hello.protocol_version)},
                                   {"configuration", bi.eeprom_status},
                                   {"started", utc_now()}});
  std::signal(SIGINT, on_record_signal);
  std::signal(SIGTERM, on_record_signal);
  const bool tty = !o.quiet && isatty(STDERR_FILENO) != 0;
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
  sub->add_option("-o,--out", o->out, "the recording to create (never overwritten)")->required();
  sub->add_option("--seconds", o->seconds, "stop after this long (default: at Ctrl-C)");
  sub->add_option("--silence", o->silence_s,
                  "end the recording when no FRAME comes for this long, s (default 1)");
  sub->add_flag("-q,--quiet", o->quiet, "no progress on stderr");
  sub->callback([sub] { require_one_board(sub); });
  return std::pair<CLI::App*, Runner>(sub, [o] { return run_record(*o); });
});

}  // namespace

}  // namespace hc::tools
