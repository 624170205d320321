#include "hil/pty_transport.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

namespace hc::hil {

namespace {

std::string sys_error(const std::string& what) {
  return what + ": " + std::strerror(errno);
}

speed_t speed_for(uint32_t baud) {
  switch (baud) {
    case 9600:
      return B9600;
    case 19200:
      return B19200;
    case 38400:
      return B38400;
    case 57600:
      return B57600;
    case 115200:
      return B115200;
    case 230400:
      return B230400;
    case 460800:
      return B460800;
    case 500000:
      return B500000;
    case 921600:
      return B921600;
    case 1000000:
      return B1000000;
    case 2000000:
      return B2000000;
    default:
      return 0;
  }
}

constexpr int kWriteTimeoutMs = 5000;

}  // namespace

bool is_pty_path(const std::string& path) {
  std::error_code ec;
  const auto real = std::filesystem::canonical(path, ec);
  struct stat st {};
  if (ec || ::stat(real.c_str(), &st) != 0 || !S_ISCHR(st.st_mode)) return false;
  const unsigned maj = major(st.st_rdev);
  return maj >= 136 && maj <= 143;
}

PtyTransport::PtyTransport(const std::string& path, uint32_t baud) : path_(path) {
  if (speed_for(baud) == 0)
    throw TransportError("pty " + path + ": unsupported baud rate " + std::to_string(baud) +
                         " (use a standard rate such as 115200 or 1000000)");
  fd_ = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd_ < 0) throw TransportError(sys_error("cannot open " + path));
  if (!::isatty(fd_)) {
    ::close(fd_);
    fd_ = -1;
    throw TransportError(path + " is not a terminal (expected a pty such as /dev/pts/N)");
  }
  make_raw(baud);
}

PtyTransport::PtyTransport(int fd, const std::string& name) : fd_(fd), path_(name) {
  if (fd_ < 0) throw TransportError("pty " + name + ": invalid file descriptor");
  const int fl = ::fcntl(fd_, F_GETFL);
  if (fl < 0 || ::fcntl(fd_, F_SETFL, fl | O_NONBLOCK) != 0)
    throw TransportError(sys_error("pty " + name + ": fcntl"));
  if (::isatty(fd_)) make_raw(115200);
}

PtyTransport::~PtyTransport() {
  close();
}

void PtyTransport::make_raw(uint32_t baud) {
  termios t{};
  if (::tcgetattr(fd_, &t) != 0) throw TransportError(sys_error("pty " + path_ + ": tcgetattr"));
  ::cfmakeraw(&t);
  t.c_cflag |= CLOCAL | CREAD;
  t.c_cflag &= ~static_cast<tcflag_t>(CSTOPB | PARENB | CRTSCTS);
  // VMIN = 1 with O_NONBLOCK: "no data" is EAGAIN and a hang-up is EOF or EIO (with VMIN = 0
  // Linux returns 0 for both).
  t.c_cc[VMIN] = 1;
  t.c_cc[VTIME] = 0;
  ::cfsetispeed(&t, speed_for(baud));
  ::cfsetospeed(&t, speed_for(baud));
  if (::tcsetattr(fd_, TCSANOW, &t) != 0)
    throw TransportError(sys_error("pty " + path_ + ": tcsetattr (raw mode)"));
}

void PtyTransport::write(const uint8_t* data, size_t n) {
  if (fd_ < 0) throw TransportClosed("pty " + path_ + ": write on a closed transport");
  size_t done = 0;
  while (done < n) {
    const ssize_t w = ::write(fd_, data + done, n - done);
    if (w > 0) {
      done += static_cast<size_t>(w);
      continue;
    }
    if (w < 0 && errno == EINTR) continue;
    if (w < 0 && errno != EAGAIN) {
      if (errno == EIO) throw TransportClosed("pty " + path_ + ": the other end closed");
      throw TransportError(sys_error("pty " + path_ + ": write"));
    }
    pollfd p{fd_, POLLOUT, 0};
    const int r = ::poll(&p, 1, kWriteTimeoutMs);
    if (r == 0)
      throw TransportError("pty " + path_ +
                           ": write blocked for 5 s (nobody reading the other end)");
    if (r < 0 && errno != EINTR) throw TransportError(sys_error("pty " + path_ + ": poll"));
    if (r > 0 && (p.revents & (POLLHUP | POLLERR)) && !(p.revents & POLLOUT))
      throw TransportClosed("pty " + path_ + ": the other end closed");
  }
}

size_t PtyTransport::read(uint8_t* buf, size_t max, std::chrono::milliseconds timeout) {
  if (fd_ < 0) throw TransportClosed("pty " + path_ + ": read on a closed transport");
  if (max == 0) return 0;
  using clock = std::chrono::steady_clock;
  const auto deadline = clock::now() + timeout;
  for (;;) {
    const ssize_t r = ::read(fd_, buf, max);
    if (r > 0) return static_cast<size_t>(r);
    if (r == 0 || (r < 0 && errno == EIO))
      throw TransportClosed("pty " + path_ + ": the other end closed");
    if (errno != EAGAIN && errno != EINTR)
      throw TransportError(sys_error("pty " + path_ + ": read"));
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - clock::now());
    if (left.count() <= 0) return 0;
    pollfd p{fd_, POLLIN, 0};
    const int pr = ::poll(&p, 1, static_cast<int>(left.count()));
    if (pr < 0 && errno != EINTR) throw TransportError(sys_error("pty " + path_ + ": poll"));
    if (pr == 0) return 0;
    // POLLHUP without POLLIN: the master side is gone; read() above reports it as EIO.
  }
}

void PtyTransport::flush() {
  if (fd_ < 0) throw TransportClosed("pty " + path_ + ": flush on a closed transport");
  ::tcflush(fd_, TCIOFLUSH);
}

void PtyTransport::drain() {
  if (fd_ < 0) throw TransportClosed("pty " + path_ + ": drain on a closed transport");
  ::tcdrain(fd_);
}

void PtyTransport::close() {
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
}

}  // namespace hc::hil
