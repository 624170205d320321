#include "hil/board_link.hpp"

#include "hil/open_transport.hpp"

namespace hc::hil {

BoardLink open_board_link(const BoardLinkOptions& o) {
  BoardLink b;
  if (!o.vboard_elf.empty()) {
    VBoardConfig c;
    c.elf = o.vboard_elf;
    c.realtime = o.realtime;
    c.wait_for_client = o.wait_for_client;
    c.eeprom_file = o.eeprom_file;
    b.vboard = std::make_unique<VBoard>(c);
    b.vboard->start();
    b.name = "virtual board " + b.vboard->pty_path();
    b.transport = open_transport(b.vboard->pty_path());
    b.timing.boot_wait = std::chrono::milliseconds(0);
    b.timing.hello_burst = b.timing.timeout;
    return b;
  }
  SerialOptions so;
  so.baud = proto::kBaudRate;
  b.transport = open_transport(o.port, so);
  b.name = o.port;
  if (transport_kind_for(o.port) == TransportKind::Serial)
    b.timing.boot_wait = std::chrono::milliseconds(0);
  return b;
}

}  // namespace hc::hil
