// Fault-injecting transport (hil/fault_transport.hpp) over a real pty pair: every fault it makes
// is recorded exactly (replaying the record on the original bytes gives what the other end
// received), runs are reproducible from the seed, and a disconnect stops the link at the byte.
#include "hil/fault_transport.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <vector>

#include "firmware/core/protocol.hpp"
#include "pty_pair.hpp"

namespace hc::hil {
namespace {

using namespace std::chrono_literals;

std::vector<uint8_t> pattern(size_t n, uint64_t seed) {
  prng::Xoshiro256ss r(seed, 7);
  std::vector<uint8_t> v(n);
  for (auto& b : v) b = static_cast<uint8_t>(r.next() >> 56);
  return v;
}

FaultConfig one_percent_each(uint64_t seed) {
  FaultConfig c;
  c.seed = seed;
  c.p_drop = c.p_flip = c.p_insert = c.p_duplicate = 0.01;
  return c;
}

// Writes `data` through `w` in chunks of 700 bytes, reading the other end `r` as it goes.
std::vector<uint8_t> pump(Transport& w, Transport& r, const std::vector<uint8_t>& data) {
  std::vector<uint8_t> got;
  for (size_t i = 0; i < data.size(); i += 700) {
    const size_t n = std::min<size_t>(700, data.size() - i);
    w.write(data.data() + i, n);
    for (;;) {
      uint8_t buf[2048];
      const size_t k = r.read(buf, sizeof buf, 30ms);
      if (k == 0) break;
      got.insert(got.end(), buf, buf + k);
    }
  }
  return got;
}

TEST(FaultTransportTest, EveryWriteFaultIsRecordedAndReplaysToWhatTheOtherEndReceived) {
  auto p = test::make_pty_pair();
  FaultTransport f(std::move(p.master), one_percent_each(11));
  const auto data = pattern(20000, 1);
  const auto got = pump(f, *p.slave, data);
  const auto ev = f.events();
  EXPECT_EQ(got, FaultTransport::replay(data, ev, true));
  const FaultCounts c = f.counts();
  EXPECT_EQ(c.written_in, 20000u);
  EXPECT_EQ(c.written_out, got.size());
  EXPECT_EQ(c.byte_faults(), ev.size());
  EXPECT_EQ(got.size(), 20000u - c.drop + c.insert + c.duplicate);
  // 1 % each of 20000 bytes: each kind happened (expected 200, P(0) ~ e^-200).
  EXPECT_GT(c.drop, 0u);
  EXPECT_GT(c.flip, 0u);
  EXPECT_GT(c.insert, 0u);
  EXPECT_GT(c.duplicate, 0u);
  for (const auto& e : ev) {
    EXPECT_TRUE(e.written);
    EXPECT_EQ(e.original, data[e.offset]);
    if (e.kind == FaultKind::Flip) {
      EXPECT_EQ(e.result, data[e.offset] ^ (1u << e.bit));
    }
  }
}

TEST(FaultTransportTest, ReadFaultsAreRecordedTheSameWay) {
  auto p = test::make_pty_pair();
  FaultConfig c = one_percent_each(12);
  c.direction = FaultConfig::Direction::Read;
  FaultTransport f(std::move(p.master), c);
  const auto data = pattern(10000, 2);
  const auto got = pump(*p.slave, f, data);
  EXPECT_EQ(got, FaultTransport::replay(data, f.events(), false));
  EXPECT_EQ(f.counts().read_in, 10000u);
  EXPECT_GT(f.counts().byte_faults(), 0u);
  // Writes are left alone in this direction setting.
  f.write({1, 2, 3});
  EXPECT_EQ(p.slave->read_bytes(3, 1000ms), (std::vector<uint8_t>{1, 2, 3}));
}

TEST(FaultTransportTest, TheSameSeedGivesTheSameFaultsWhateverTheChunking) {
  auto p1 = test::make_pty_pair();
  auto p2 = test::make_pty_pair();
  FaultTransport a(std::move(p1.master), one_percent_each(5));
  FaultTransport b(std::move(p2.master), one_percent_each(5));
  const auto data = pattern(3000, 3);
  const auto got_a = pump(a, *p1.slave, data);
  std::vector<uint8_t> got_b;  // byte by byte this time
  for (size_t i = 0; i < data.size(); i += 1) {
    b.write(&data[i], 1);
    if (i % 500 == 499 || i + 1 == data.size()) {
      const auto more = p2.slave->read_bytes(4000, 50ms);
      got_b.insert(got_b.end(), more.begin(), more.end());
    }
  }
  EXPECT_EQ(got_a, got_b);
  const auto ea = a.events(), eb = b.events();
  ASSERT_EQ(ea.size(), eb.size());
  for (size_t i = 0; i < ea.size(); ++i) {
    EXPECT_EQ(ea[i].offset, eb[i].offset);
    EXPECT_EQ(ea[i].kind, eb[i].kind);
  }
}

TEST(FaultTransportTest, ZeroProbabilitiesPassEveryByteUntouched) {
  auto p = test::make_pty_pair();
  FaultTransport f(std::move(p.master), FaultConfig{});
  const auto data = pattern(5000, 4);
  EXPECT_EQ(pump(f, *p.slave, data), data);
  EXPECT_TRUE(f.events().empty());
}

TEST(FaultTransportTest, DisconnectsAfterExactlyNBytes) {
  auto p = test::make_pty_pair();
  FaultConfig c;
  c.disconnect_after = 1000;
  FaultTransport f(std::move(p.master), c);
  const auto data = pattern(1500, 5);
  f.write(data.data(), 600);
  EXPECT_EQ(p.slave->read_bytes(600, 1000ms),
            std::vector<uint8_t>(data.begin(), data.begin() + 600));
  // The next 400 bytes go out, then the link is cut (the pty's master is closed: the slave
  // sees a hang-up, which may discard what it had not read yet, so the counts are checked).
  EXPECT_THROW(f.write(data.data() + 600, 900), TransportClosed);
  EXPECT_FALSE(f.is_open());
  EXPECT_THROW(f.write({1}), TransportClosed);
  EXPECT_EQ(f.counts().written_in, 1000u);
  EXPECT_EQ(f.counts().written_out, 1000u);
  const auto ev = f.events();
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].kind, FaultKind::Disconnect);
  EXPECT_EQ(ev[0].offset, 1000u);
  EXPECT_TRUE(f.counts().disconnected);
}

