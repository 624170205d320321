// BoardLink: a board opened for a session, the one way commands reach one (record, sim --board):
// the virtual board started in-process with a firmware ELF (hil/vboard.hpp) and its pty, or a
// path (a real Mega's serial port, a pty of `hypercube vboard`) through open_transport(), with
// the docs/protocol.md §7 handshake timing that suits it.
#ifndef HC_HIL_BOARD_LINK_HPP
#define HC_HIL_BOARD_LINK_HPP

#include <memory>
#include <string>

#include "hil/session.hpp"
#include "hil/transport.hpp"
#include "hil/vboard.hpp"

namespace hc::hil {

struct BoardLinkOptions {
  std::string port;              // a real Mega (/dev/ttyACM0) or a pty, or
  std::string vboard_elf;        // the virtual board running this ELF
  bool realtime = false;         // virtual board: emulated time paced to the wall clock
  bool wait_for_client = false;  // virtual board: hold at cycle 0 until the link is open
  std::string eeprom_file;       // virtual board: its EEPROM kept in this file ("" = erased)
};

struct BoardLink {
  std::unique_ptr<VBoard> vboard;  // declared first: outlives the transport on its pty
  std::unique_ptr<Transport> transport;
  std::string name;        // "virtual board /dev/pts/5" or the port, for messages
  HandshakeTiming timing;  // §7 for this board
};

// Opens the board; throws VBoardError (bad ELF) or TransportError (port) naming the problem.
// Nothing resets the in-process virtual board on open, so its handshake sends a HELLO every
// hello_retry until the timeout without a boot wait; a serial port's transport has pulsed DTR
// and waited for the bootloader already; a pty path gets §7's full timing.
BoardLink open_board_link(const BoardLinkOptions& o);

}  // namespace hc::hil

#endif  // HC_HIL_BOARD_LINK_HPP
