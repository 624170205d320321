// The HIL session (hil/session.hpp) against a scripted board on the other end of a real pty: the
// handshake's outcomes, a request re-sent when its reply is lost, a NAK reported as the board's
// refusal. The real firmware's side is checked by the hil CTest runs
// (tests/cmake/hil_harness.cmake).
#include "hil/session.hpp"

#include <gtest/gtest.h>

#include <algorithm>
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

// STATUS half `part` of a record whose frames_sent is 1234, answering GET_STATUS `seq`.
void answer_status(ScriptedBoard& b, uint16_t seq, const std::vector<uint8_t>& pl) {
  p::StatusMsg st{};
  st.frames_sent = 1234;
  st.heading_ignored = 77;  // in the second half
  uint8_t record[p::kStatusRecordLen];
  p::put_status_record(st, record);
  p::StatusPart sp{};
  sp.ref_seq = seq;
  sp.part = pl.at(0);
  std::copy_n(record + sp.part * p::kStatusPartBytes, p::kStatusPartBytes, sp.bytes);
  b.send(p::encode_status, sp);
}

TEST(SessionTest, RequestIsSentAgainWhenItsReplyIsLost) {
  auto pty = test::make_pty_pair();
  std::atomic<int> asked{0};
  ScriptedBoard board(*pty.master, [&](ScriptedBoard& b, uint8_t type, uint16_t seq,
                                       const std::vector<uint8_t>& pl) {
    answer_hello(b, type, pl, p::kProtocolVersion);
    if (type != p::msg::kGetStatus || ++asked == 1) return;  // the first reply is "lost"
    answer_status(b, seq, pl);
  });
  Session s(*pty.slave, "scripted board");
  s.handshake(fast_timing());
  s.set_reply_policy(100ms, 3);
  const p::StatusMsg st = s.get_status();
  EXPECT_EQ(st.frames_sent, 1234u);
  EXPECT_EQ(st.heading_ignored, 77u);
  EXPECT_EQ(s.counters().retries, 1u);
  EXPECT_EQ(asked.load(), 3);  // the first half twice, the second once
}

// A reply that comes after its attempt timed out still answers the request: with many attempts
// of a short timeout on a slow or faulty link, no good reply is thrown away.
TEST(SessionTest, LateReplyToAnEarlierAttemptAnswersTheRequest) {
  auto pty = test::make_pty_pair();
  std::atomic<int> asked{0};
  ScriptedBoard board(*pty.master, [&](ScriptedBoard& b, uint8_t type, uint16_t seq,
                                       const std::vector<uint8_t>& pl) {
    answer_hello(b, type, pl, p::kProtocolVersion);
    if (type != p::msg::kSetMode || ++asked > 1) return;  // only the first attempt is answered
    std::this_thread::sleep_for(150ms);                   // after its 100 ms timeout
    b.send(p::encode_ack, p::AckMsg{p::msg::kSetMode, seq});
  });
  Session s(*pty.slave, "scripted board");
  s.handshake(fast_timing());
  s.set_reply_policy(100ms, 3);
  s.set_mode(p::kModeIdle, true);
  EXPECT_EQ(s.counters().retries, 1u);
}

// docs/protocol.md §5: the image in four ACKed parts, then COMMIT_CONFIG with its CRC; the board's
// CONFIG_RESULT must carry the same CRC.
TEST(SessionTest, SetConfigStagesFourPartsAndCommitsTheImagesCrc) {
  auto pty = test::make_pty_pair();
  std::vector<uint8_t> staged(p::kDeviceConfigLen, 0);
  std::atomic<int> parts{0};
  std::atomic<bool> wrong_crc{false};
  ScriptedBoard board(*pty.master, [&](ScriptedBoard& b, uint8_t type, uint16_t seq,
                                       const std::vector<uint8_t>& pl) {
    answer_hello(b, type, pl, p::kProtocolVersion);
    if (type == p::msg::kSetConfig) {
      p::SetConfigPart m{};
      ASSERT_TRUE(p::parse_set_config(pl.data(), static_cast<uint16_t>(pl.size()), &m));
      std::copy_n(m.bytes, p::kConfigPartBytes, staged.begin() + m.part * p::kConfigPartBytes);
      ++parts;
      b.send(p::encode_ack, p::AckMsg{type, seq});
    } else if (type == p::msg::kCommitConfig) {
      p::CommitConfigMsg m{};
      ASSERT_TRUE(p::parse_commit_config(pl.data(), static_cast<uint16_t>(pl.size()), &m));
      const uint16_t crc = p::crc16(staged.data(), p::kDeviceConfigLen);
      EXPECT_EQ(m.crc, crc);
      b.send(p::encode_config_result,
             p::ConfigResultMsg{seq, 0, 0, static_cast<uint16_t>(wrong_crc ? crc ^ 1 : crc)});
    }
  });
  Session s(*pty.slave, "scripted board");
  s.handshake(fast_timing());
  p::DeviceConfig c = p::default_device_config();
  c.heading_fixed_turns = 0x01020304u;
  c.pipeline.cal[0].phi.a1 = -5;
  const p::ConfigResultMsg r = s.set_config(c);
  EXPECT_EQ(parts.load(), p::kConfigParts);
  p::DeviceConfig back{};
  p::read_device_config(staged.data(), &back);
  EXPECT_EQ(back.heading_fixed_turns, 0x01020304u);
  EXPECT_EQ(back.pipeline.cal[0].phi.a1, -5);
  EXPECT_EQ(r.crc, p::crc16(staged.data(), p::kDeviceConfigLen));
  wrong_crc = true;
  try {
    s.set_config(c);
    FAIL() << "a board running another configuration was accepted";
  } catch (const SessionError& e) {
    EXPECT_EQ(e.kind(), SessionErrorKind::Refused);
    EXPECT_NE(std::string(e.what()).find("configuration CRC"), std::string::npos) << e.what();
  }
}

// docs/protocol.md §11: the accepted fault rate follows from the message sizes and attempts.
TEST(SessionTest, AcceptedFaultRateKeepsTheRunsConfigurationFailureBelowTheBound) {
  HandshakeTiming vboard;  // the virtual board without bootloader: HELLO every 250 ms for 11 s
  vboard.boot_wait = 0ms;
  vboard.hello_burst = vboard.timeout;
  EXPECT_EQ(hello_attempts(vboard), 44u);
  EXPECT_EQ(hello_attempts(HandshakeTiming{}), 8u);  // §7 bursts: 4 at 1.5 s, 4 at 9.5 s
  const auto ex = run_exchanges(vboard, kFaultRetries);
  unsigned largest = 0;
  for (const auto& e : ex) largest = std::max(largest, e.bytes);
  EXPECT_EQ(largest, 56u);  // GET_STATUS half: 9 + 47 bytes; HELLO 53, SET_CONFIG part 46
  const double limit = max_fault_rate(ex, kConfigFailureBound);
  EXPECT_LT(config_failure_probability(limit, ex), kConfigFailureBound);
  EXPECT_GT(config_failure_probability(limit + 1e-4, ex), kConfigFailureBound);
  EXPECT_GT(limit, 0.02);  // the CTest fault run's 1 % with margin
  EXPECT_LT(limit, 0.03);
  EXPECT_LT(config_failure_probability(0.01, ex), 1e-12);
  // The single 226-byte SET_CONFIG round trip of protocol 1 with 21 attempts, at 1 %: 1 in 10.
  const std::vector<LinkExchange> v1 = {{"SET_CONFIG", 226, 21, 1}};
  EXPECT_NEAR(config_failure_probability(0.01, v1), 0.10, 0.01);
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