TEST(FaultTransportTest, StallsAndDelaysAreRecordedAndTakeTheirTime) {
  auto p = test::make_pty_pair();
  FaultConfig c;
  c.p_stall = 1.0;
  c.stall = 20ms;
  c.write_delay = std::chrono::microseconds(5000);
  FaultTransport f(std::move(p.master), c);
  const auto t0 = std::chrono::steady_clock::now();
  f.write({1});
  f.write({2});
  // Two calls, each 5 ms delay + 20 ms stall; 45 ms allows for the clock's granularity.
  EXPECT_GE(std::chrono::steady_clock::now() - t0, 45ms);
  EXPECT_EQ(f.counts().stall, 2u);
  EXPECT_EQ(p.slave->read_bytes(2, 1000ms), (std::vector<uint8_t>{1, 2}));
}

TEST(FaultTransportTest, AnEscapedFrameIsDamagedWithAValidCrcOnceAndTheRestPassUntouched) {
  auto p = test::make_pty_pair();
  FaultConfig c;
  c.escape_frames = {3};
  FaultTransport f(std::move(p.master), c);
  std::vector<uint8_t> sent;
  const uint32_t index[6] = {0, 1, 3, 2, 3, 4};  // frame 3 twice: damaged the first time only
  for (uint32_t i = 0; i < 6; ++i) {
    proto::FrameMsg m{};
    m.frame_index = index[i];
    m.carrier[0].x_um = 1000 + static_cast<int32_t>(i);
    uint8_t wire[proto::kMaxWireFrame];
    const uint16_t n = proto::encode_frame(m, static_cast<uint16_t>(i), wire, sizeof wire);
    sent.insert(sent.end(), wire, wire + n);
  }
  p.slave->write(sent);
  const auto got = f.read_bytes(sent.size(), 2000ms);
  ASSERT_EQ(got.size(), sent.size());  // the same length: COBS and CRC re-done in place
  proto::Decoder d(proto::kSideHost);
  std::vector<proto::FrameMsg> frames;
  for (uint8_t b : got) {
    proto::FrameMsg m{};
    if (d.push(b) && proto::parse_frame(d.payload(), d.payload_len(), &m)) frames.push_back(m);
  }
  ASSERT_EQ(frames.size(), 6u);
  EXPECT_EQ(d.counters().crc, 0u);  // it passes the CRC check
  for (uint32_t i = 0; i < 6; ++i)
    EXPECT_EQ(frames[i].carrier[0].x_um, (1000 + static_cast<int32_t>(i)) ^ (i == 2 ? 1 : 0)) << i;
  EXPECT_EQ(f.escaped_frames(), std::vector<uint32_t>{3});
  EXPECT_TRUE(f.events().empty());
}

TEST(FaultTransportTest, RejectsImpossibleProbabilities) {
  auto p = test::make_pty_pair();
  FaultConfig c;
  c.p_drop = 0.7;
  c.p_flip = 0.5;
  EXPECT_THROW(FaultTransport(std::move(p.master), c), std::invalid_argument);
  auto q = test::make_pty_pair();
  FaultConfig d;
  d.p_insert = -0.1;
  EXPECT_THROW(FaultTransport(std::move(q.master), d), std::invalid_argument);
}

}  // namespace
}  // namespace hc::hil
