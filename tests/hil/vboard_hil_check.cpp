// Slower virtual-board checks (CTest label hil, tests/cmake/hil.cmake): real-time throttling,
// flashing through the real avrdude and Debian's stk500v2 bootloader, and the project's own
// firmware booting in the virtual board.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "firmware/core/protocol.hpp"
#include "hil/pty_transport.hpp"
#include "hil/vboard.hpp"

namespace hc::hil {
namespace {

using namespace std::chrono_literals;

TEST(VBoardHil, RealTimeThrottleKeepsEmulatedTimeWithTheWallClock) {
  VBoardConfig c;
  c.elf = HC_UART_ECHO_ELF;
  c.realtime = true;
  VBoard board(c);
  const auto t0 = std::chrono::steady_clock::now();  // before the board's clock starts
  board.start();
  std::this_thread::sleep_for(2000ms);
  const double emulated = board.emulated_seconds();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  board.stop();
  ASSERT_EQ(board.failure(), "");
  // Never ahead: the throttle lets emulated time lead the wall clock (from the thread's start,
  // after t0) by at most its 1 ms chunk. Behind only by what a loaded host costs (thread start,
  // other processes on the shared 2-core machine): the lower bound is 0.9 (an unthrottled board
  // runs 2.5 to 140 times faster, see docs/hil.md).
  EXPECT_LE(emulated, wall + 0.002) << "emulated " << emulated << " s in " << wall << " s";
  EXPECT_GE(emulated / wall, 0.9) << "emulated " << emulated << " s in " << wall << " s";
}

#ifdef HC_AVRDUDE
TEST(VBoardHil, AvrdudeFlashesTheVirtualBoardThroughTheBootloader) {
  const std::string boot = default_bootloader_hex();
  if (boot.empty())
    GTEST_SKIP() << "stk500v2 bootloader not installed (apt-get install arduino-core-avr)";
  VBoardConfig c;
  c.bootloader_hex = boot;  // no application: avrdude brings it
  c.realtime = true;        // the bootloader waits for a programmer in wall-clock time
  c.reset_on_open = true;   // avrdude's open resets the board into the bootloader, like DTR
  VBoard board(c);
  board.start();
  const auto log = std::filesystem::temp_directory_path() /
                   ("hc_avrdude_" + std::to_string(::getpid()) + ".log");
  // The command a user runs against a real Mega, with the pty for the port; avrdude retries a
  // missing programmer forever, hence the time limit.
  const std::string cmd = std::string("timeout 60 ") + HC_AVRDUDE + " -p atmega2560 -c wiring -P " +
                          board.pty_path() + " -b 115200 -D -U flash:w:" + HC_UART_ECHO_HEX +
                          ":i > " + log.string() + " 2>&1";
  const int rc = std::system(cmd.c_str());
  std::stringstream out;
  out << std::ifstream(log).rdbuf();
  std::filesystem::remove(log);
  ASSERT_EQ(rc, 0) << cmd << "\n" << out.str();
  EXPECT_NE(out.str().find("verified"), std::string::npos) << out.str();
  // The bootloader started the flashed program; talk to it without another reset.
  board.set_reset_on_open(false);
  board.set_realtime(false);
  PtyTransport t(board.pty_path());
  board.set_adc_mv(5, 2500);
  std::this_thread::sleep_for(50ms);
  t.write({0xF5});
  // The program's "ECHO\n" banner comes first if it started after this open, else it was
  // dropped (nobody had the pty open): accept exactly those two cases.
  std::vector<uint8_t> r = t.read_bytes(3, 3000ms);
  if (r.size() == 3 && r[0] == 'E') {
    const auto more = t.read_bytes(5, 3000ms);
    r.insert(r.end(), more.begin(), more.end());
    ASSERT_EQ(std::string(r.begin(), r.begin() + 5), "ECHO\n");
    r.erase(r.begin(), r.begin() + 5);
  }
  ASSERT_EQ(r.size(), 3u);
  EXPECT_EQ(r[0], 0xF5);
  EXPECT_EQ(r[1] | (r[2] << 8), 511);  // 2500 * 1023 / 5000
  EXPECT_EQ(board.uart_baud(), 117647u);
  EXPECT_EQ(board.failure(), "");
}
#endif

#ifdef HC_FIRMWARE_ELF
TEST(VBoardHil, ProjectFirmwareBootsAndAnswersHelloOnItsUart) {
  VBoardConfig c;
  c.elf = HC_FIRMWARE_ELF;
  c.wait_for_client = true;
  VBoard board(c);
  board.start();
  PtyTransport t(board.pty_path());
  uint8_t wire[proto::kMaxWireFrame];
  const proto::HelloReq hello{proto::kProtocolVersion, 0xC0FFEE42u};
  const uint16_t n = proto::encode_hello(hello, 0, wire, sizeof wire);
  ASSERT_GT(n, 0);
  t.write(wire, n);
  proto::Decoder dec(proto::kSideHost);
  proto::HelloResp resp{};
  bool got = false;
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  while (!got && std::chrono::steady_clock::now() < deadline) {
    uint8_t buf[256];
    const size_t k = t.read(buf, sizeof buf, 100ms);
    for (size_t i = 0; i < k && !got; ++i)
      if (dec.push(buf[i]) && dec.type() == proto::msg::kHelloResp)
        got = proto::parse_hello_resp(dec.payload(), dec.payload_len(), &resp);
  }
  ASSERT_TRUE(got) << "no HELLO_RESP within 10 s; " << board.stats().bytes_from_board
                   << " bytes from the board; " << board.failure();
  EXPECT_EQ(resp.nonce, 0xC0FFEE42u);
  EXPECT_EQ(resp.protocol_version, proto::kProtocolVersion);
  EXPECT_EQ(board.uart_baud(), proto::kBaudRate);  // U2X0, UBRR0 = 3: exactly 500000
  EXPECT_EQ(board.failure(), "");
}
#endif

}  // namespace
}  // namespace hc::hil
