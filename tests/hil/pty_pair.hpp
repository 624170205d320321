// A connected pair of real byte transports for the transport tests: both ends of a fresh
// pseudo-terminal (openpty), each wrapped in a PtyTransport.
#ifndef HC_TESTS_HIL_PTY_PAIR_HPP
#define HC_TESTS_HIL_PTY_PAIR_HPP

#include <pty.h>
#include <termios.h>
#include <unistd.h>

#include <memory>
#include <stdexcept>
#include <string>

#include "hil/pty_transport.hpp"

namespace hc::hil::test {

struct PtyPair {
  std::unique_ptr<PtyTransport> master, slave;
  std::string slave_path;
};

inline PtyPair make_pty_pair() {
  int m = -1, s = -1;
  char name[256] = {};
  termios raw{};
  ::cfmakeraw(&raw);
  if (::openpty(&m, &s, name, &raw, nullptr) != 0) throw std::runtime_error("openpty failed");
  PtyPair p;
  p.slave_path = name;
  p.master = std::make_unique<PtyTransport>(m, "master of " + p.slave_path);
  p.slave = std::make_unique<PtyTransport>(s, p.slave_path);
  return p;
}

}  // namespace hc::hil::test

#endif  // HC_TESTS_HIL_PTY_PAIR_HPP
