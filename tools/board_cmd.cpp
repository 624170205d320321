// `hypercube board status|pull|push CAL.json|reset (--port PORT | --vboard FW.elf)`: the
// configuration stored on the board (hil/board_config.hpp, docs/board.md). Exit 0 done, 2 bad
// input, 4 nothing stored (pull on a board running its defaults), 5 the board or link failed,
// 6 the read-back after a save differs from what was written.
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>

#include "hil/board_config.hpp"
#include "plot/plot.hpp"
#include "tools/command.hpp"

namespace hc::tools {

namespace {

struct BoardOpts {
  std::string port, vboard_elf, eeprom, json, out, cal;
  std::string boot_mode;  // push: "" keep the board's, else idle | live
};

hil::BoardLinkOptions link_options(const BoardOpts& o) {
  hil::BoardLinkOptions bo;
  bo.port = o.port;
  bo.vboard_elf = o.vboard_elf;
  bo.eeprom_file = o.eeprom;
  if (!o.vboard_elf.empty()) {
    hil::VBoard::set_simavr_log_level(1);
    if (o.eeprom.empty())
      std::fprintf(stderr,
                   "board: note: the virtual board's EEPROM starts erased and is not kept "
                   "(give --eeprom FILE to keep it, like a real board's)\n");
  }
  return bo;
}

std::string hex16(uint16_t v) {
  char b[8];
  std::snprintf(b, sizeof b, "0x%04X", v);
  return b;
}

void print_fields(const proto::DeviceConfig& c) {
  for (const auto& [k, v] : hil::config_fields(c))
    std::printf("  %-22s %s\n", k.c_str(), v.c_str());
}

int run_status(const BoardOpts& o) {
  hil::BoardSession b(link_options(o));
  const hil::BoardReport r = hil::read_board(b);
  if (!o.json.empty()) {
    const std::string text = hil::report_json(r).dump(2) + "\n";
    if (o.json == "-") {
      std::cout << text;
      return 0;
    }
    plot::write_file_atomic(o.json, text);
  }
  const auto& h = r.info.hello;
  std::printf("board %s\n", b.name().c_str());
  std::printf("firmware %s, build %s, protocol %u, mode %s, reset flags 0x%02X\n",
              r.info.firmware_version.c_str(), r.info.build_id.c_str(), h.protocol_version,
              hil::mode_name(h.mode).c_str(), h.reset_flags);
  std::printf("EEPROM: %s\n", r.info.eeprom_status.c_str());
  std::printf("configuration in effect: CRC %s, check %u%s\n", hex16(r.crc).c_str(),
              r.config.result, r.config.result == 0 ? " (ok)" : " (refused: docs/protocol.md)");
  print_fields(r.config.config);
  const auto& s = r.status;
  std::printf(
      "board counters: uptime %u ms, frames sent %u, blocks received %u, rx ok %u, rx crc %u, "
      "rx framing %u, rx rejected %u, rx overruns %u, tx drops %u\n",
      s.uptime_ms, s.frames_sent, s.blocks_received, s.rx_ok, s.rx_crc,
      s.rx_truncated + s.rx_malformed + s.rx_oversized, s.rx_unknown_type + s.rx_bad_length,
      s.rx_overruns, s.tx_drops);
  const auto& l = r.link;
  std::printf(
      "host counters: rx ok %u, rx dropped %u, board messages missing %u, retries %u, "
      "NAKs %u, bytes sent %llu, received %llu\n",
      l.rx.ok, l.rx_dropped(), l.board_seq_missing, l.retries, l.naks,
      static_cast<unsigned long long>(l.bytes_sent),
      static_cast<unsigned long long>(l.bytes_received));
  return 0;
}

int run_pull(const BoardOpts& o) {
  hil::BoardSession b(link_options(o));
  const hil::BoardReport r = hil::read_board(b);
  if (r.info.hello.eeprom_status != proto::kEepromOk) {
    std::fprintf(stderr, "board: %s has no stored configuration: %s\n", b.name().c_str(),
                 r.info.eeprom_status.c_str());
    return 4;
  }
  const nlohmann::json source = {{"input", "board"},
                                 {"board", b.name()},
                                 {"firmware", r.info.firmware_version},
                                 {"build_id", r.info.build_id},
                                 {"configuration_crc", hex16(r.crc)}};
  nlohmann::json j = sim::calibration_to_json(hil::calibration_of(r.config.config, source));
  for (auto& c : j["carriers"]) c.erase("fit");  // a stored configuration has no fit statistics
  plot::write_file_atomic(o.out, j.dump(2) + "\n");
  std::fprintf(stderr, "board: stored configuration (CRC %s, z_um %d) -> %s\n",
               hex16(r.crc).c_str(), r.config.config.pipeline.z_um, o.out.c_str());
  return 0;
}

int report_store(hil::BoardSession& b, const proto::DeviceConfig& want, const char* what) {
  const hil::StoreResult r = hil::store_config(b, want);
  if (!r.rebooted)
    std::fprintf(stderr,
                 "board: note: %s cannot be reset from here (a pty): the configuration was read "
                 "back without a reset\n",
                 b.name().c_str());
  else if (r.after.hello.eeprom_status != proto::kEepromOk)
    std::fprintf(stderr, "board: after the reset: %s\n", r.after.eeprom_status.c_str());
  for (const auto& d : r.differences)
    std::fprintf(stderr, "board: read back: %s is %s, written %s\n", d.field.c_str(), d.got.c_str(),
                 d.want.c_str());
  if (!r.ok()) {
    std::fprintf(stderr,
                 "board: %s: the stored configuration is NOT the one written (%zu fields "
                 "differ)\n",
                 what, r.differences.size());
    return 6;
  }
  std::printf("board: %s: stored and read back%s: all %zu fields equal, CRC %s\n", what,
              r.rebooted ? " after a reset" : "", hil::config_fields(want).size(),
              hex16(r.crc).c_str());
  return 0;
}

int run_push(const BoardOpts& o) {
  const sim::CalibrationFile cal = sim::load_calibration_file(o.cal);
  hil::BoardSession b(link_options(o));
  proto::DeviceConfig want = hil::with_calibration(b.session().get_config().config, cal);
  if (o.boot_mode == "idle") want.boot_mode = proto::kModeIdle;
  if (o.boot_mode == "live") want.boot_mode = proto::kModeLive;
  return report_store(b, want, ("push " + o.cal).c_str());
}

int run_reset(const BoardOpts& o) {
  hil::BoardSession b(link_options(o));
  return report_store(b, proto::default_device_config(), "reset to the firmware's defaults");
}

// A board that does not answer, or a link that fails: exit 5 (bad input escapes: exit 2).
template <typename F>
int guarded(F f) {
  try {
    return f();
  } catch (const std::exception& e) {
    if (!dynamic_cast<const hil::SessionError*>(&e) &&
        !dynamic_cast<const hil::TransportError*>(&e))
      throw;
    std::fprintf(stderr, "board: %s\n", e.what());
    return 5;
  }
}

const CommandRegistrar kBoard(67, [](CLI::App& app) {
  auto o = std::make_shared<BoardOpts>();
  auto which = std::make_shared<std::string>();
  CLI::App* sub = app.add_subcommand(
      "board", "the configuration stored on the board: status, pull, push, reset (docs/board.md)");
  sub->require_subcommand(1);
  auto add = [&](const char* name, const char* help) {
    CLI::App* c = sub->add_subcommand(name, help);
    add_board_options(c, o->port, o->vboard_elf);
    add_eeprom_option(c, o->eeprom);
    c->callback([c, which] {
      require_one_board(c);
      *which = c->get_name();
    });
    return c;
  };
  add("status", "firmware, protocol, build, the configuration in effect and its CRC, counters")
      ->add_option("--json", o->json, "also write the status as JSON to this file (- = stdout)");
  add("pull", "write the stored configuration as a calibration file (docs/calibration.md)")
      ->add_option("-o,--out", o->out, "the calibration file to write")
      ->required();
  CLI::App* push =
      add("push", "store a calibration file's coefficients and Z on the board, then read it back");
  push->add_option("calibration", o->cal, "calibration file (hypercube calibrate writes one)")
      ->required();
  push->add_option("--boot-mode", o->boot_mode,
                   "mode the board enters at power-up: idle, or live (frames with no host)")
      ->check(CLI::IsMember({"idle", "live"}));
  add("reset", "store the firmware's default configuration, then read it back");
  return std::pair<CLI::App*, Runner>(sub, [o, which] {
    return guarded([&] {
      if (*which == "status") return run_status(*o);
      if (*which == "pull") return run_pull(*o);
      if (*which == "push") return run_push(*o);
      return run_reset(*o);
    });
  });
});

}  // namespace

}  // namespace hc::tools
