// `hypercube ports`: the machine's serial ports (hil/serial_transport.hpp), with USB VID:PID,
// description and serial number, so the user can find the Mega's port for `hypercube hil`.
#include <cstdio>
#include <memory>
#include <string>

#include "hil/serial_transport.hpp"
#include "tools/command.hpp"

namespace hc::tools {

namespace {

int run_ports() {
  const auto ports = hil::list_serial_ports();
  if (ports.empty()) {
    std::printf(
        "no serial ports found (is the board plugged in? `dmesg | tail` shows whether the USB "
        "serial chip was seen). The virtual board's pty is not listed: `hypercube vboard` "
        "prints its path.\n");
    return 0;
  }
  for (const auto& p : ports) {
    std::string usb = "-";
    if (p.usb_vid && p.usb_pid) {
      char buf[16];
      std::snprintf(buf, sizeof buf, "%04x:%04x", *p.usb_vid, *p.usb_pid);
      usb = buf;
    }
    std::printf("%-16s %-9s %-10s %s", p.name.c_str(), usb.c_str(), p.transport.c_str(),
                p.description.c_str());
    if (!p.serial_number.empty()) std::printf("  serial %s", p.serial_number.c_str());
    if (!p.known_board.empty()) std::printf("  [%s]", p.known_board.c_str());
    std::printf("\n");
  }
  return 0;
}

const CommandRegistrar reg(81, [](CLI::App& app) {
  CLI::App* c = app.add_subcommand("ports", "List serial ports (USB VID:PID, description)");
  return std::make_pair(c, Runner([] { return run_ports(); }));
});

}  // namespace

}  // namespace hc::tools
