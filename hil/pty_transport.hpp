// PtyTransport: a Transport over a pseudo-terminal (the virtual board's UART, or any pty),
// through termios in raw mode. libserialport 0.1.1 refuses ptys (sp_get_port_by_name gives
// SP_ERR_ARG; TIOCMGET on a pty is ENOTTY), hence this transport beside SerialTransport.
//
// Raw mode (cfmakeraw): no echo, no line editing, no CR/LF translation, 8 data bits, no parity;
// non-blocking with poll() for the timeouts. The baud rate is set too (a pty ignores it,
// but a real tty opened through this class then runs at the requested rate).
#ifndef HC_HIL_PTY_TRANSPORT_HPP
#define HC_HIL_PTY_TRANSPORT_HPP

#include <cstdint>
#include <string>

#include "hil/transport.hpp"

namespace hc::hil {

class PtyTransport final : public Transport {
 public:
  // Opens `path` (e.g. /dev/pts/7, or a symlink to it). Throws TransportError naming the path
  // and the system's reason when it cannot be opened or is not a terminal.
  explicit PtyTransport(const std::string& path, uint32_t baud = 115200);
  // Takes ownership of an already open terminal file descriptor (e.g. one end of openpty()).
  PtyTransport(int fd, const std::string& name);
  ~PtyTransport() override;
  PtyTransport(const PtyTransport&) = delete;
  PtyTransport& operator=(const PtyTransport&) = delete;

  void write(const uint8_t* data, size_t n) override;
  size_t read(uint8_t* buf, size_t max, std::chrono::milliseconds timeout) override;
  void flush() override;
  void drain() override;
  void close() override;
  bool is_open() const override { return fd_ >= 0; }
  std::string description() const override { return "pty " + path_; }

  using Transport::write;

 private:
  void make_raw(uint32_t baud);
  int fd_ = -1;
  std::string path_;
};

// True when `path` (after following symlinks) is a pseudo-terminal slave (Unix98 ptys,
// character-device majors 136..143, i.e. /dev/pts/N).
bool is_pty_path(const std::string& path);

}  // namespace hc::hil

#endif  // HC_HIL_PTY_TRANSPORT_HPP
