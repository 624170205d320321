// The HIL session (hil/session.hpp) against a scripted board on the other end of a real pty: the
// handshake's outcomes, a request re-sent when its reply is lost, a NAK reported as the board's
// refusal. The real firmware's side is checked by the hil CTest runs
// (tests/cmake/hil_harness.cmake).
#include "hil/session.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <functional>
#include <thread>

#include "pty_pair.hpp"

namespace hc::hil {
namespace {

namespace p = hc::proto;
using namespace std::chrono_literals;

// A minimal board: decodes what the host sends and answers through `reply` until stopped.
class ScriptedBoard {
 public:
  using Reply = std::function<void(ScriptedBoard&, uint8_t type, uint16_t seq,
                                   const std::vector<uint8_t>& payload)>;
  ScriptedBoard(Transport& t, Reply reply) : t_(t), reply_(std::move(reply)) {
    thread_ = std::thread([this] { run(); });
  }
  ~ScriptedBoard() {
    stop_ = true;
    thread_.join();
  }
  template <typename F, typename M>
  void send(F encode, const M& m) {
    uint8_t buf[p::kMaxWireFrame];
    t_.write(buf, encode(m, seq_++, buf, sizeof buf));
  }
  int received(uint8_t type) const { return type == p::msg::kGetStatus ? statuses_.load() : 0; }

