// `hypercube vboard FW.elf`: the virtual board (hil/vboard.hpp) as a program. Prints the pty
// path to connect to, runs until Ctrl-C (or --seconds of wall-clock time), then prints what
// ran: emulated and wall time, their ratio (the board's speed), UART bytes each way.
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "hil/vboard.hpp"
#include "tools/command.hpp"
#include "tools/numeric_options.hpp"

namespace hc::tools {

namespace {

volatile std::sig_atomic_t g_interrupted = 0;
extern "C" void on_sigint(int) {
  g_interrupted = 1;
}

struct VBoardOpts {
  std::string elf;
  bool realtime = false;
  bool bootloader = false;
  std::string bootloader_hex;
  std::vector<std::string> adc;
  double seconds = 0.0;
  std::string link, eeprom;
  bool reset_on_open = false;
  bool wait_for_client = false;
  int simavr_log = 2;
};

hil::AdcEvent parse_adc(const std::string& s) {
  const auto eq = s.find('=');
  const auto ch = eq == std::string::npos ? std::nullopt : parse_integer(s.substr(0, eq), 0, 255);
  const auto mv =
      eq == std::string::npos ? std::nullopt : parse_integer(s.substr(eq + 1), 0, UINT32_MAX);
  if (!ch || !mv)
    throw std::runtime_error("--adc " + s +
                             ": expected CH=MV, e.g. --adc 0=2500 (channel 0..15, "
                             "millivolts >= 0)");
  return hil::AdcEvent{0, static_cast<uint8_t>(*ch), static_cast<uint32_t>(*mv)};
}

int run_vboard(const VBoardOpts& o) {
  hil::VBoard::set_simavr_log_level(o.simavr_log);
  hil::VBoardConfig c;
  c.elf = o.elf;
  c.realtime = o.realtime;
  if (o.bootloader || !o.bootloader_hex.empty()) {
    c.bootloader_hex = o.bootloader_hex.empty() ? hil::default_bootloader_hex() : o.bootloader_hex;
    if (c.bootloader_hex.empty())
      throw std::runtime_error(
          "--bootloader: Debian's stk500v2 Mega bootloader is not installed (apt-get install "
          "arduino-core-avr), or give its path with --bootloader-hex");
    c.reset_on_open = true;  // a Mega resets into its bootloader when the port is opened
  }
  if (o.reset_on_open) c.reset_on_open = true;
  c.wait_for_client = o.wait_for_client;
  c.link_path = o.link;
  c.eeprom_file = o.eeprom;
  for (const auto& a : o.adc) c.adc_schedule.push_back(parse_adc(a));  // cycle 0: from reset on
  hil::VBoard board(c);

  std::signal(SIGINT, on_sigint);
  std::signal(SIGTERM, on_sigint);
  const auto t0 = std::chrono::steady_clock::now();
  board.start();
  std::printf("vboard: %s on %s%s%s (%s)\n", o.elf.empty() ? "bootloader" : o.elf.c_str(),
              board.pty_path().c_str(), o.link.empty() ? "" : ", link ", o.link.c_str(),
              o.realtime ? "real time" : "free-running");
  std::fflush(stdout);
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  double last_report = 0.0;
  while (!g_interrupted && board.running() && (o.seconds <= 0.0 || elapsed() < o.seconds)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (::isatty(2) && elapsed() - last_report >= 1.0) {
      last_report = elapsed();
      std::fprintf(stderr, "\r  emulated %.1f s, wall %.1f s", board.emulated_seconds(),
                   last_report);
      std::fflush(stderr);
    }
  }
  board.stop();
  const double wall = elapsed();
  if (::isatty(2) && last_report > 0.0) std::fprintf(stderr, "\n");
  const hil::VBoardStats st = board.stats();
  std::printf(
      "vboard: emulated %.3f s in %.3f s wall: %.2fx real time; %llu cycles; UART0 %u baud, "
      "%llu bytes in, %llu out (%llu dropped with no client), %llu resets; cpu %s\n",
      board.emulated_seconds(), wall, wall > 0 ? board.emulated_seconds() / wall : 0.0,
      static_cast<unsigned long long>(st.cycles), st.uart_baud,
      static_cast<unsigned long long>(st.bytes_to_board),
      static_cast<unsigned long long>(st.bytes_from_board),
      static_cast<unsigned long long>(st.bytes_dropped_no_client),
      static_cast<unsigned long long>(st.resets), st.cpu_state.c_str());
  if (!board.failure().empty()) {
    std::fprintf(stderr, "hypercube vboard: %s\n", board.failure().c_str());
    return 1;
  }
  return 0;
}

const CommandRegistrar reg(80, [](CLI::App& app) {
  auto o = std::make_shared<VBoardOpts>();
  CLI::App* c = app.add_subcommand(
      "vboard", "Virtual Mega 2560 (simavr) running a firmware ELF, UART0 on a pseudo-terminal");
  c->add_option("elf", o->elf, "firmware ELF (optional with --bootloader: flash it with avrdude)");
  c->add_flag("--realtime", o->realtime, "throttle to real time (default: free-running)");
  c->add_flag("--bootloader", o->bootloader,
              "load Debian's stk500v2 Mega bootloader (avrdude -c wiring can flash the board); "
              "implies --reset-on-open");
  c->add_option("--bootloader-hex", o->bootloader_hex, "bootloader Intel HEX file to load");
  c->add_option("--adc", o->adc, "ADC input from reset on, CH=MV (channel 0..15, millivolts)");
  c->add_option("--seconds", o->seconds, "stop after this many wall-clock seconds (0 = Ctrl-C)")
      ->check(NumberIn(0, 1e9));
  c->add_option("--link", o->link, "also make a symlink to the pty at this path");
  c->add_option("--eeprom", o->eeprom,
                "keep the EEPROM in this file across runs (created if missing; written at exit)");
  c->add_flag("--reset-on-open", o->reset_on_open,
              "reset the AVR whenever a client opens the pty (a Mega's DTR reset)");
  c->add_flag("--wait-for-client", o->wait_for_client,
              "hold the emulation at reset until a client opens the pty");
  c->add_option("--simavr-log", o->simavr_log, "simavr messages up to this level (0..5)")
      ->check(IntegerIn(0, 5))
      ->capture_default_str();
  return std::make_pair(
      c, Runner([o] {
        if (o->elf.empty() && !o->bootloader && o->bootloader_hex.empty())
          throw std::runtime_error("vboard: give a firmware ELF (or --bootloader to flash one)");
        return run_vboard(*o);
      }));
});

}  // namespace

}  // namespace hc::tools
