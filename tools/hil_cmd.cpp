// `hypercube hil (--port PORT | --vboard FW.elf) SET... [--mode lockstep|realtime|analog]`: the
// HIL check of the firmware on a board against vector sets (docs/hil.md). Every set is
// loaded and checked before the board is touched (a bad set is exit 2, nothing run). Then one
// session: the §7 handshake, and per set the harness (hil/harness.hpp). As it goes it writes,
// under -o OUT: <set>_<mode>.frames.csv (every block's record, a line as each becomes final),
// summary.json (rewritten atomically after every set, complete=false until the run ends); at
// the end junit.xml and report.html with the plots. Exit codes: hil/hil_result.hpp.
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "hil/analog.hpp"
#include "hil/fault_transport.hpp"
#include "hil/harness.hpp"
#include "hil/open_transport.hpp"
#include "hil/pty_transport.hpp"
#include "hil/report/report.hpp"
#include "hil/session.hpp"
#include "hil/stimulus.hpp"
#include "hil/vboard.hpp"
#include "tools/command.hpp"
#include "tools/numeric_options.hpp"

namespace hc::tools {

namespace {

using namespace hil::report;  // the run's outputs (hil/report/report.hpp)

volatile std::sig_atomic_t g_stop = 0;
extern "C" void on_stop_signal(int) {
  g_stop = 1;
}

struct HilOpts {
  std::string port, vboard_elf;
  std::vector<std::string> sets;
  std::string mode = "lockstep";
  double seconds = 0;
  size_t frames = 0;
  std::string out = "out/hil";
  std::string junit;
  uint32_t cycles_budget = 16000;
  double period_tolerance_pct = 0.1;
  double inject_faults = 0;
  uint64_t fault_seed = 1;
  bool bootloader = false;
  int handshake_timeout_s = proto::kHandshakeTimeoutMs / 1000;
  bool quiet = false;
  bool no_report = false;
};

hil::HilMode parse_mode(const std::string& m) {
  if (m == "lockstep") return hil::HilMode::Lockstep;
  if (m == "realtime") return hil::HilMode::Realtime;
  return hil::HilMode::Analog;  // CLI::IsMember has checked it
}

std::string now_iso() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

// docs/protocol.md §7: the handshake's waits for this board. Nothing resets the virtual board on
// open without --bootloader, so there is no bootloader to wait out: HELLO every 250 ms until the
// timeout (44 tries in 11 s, what lets the handshake through a faulty link).
hil::HandshakeTiming handshake_timing(const HilOpts& o) {
  hil::HandshakeTiming t;
  t.timeout = std::chrono::seconds(o.handshake_timeout_s);
  if (!o.vboard_elf.empty() && !o.bootloader) {
    t.boot_wait = std::chrono::milliseconds(0);
    t.hello_burst = t.timeout;
  }
  // A serial port's transport pulsed DTR and waited for the bootloader already; a pty (a
  // virtual board started by `hypercube vboard`, maybe resetting on open) gets §7's wait.
  if (o.vboard_elf.empty() && hil::transport_kind_for(o.port) == hil::TransportKind::Serial)
    t.boot_wait = std::chrono::milliseconds(0);
  return t;
}

// --inject-faults must leave the run's configuration a chance of failing below
// hil::kConfigFailureBound (docs/protocol.md §11).
void check_fault_rate(double rate, const hil::HandshakeTiming& timing) {
  if (!(rate >= 0 && rate <= 1))
    throw std::invalid_argument("--inject-faults " + std::to_string(rate) +
                                ": a per-byte probability in [0, 1]");
  if (rate == 0) return;
  const auto ex = hil::run_exchanges(timing, hil::kFaultRetries);
  const double limit = hil::max_fault_rate(ex, hil::kConfigFailureBound);
  if (rate <= limit) return;
  unsigned largest = 0, requests = 0;
  for (const auto& e : ex) {
    if (e.what == "HELLO") continue;
    largest = std::max(largest, e.bytes);
    requests += e.count;
  }
  char buf[640];
  std::snprintf(buf, sizeof buf,
                "--inject-faults %g: above %.4f, the highest per-byte fault rate at which the "
                "handshake (%u HELLOs of %u bytes with their replies) and a set's %u requests "
                "(up to %u bytes with their replies, %d attempts each) all get through with "
                "probability above 1 - %g; at %g they fail with probability %.2g (docs/protocol.md "
                "§11)%s",
                rate, limit, ex.front().attempts, ex.front().bytes, requests, largest,
                hil::kFaultRetries + 1, hil::kConfigFailureBound, rate,
                std::min(1.0, hil::config_failure_probability(rate, ex)),
                timing.hello_burst < timing.timeout
                    ? "; this handshake sends its HELLOs in bursts around the bootloader's wait: a "
                      "longer --handshake-timeout gives it more"
                    : "");
  throw std::invalid_argument(buf);
}

int run_hil(const HilOpts& o) {
  const hil::HilMode mode = parse_mode(o.mode);
  if (mode == hil::HilMode::Analog && o.vboard_elf.empty())
    throw std::invalid_argument(
        "--mode analog injects millivolts into the ADC pins of the virtual board: it needs "
        "--vboard FW.elf (a real board's ADC is driven by the real demodulator)");
  hil::HandshakeTiming timing = handshake_timing(o);
  check_fault_rate(o.inject_faults, timing);
  // --fault-seed 0: a seed drawn for this run, printed and recorded so that it can be re-run.
  const uint64_t fault_seed =
      o.fault_seed != 0 ? o.fault_seed
                        : (uint64_t{std::random_device{}()} << 32 | std::random_device{}()) | 1u;
  // Every set first: bad input is exit 2 before the board is touched.
  std::vector<hil::Stimulus> stimuli;
  for (const std::string& dir : o.sets) stimuli.push_back(hil::load_stimulus(dir));
  const std::vector<std::string> names = hil::set_output_names(o.sets);
  for (size_t i = 0; i < stimuli.size(); ++i) stimuli[i].name = names[i];

  nlohmann::json info = {{"sets", o.sets},
                         {"mode", o.mode},
                         {"started", now_iso()},
                         {"cycles_budget", o.cycles_budget},
                         {"period_tolerance_pct", o.period_tolerance_pct}};
  if (o.inject_faults > 0)
    info["fault_injection"] = {{"p_flip_per_byte", o.inject_faults}, {"seed", fault_seed}};

  std::unique_ptr<hil::VBoard> board;
  std::unique_ptr<hil::Transport> link;
  std::string where;
  if (!o.vboard_elf.empty()) {
    hil::VBoard::set_simavr_log_level(1);
    hil::VBoardConfig c;
    c.elf = o.vboard_elf;
    // Real time only where the host must keep pace with the board's clock; lockstep and analog
    // (injection and headings on the emulated clock) run as fast as the host can.
    c.realtime = mode == hil::HilMode::Realtime;
    if (o.bootloader) {
      c.bootloader_hex = hil::default_bootloader_hex();
      if (c.bootloader_hex.empty())
        throw std::invalid_argument(
            "--bootloader: Debian's stk500v2 bootloader is not installed "
            "(package arduino-core-avr; run tools/setup.sh)");
      c.reset_on_open = true;
      c.realtime = true;  // the bootloader's wait is counted in emulated time
    }
    board = std::make_unique<hil::VBoard>(c);
    board->start();
    link = std::make_unique<hil::PtyTransport>(board->port_path(), proto::kBaudRate);
    where = "virtual board " + board->pty_path();
    info["board"] = {{"kind", "virtual"}, {"elf", o.vboard_elf}, {"pty", board->pty_path()}};
  } else {
    hil::SerialOptions so;
    so.baud = proto::kBaudRate;
    link = hil::open_transport(o.port, so);
    where = o.port;
    info["board"] = {
        {"kind", hil::transport_kind_for(o.port) == hil::TransportKind::Serial ? "serial" : "pty"},
        {"port", o.port}};
  }
  hil::FaultTransport* faults = nullptr;
  if (o.inject_faults > 0) {
    hil::FaultConfig fc;
    fc.seed = fault_seed;
    fc.p_flip = o.inject_faults;
    auto ft = std::make_unique<hil::FaultTransport>(std::move(link), fc);
    faults = ft.get();
    link = std::move(ft);
  }
  // The board is there (or its port opened): from here on the run leaves a record.
  std::filesystem::create_directories(o.out);
  hil::Session session(*link, where);
  if (faults) {
    session.set_reply_policy(hil::kFaultReplyTimeout, hil::kFaultRetries);
    if (!o.quiet || o.fault_seed == 0)  // a drawn seed is printed even with -q: it re-runs the run
      std::fprintf(stderr, "hil: injecting faults into %g of the link's bytes, seed %llu\n",
                   o.inject_faults, static_cast<unsigned long long>(fault_seed));
  }

  std::signal(SIGINT, on_stop_signal);
  std::signal(SIGTERM, on_stop_signal);
  const bool tty = isatty(STDERR_FILENO) != 0;
  if (!o.quiet) std::fprintf(stderr, "hil: handshake with %s ...\n", where.c_str());
  hil::BoardInfo bi;
  try {
    bi = session.handshake(timing);
  } catch (const hil::SessionError& e) {
    info["failure"] = e.what();
    info["finished"] = now_iso();
    write_summary(o.out, {}, info);
    std::fprintf(stderr, "hypercube: error: %s\n", e.what());
    return static_cast<int>(hil::Verdict::Link);
  }
  if (!o.quiet)
    std::fprintf(stderr, "hil: firmware %s (build %s), protocol %u, %s; handshake %.2f s\n",
                 bi.firmware_version.c_str(), bi.build_id.c_str(), bi.hello.protocol_version,
                 bi.eeprom_status.c_str(), bi.handshake_s);
  info["firmware"] = {{"version", bi.firmware_version},
                      {"build_id", bi.build_id},
                      {"protocol_version", bi.hello.protocol_version},
                      {"eeprom", bi.eeprom_status},
                      {"handshake_s", bi.handshake_s}};

  std::vector<hil::SetResult> results;
  for (const hil::Stimulus& st : stimuli) {
    if (g_stop) break;
    hil::HarnessOptions ho;
    ho.mode = mode;
    ho.seconds = o.seconds;
    ho.max_frames = o.frames;
    ho.cycles_budget = o.cycles_budget;
    ho.period_tolerance_pct = o.period_tolerance_pct;
    ho.fault_injection = faults != nullptr;
    if (faults) ho.lockstep_in_flight = 2;  // a lost frame is seen at the next one, not a timeout
    ho.should_stop = [] { return g_stop != 0; };
    const std::string tag = st.name + "_" + o.mode;
    FrameLog log(o.out + "/" + tag + ".frames.csv");
    ho.on_record = [&](const hil::FrameRecord& r) { log.add(r); };
    // A partial result in the summary while the set runs: an interrupted run says how far it got.
    hil::SetResult running;
    running.name = st.name;
    running.dir = st.dir;
    running.mode = mode;
    running.port = where;
    running.board = bi;
    std::vector<hil::SetResult> partial = results;
    partial.push_back(running);
    write_summary(o.out, partial, info);
    const auto t0 = std::chrono::steady_clock::now();
    ho.progress = [&](size_t done, size_t total) {
      if (o.quiet) return;
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::fprintf(stderr, "%shil: %s %s: %zu/%zu frames, %.1f s%s", tty ? "\r" : "",
                   st.name.c_str(), o.mode.c_str(), done, total, s, tty ? "" : "\n");
    };
    hil::SetResult r;
    if (mode == hil::HilMode::Analog) {
      r = hil::run_analog(*board, session, st, ho);
      r.board = bi;
      r.port = where;
    } else {
      r = hil::run_set(session, bi, st, ho);
    }
    if (faults) {
      r.link.faults_injected = faults->events().size();
      r.notes.push_back("fault injection: " + std::to_string(faults->events().size()) +
                        " bytes corrupted so far (p = " + std::to_string(o.inject_faults) +
                        " per byte, both directions, seed " + std::to_string(fault_seed) + ")");
    }
    log.close();
    if (!o.quiet)
      std::fprintf(stderr, "%shil: %s %s: %s (%u/%u frames bit-exact, %.1f s)\n", tty ? "\r" : "",
                   st.name.c_str(), o.mode.c_str(), hil::verdict_name(r.verdict), r.frames_exact,
                   r.frames_compared,
                   std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    results.push_back(std::move(r));
    write_summary(o.out, results, info);
    if (!results.back().link.failure.empty() && results.back().link.disconnected) break;
  }
  if (g_stop) info["interrupted"] = true;
  info["finished"] = now_iso();
  write_summary(o.out, results, info);
  write_junit(o.junit.empty() ? o.out + "/junit.xml" : o.junit, results);
  if (!o.no_report) {
    const std::string problem = write_html_report(o.out, results, info);
    if (!problem.empty()) std::fprintf(stderr, "hil: report: %s\n", problem.c_str());
  }
  print_summary(std::cout, results);
  std::cout << "report: " << o.out << "/report.html (summary.json, junit.xml, *.frames.csv)\n";
  if (board) board->stop();
  std::vector<hil::Verdict> verdicts;
  for (const auto& r : results) verdicts.push_back(r.verdict);
  if (g_stop) {
    std::fprintf(stderr, "hil: interrupted: %zu of %zu sets ran; the files say how far\n",
                 results.size(), stimuli.size());
    return static_cast<int>(hil::Verdict::Link);
  }
  return hil::exit_code(verdicts);
}

const CommandRegistrar kHil(60, [](CLI::App& app) {
  auto o = std::make_shared<HilOpts>();
  CLI::App* sub = app.add_subcommand(
      "hil",
      "HIL check: stream vector sets to a board (a real Mega or the virtual board) and compare "
      "its frames bit for bit, its 100 Hz timing and its accuracy (docs/hil.md)");
  add_board_options(sub, o->port, o->vboard_elf);
  sub->add_option("sets", o->sets, "vector set folders")->required()->check(CLI::ExistingDirectory);
  sub->add_option("--mode", o->mode, "lockstep (default), realtime or analog (virtual board)")
      ->check(CLI::IsMember({"lockstep", "realtime", "analog"}));
  sub->add_option("--seconds", o->seconds,
                  "realtime: stream this long, repeating the set (default: the set once)")
      ->check(NumberIn(0, 1e6));
  sub->add_option("--frames", o->frames, "stream at most this many frames of each set")
      ->check(CountIn(1, 100000000));
  sub->add_option("-o,--out", o->out, "output folder (default out/hil)");
  sub->add_option("--junit", o->junit, "JUnit XML path (default OUT/junit.xml)");
  sub->add_option("--cycles-budget", o->cycles_budget,
                  "worst-case processing cycles a frame may take (default 16000: 1 ms at 16 MHz)")
      ->check(CountIn(1, 160000));
  sub->add_option("--period-tolerance", o->period_tolerance_pct,
                  "realtime: allowed error of the mean frame period, % (default 0.1)")
      ->check(NumberAbove(0, 100));
  sub->add_option("--inject-faults", o->inject_faults,
                  "flip one bit in this fraction of the link's bytes, both directions (tests the "
                  "link accounting; e.g. 0.01)")
      ->check(NumberIn(0, 1));
  sub->add_option("--fault-seed", o->fault_seed,
                  "seed of the injected faults (default 1; 0: draw one, printed and recorded)")
      ->check(CountIn(0, UINT64_MAX));
  sub->add_flag("--bootloader", o->bootloader,
                "virtual board: load the Mega's stk500v2 bootloader and reset on open (the "
                "handshake then waits for it, as on a real Mega)");
  sub->add_option("--handshake-timeout", o->handshake_timeout_s,
                  "give up the handshake after this many seconds (default 11)")
      ->check(IntegerIn(1, 3600));
  sub->add_flag("--no-report", o->no_report, "skip report.html and its plots");
  sub->add_flag("-q,--quiet", o->quiet, "no progress on stderr");
  sub->callback([sub] { require_one_board(sub); });
  return std::pair<CLI::App*, Runner>(sub, [o] { return run_hil(*o); });
});

}  // namespace

}  // namespace hc::tools