 private:
  void run() {
    p::Decoder d(p::kSideBoard);
    uint8_t buf[256];
    while (!stop_) {
      const size_t n = t_.read(buf, sizeof buf, 20ms);
      for (size_t i = 0; i < n; ++i) {
        if (!d.push(buf[i])) continue;
        if (d.type() == p::msg::kGetStatus) ++statuses_;
        reply_(*this, d.type(), d.seq(),
               std::vector<uint8_t>(d.payload(), d.payload() + d.payload_len()));
      }
    }
  }
  Transport& t_;
  Reply reply_;
  uint16_t seq_ = 0;
  std::atomic<bool> stop_{false};
  std::atomic<int> statuses_{0};
  std::thread thread_;
};

HandshakeTiming fast_timing() {
  HandshakeTiming t;
  t.boot_wait = 0ms;
  t.hello_retry = 50ms;
  t.hello_burst = 200ms;
  t.bootloader_quiet = 100ms;
  t.timeout = 600ms;
  return t;
}

void answer_hello(ScriptedBoard& b, uint8_t type, const std::vector<uint8_t>& payload,
                  uint16_t protocol) {
  if (type != p::msg::kHello) return;
  p::HelloReq h{};
  ASSERT_TRUE(p::parse_hello(payload.data(), static_cast<uint16_t>(payload.size()), &h));
  p::HelloResp r{};
  r.nonce = h.nonce;
  r.protocol_version = protocol;
  r.fw_major = 9;
  r.fw_minor = 8;
  r.fw_patch = 7;
  r.fifo_capacity = 480;
  b.send(p::encode_hello_resp, r);
}

TEST(SessionTest, HandshakeReturnsTheBoardsVersionAndEepromStatus) {
  auto pty = test::make_pty_pair();
  ScriptedBoard board(*pty.master,
                      [](ScriptedBoard& b, uint8_t type, uint16_t, const std::vector<uint8_t>& pl) {
                        answer_hello(b, type, pl, p::kProtocolVersion);
                      });
  Session s(*pty.slave, "scripted board");
  const BoardInfo info = s.handshake(fast_timing());
  EXPECT_EQ(info.firmware_version, "9.8.7");
  EXPECT_EQ(info.hello.fifo_capacity, 480u);
  EXPECT_EQ(info.eeprom_status, "configuration loaded from EEPROM");
}

TEST(SessionTest, HandshakeNamesBothVersionsOnAProtocolMismatch) {
  auto pty = test::make_pty_pair();
  ScriptedBoard board(*pty.master,
                      [](ScriptedBoard& b, uint8_t type, uint16_t, const std::vector<uint8_t>& pl) {
                        answer_hello(b, type, pl, static_cast<uint16_t>(p::kProtocolVersion + 1));
                      });
  Session s(*pty.slave, "scripted board");
  try {
    s.handshake(fast_timing());
    FAIL() << "a board of another protocol version was accepted";
  } catch (const SessionError& e) {
    EXPECT_EQ(e.kind(), SessionErrorKind::VersionMismatch);
    const std::string m = e.what();
    EXPECT_NE(m.find("protocol version " + std::to_string(p::kProtocolVersion + 1)),
              std::string::npos)
        << m;
    EXPECT_NE(m.find("this host speaks protocol version " + std::to_string(p::kProtocolVersion)),
              std::string::npos)
        << m;
  }
}

TEST(SessionTest, HandshakeGivesUpWithTheDocumentedMessageWhenNothingAnswers) {
  auto pty = test::make_pty_pair();
  Session s(*pty.slave, "/dev/ttyACM9");
  const auto t0 = std::chrono::steady_clock::now();
  try {
    s.handshake(fast_timing());
    FAIL() << "a silent port passed the handshake";
  } catch (const SessionError& e) {
    EXPECT_EQ(e.kind(), SessionErrorKind::NoAnswer);
    EXPECT_NE(std::string(e.what()).find("no HELLO response from /dev/ttyACM9"), std::string::npos)
        << e.what();
  }
  // Bounded by the timeout (0.6 s), plus one burst at most.
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 1500ms);
}

TEST(SessionTest, RequestIsSentAgainWhenItsReplyIsLost) {
  auto pty = test::make_pty_pair();
  std::atomic<int> asked{0};
  ScriptedBoard board(
      *pty.master, [&](ScriptedBoard& b, uint8_t type, uint16_t, const std::vector<uint8_t>& pl) {
        answer_hello(b, type, pl, p::kProtocolVersion);
        if (type != p::msg::kGetStatus || ++asked == 1) return;  // the first reply is "lost"
        p::StatusMsg st{};
        st.frames_sent = 1234;
        b.send(p::encode_status, st);
      });
  Session s(*pty.slave, "scripted board");
  s.handshake(fast_timing());
  s.set_reply_policy(100ms, 3);
  EXPECT_EQ(s.get_status().frames_sent, 1234u);
  EXPECT_EQ(s.counters().retries, 1u);
  EXPECT_EQ(asked.load(), 2);
}

TEST(SessionTest, NakIsTheBoardsRefusalAndIsNotRetried) {
  auto pty = test::make_pty_pair();
  std::atomic<int> asked{0};
  ScriptedBoard board(*pty.master, [&](ScriptedBoard& b, uint8_t type, uint16_t seq,
                                       const std::vector<uint8_t>& pl) {
    answer_hello(b, type, pl, p::kProtocolVersion);
    if (type != p::msg::kSetMode) return;
    ++asked;
    b.send(p::encode_nak, p::NakMsg{p::msg::kSetMode, seq, p::kNakWrongMode, p::kModeLive});
  });
  Session s(*pty.slave, "scripted board");
  s.handshake(fast_timing());
  try {
    s.set_mode(p::kModeHilLockstep, true);
    FAIL() << "a NAK passed as an ACK";
  } catch (const SessionError& e) {
    EXPECT_EQ(e.kind(), SessionErrorKind::Refused);
    EXPECT_NE(std::string(e.what()).find("not allowed in the board's current mode (live)"),
              std::string::npos)
        << e.what();
  }
  EXPECT_EQ(asked.load(), 1);
  EXPECT_EQ(s.counters().naks, 1u);
}

TEST(SessionTest, LinkThatGoesAwayIsClosedNotSilence) {
  auto pty = test::make_pty_pair();
  Session s(*pty.slave, "scripted board");
  pty.master->close();
  try {
    s.receive(200ms);
    FAIL() << "a closed link read as silence";
  } catch (const SessionError& e) {
    EXPECT_EQ(e.kind(), SessionErrorKind::Closed);
  }
}

}  // namespace
}  // namespace hc::hil
