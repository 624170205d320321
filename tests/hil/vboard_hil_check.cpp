// Slower virtual-board checks (CTest label hil, tests/cmake/hil.cmake): real-time throttling,
// flashing through the real avrdude and Debian's stk500v2 bootloader, and the project's own
// firmware booting in the virtual board, its lockstep window and its heading-mismatch flag.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "firmware/core/protocol.hpp"
#include "hil/pty_transport.hpp"
#include "hil/session.hpp"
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

// The firmware in the virtual board (free-running), after the handshake.
struct FirmwareLink {
  static constexpr uint8_t kCodes = 60;  // the board's schedule (HELLO_RESP max_block_codes)
  std::unique_ptr<VBoard> board;
  std::unique_ptr<PtyTransport> link;
  std::unique_ptr<Session> session_;
  BoardInfo info;
  FirmwareLink() {
    VBoard::set_simavr_log_level(1);
    VBoardConfig c;
    c.elf = HC_FIRMWARE_ELF;
    c.wait_for_client = true;
    board = std::make_unique<VBoard>(c);
    board->start();
    link = std::make_unique<PtyTransport>(board->port_path(), proto::kBaudRate);
    session_ = std::make_unique<Session>(*link, "virtual board");
    HandshakeTiming t;
    t.boot_wait = 0ms;
    info = session_->handshake(t);
  }
  Session& session() { return *session_; }
  static proto::SamplesMsg block(uint32_t index, uint32_t heading) {
    proto::SamplesMsg b{};
    b.h.frame_index = index;
    b.h.heading_turns = heading;
    b.h.lock_bits = 3;
    b.h.count = kCodes;
    for (uint8_t i = 0; i < b.h.count; ++i)
      b.codes[i] = static_cast<uint16_t>((200 + 13 * i) % 1024);
    return b;
  }
  // FRAMEs and receive-overrun NAKs until nothing comes for `quiet`.
  void collect(std::vector<proto::FrameMsg>* frames, int* overrun_naks,
               std::chrono::milliseconds quiet = 1500ms) {
    while (const auto m = session().receive(quiet)) {
      proto::FrameMsg f{};
      proto::NakMsg n{};
      if (m->type == proto::msg::kFrame &&
          proto::parse_frame(m->payload.data(), static_cast<uint16_t>(m->payload.size()), &f))
        frames->push_back(f);
      if (m->type == proto::msg::kNak &&
          proto::parse_nak(m->payload.data(), static_cast<uint16_t>(m->payload.size()), &n) &&
          n.reason == proto::kNakRxOverrun)
        ++*overrun_naks;
    }
  }
};

// docs/protocol.md §6: the host may keep lockstep_window(60) = 3 blocks in flight; blocks sent
// back to back overrun the board's receive ring, and the board says so (NAK, FRAME flag, STATUS).
TEST(VBoardHil, LockstepWindowLosesNothingAndBlocksBeyondItOverrunTheReceiveRingVisibly) {
  FirmwareLink f;
  ASSERT_EQ(f.info.hello.max_block_codes, FirmwareLink::kCodes);
  const size_t window = proto::lockstep_window(f.info.hello.max_block_codes);
  ASSERT_EQ(window, 3u);

  f.session().set_mode(proto::kModeHilLockstep, true);
  const uint32_t n = 60;
  uint32_t sent = 0;
  std::vector<proto::FrameMsg> frames;
  int naks = 0;
  while (sent < window) f.session().send_samples(FirmwareLink::block(sent++, 0));
  while (frames.size() < n) {
    const auto m = f.session().receive(2000ms);
    ASSERT_TRUE(m) << "no FRAME within 2 s after " << frames.size() << " of " << n;
    proto::FrameMsg fm{};
    if (m->type == proto::msg::kNak) ++naks;
    if (m->type != proto::msg::kFrame ||
        !proto::parse_frame(m->payload.data(), static_cast<uint16_t>(m->payload.size()), &fm))
      continue;
    EXPECT_EQ(fm.frame_index, frames.size());
    EXPECT_EQ(fm.frame_flags & proto::kFrameRxOverrun, 0);
    frames.push_back(fm);
    if (sent < n) f.session().send_samples(FirmwareLink::block(sent++, 0));
  }
  EXPECT_EQ(naks, 0);
  const proto::StatusMsg in_window = f.session().get_status();
  EXPECT_EQ(in_window.rx_overruns, 0u);
  EXPECT_EQ(in_window.rx_crc + in_window.rx_truncated + in_window.rx_malformed, 0u);
  EXPECT_EQ(in_window.blocks_received, n);

  // The same blocks all at once: the board processes a block slower than the next one arrives.
  f.session().set_mode(proto::kModeHilLockstep, true);
  const uint32_t burst = 100;
  for (uint32_t i = 0; i < burst; ++i) f.session().send_samples(FirmwareLink::block(i, 0));
  frames.clear();
  f.collect(&frames, &naks);
  const proto::StatusMsg over = f.session().get_status();
  bool flagged = false;
  for (const auto& fm : frames) flagged = flagged || (fm.frame_flags & proto::kFrameRxOverrun);
  std::printf(
      "%u blocks back to back: %zu FRAMEs, %d receive-overrun NAKs, rx_overruns %u, "
      "blocks_received %u\n",
      burst, frames.size(), naks, over.rx_overruns, over.blocks_received);
  EXPECT_LT(frames.size(), burst);
  EXPECT_GT(naks, 0);
  EXPECT_TRUE(flagged);
  EXPECT_GT(over.rx_overruns, 0u);
  EXPECT_EQ(over.blocks_received, frames.size());  // every block the board got was answered
  EXPECT_EQ(f.board->failure(), "");
}

// What the host sends and what the board uses: with heading_source = fixed the board uses its
// fixed heading, and flags each frame whose block carried another (and counts them in STATUS).
TEST(VBoardHil, SamplesHeadingTheFixedHeadingOverridesIsFlaggedAndCounted) {
  FirmwareLink f;
  proto::DeviceConfig c = proto::default_device_config();
  c.heading_source = proto::kHeadingFixed;
  c.heading_fixed_turns = 0x20000000u;
  f.session().set_config(c);
  f.session().set_mode(proto::kModeHilLockstep, true);
  const uint32_t headings[] = {0x11111111u, 0x20000000u, 0x33333333u};
  for (uint32_t i = 0; i < 3; ++i) {
    const auto fm = f.session().exchange(FirmwareLink::block(i, headings[i]), 2000ms);
    ASSERT_TRUE(fm) << "no FRAME for block " << i;
    EXPECT_EQ(fm->heading_turns, 0x20000000u);
    EXPECT_EQ((fm->frame_flags & proto::kFrameHeadingIgnored) != 0, headings[i] != 0x20000000u)
        << "block " << i;
  }
  EXPECT_EQ(f.session().get_status().heading_ignored, 2u);
  // From the host: no flag, the block's heading used.
  c.heading_source = proto::kHeadingFromHost;
  f.session().set_mode(proto::kModeIdle, true);
  f.session().set_config(c);
  f.session().set_mode(proto::kModeHilLockstep, true);
  const auto fm = f.session().exchange(FirmwareLink::block(0, 0x11111111u), 2000ms);
  ASSERT_TRUE(fm);
  EXPECT_EQ(fm->heading_turns, 0x11111111u);
  EXPECT_EQ(fm->frame_flags & proto::kFrameHeadingIgnored, 0);
  EXPECT_EQ(f.session().get_status().heading_ignored, 0u);
}
#endif

}  // namespace
}  // namespace hc::hil
