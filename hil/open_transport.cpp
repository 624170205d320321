#include "hil/open_transport.hpp"

#include "hil/pty_transport.hpp"

namespace hc::hil {

TransportKind transport_kind_for(const std::string& path) {
  return is_pty_path(path) ? TransportKind::Pty : TransportKind::Serial;
}

std::unique_ptr<Transport> open_transport(const std::string& path, const SerialOptions& serial) {
  if (transport_kind_for(path) == TransportKind::Pty)
    return std::make_unique<PtyTransport>(path, serial.baud);
  return std::make_unique<SerialTransport>(path, serial);
}

}  // namespace hc::hil
