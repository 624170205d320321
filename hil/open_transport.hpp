// open_transport: the Transport for a path, chosen from what the path is. A pseudo-terminal
// (/dev/pts/N, or a symlink to one: the virtual board) gets PtyTransport; anything else
// (/dev/ttyACM0, /dev/ttyUSB0: a real Mega) gets SerialTransport with its DTR reset.
#ifndef HC_HIL_OPEN_TRANSPORT_HPP
#define HC_HIL_OPEN_TRANSPORT_HPP

#include <memory>
#include <string>

#include "hil/serial_transport.hpp"
#include "hil/transport.hpp"

namespace hc::hil {

enum class TransportKind { Pty, Serial };

// Which transport open_transport() would use for `path`.
TransportKind transport_kind_for(const std::string& path);

// Opens `path`; `serial` applies to real serial ports (a pty has no DTR and ignores the baud).
std::unique_ptr<Transport> open_transport(const std::string& path,
                                          const SerialOptions& serial = {});

}  // namespace hc::hil

#endif  // HC_HIL_OPEN_TRANSPORT_HPP
