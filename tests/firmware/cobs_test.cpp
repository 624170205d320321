// COBS framing (firmware/core/cobs.hpp): the published encodings (Cheshire & Baker; the worked
// examples of the COBS literature), the 254/255-byte run boundaries, all-zero data, and the
// byte-at-a-time decoder's resynchronisation after truncated and oversized frames.
#include "firmware/core/cobs.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

namespace {

using hc::proto::cobs_decode;
using hc::proto::cobs_encode;
using hc::proto::cobs_max_encoded;
using hc::proto::CobsDecoder;
using Bytes = std::vector<uint8_t>;

Bytes encode(const Bytes& in) {
  Bytes out(cobs_max_encoded(static_cast<uint16_t>(in.size())));
  const uint16_t n = cobs_encode(in.data(), static_cast<uint16_t>(in.size()), out.data(),
                                 static_cast<uint16_t>(out.size()));
  out.resize(n);
  return out;
}

Bytes decode(const Bytes& in, bool* ok) {
  Bytes out(in.size() + 1);
  uint16_t n = 0;
  *ok = cobs_decode(in.data(), static_cast<uint16_t>(in.size()), out.data(),
                    static_cast<uint16_t>(out.size()), &n);
  out.resize(*ok ? n : 0);
  return out;
}

Bytes run(uint8_t first, uint16_t n) {  // first, first+1, ... skipping 0
  Bytes v;
  uint8_t b = first;
  for (uint16_t i = 0; i < n; ++i) {
    v.push_back(b);
    b = static_cast<uint8_t>(b == 0xFF ? 1 : b + 1);
  }
  return v;
}

Bytes cat(Bytes a, const Bytes& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

void expect_round_trip(const Bytes& data, const Bytes& encoded) {
  EXPECT_EQ(encode(data), encoded);
  bool ok = false;
  EXPECT_EQ(decode(encoded, &ok), data);
  EXPECT_TRUE(ok);
  for (uint8_t b : encoded) EXPECT_NE(b, 0) << "an encoding never contains the delimiter";
}

TEST(CobsTest, EncodesThePublishedExamples) {
  expect_round_trip({}, {0x01});
  expect_round_trip({0x00}, {0x01, 0x01});
  expect_round_trip({0x00, 0x00}, {0x01, 0x01, 0x01});
  expect_round_trip({0x00, 0x11, 0x00}, {0x01, 0x02, 0x11, 0x01});
  expect_round_trip({0x11, 0x22, 0x00, 0x33}, {0x03, 0x11, 0x22, 0x02, 0x33});
  expect_round_trip({0x11, 0x22, 0x33, 0x44}, {0x05, 0x11, 0x22, 0x33, 0x44});
  expect_round_trip({0x11, 0x00, 0x00, 0x00}, {0x02, 0x11, 0x01, 0x01, 0x01});
}

TEST(CobsTest, A254ByteRunIsOneFullBlockWithoutTrailingBlock) {
  const Bytes data = run(0x01, 254);  // 01 .. FE
  expect_round_trip(data, cat({0xFF}, data));
  EXPECT_EQ(encode(data).size(), 255u);
}

TEST(CobsTest, A255ByteRunSplitsAfter254Bytes) {
  const Bytes data = run(0x01, 255);  // 01 .. FE FF
  expect_round_trip(data, cat(cat({0xFF}, run(0x01, 254)), {0x02, 0xFF}));
}

TEST(CobsTest, A254ByteRunFollowedByZeroAddsTwoBlocks) {
  const Bytes data = cat(run(0x02, 254), {0x00});  // 02 .. FF 00
  expect_round_trip(data, cat(cat({0xFF}, run(0x02, 254)), {0x01, 0x01}));
}

TEST(CobsTest, A253ByteRunFollowedByZeroAndByte) {
  const Bytes data = cat(run(0x03, 253), {0x00, 0x01});  // 03 .. FF 00 01
  expect_round_trip(data, cat(cat({0xFE}, run(0x03, 253)), {0x02, 0x01}));
}

TEST(CobsTest, AllZerosEncodeAsOneCodeBytePerZeroPlusOne) {
  for (size_t n : {1u, 2u, 253u, 254u, 255u, 600u}) {
    const Bytes data(n, 0x00);
    expect_round_trip(data, Bytes(n + 1u, 0x01));
  }
}

TEST(CobsTest, EncodedLengthNeverExceedsTheBound) {
  for (uint16_t n = 0; n < 1100; ++n) {
    const Bytes data = run(0x01, n);
    EXPECT_LE(encode(data).size(), cobs_max_encoded(n)) << n;
    EXPECT_EQ(encode(data).size(), n == 0 ? 1u : n + (n + 253u) / 254u) << n;
  }
}

TEST(CobsTest, DecoderAcceptsTheTrailing01BlockAfterAFullBlock) {
  const Bytes data = run(0x01, 254);
  bool ok = false;
  EXPECT_EQ(decode(cat(cat({0xFF}, data), {0x01}), &ok), data);
  EXPECT_TRUE(ok);
}

TEST(CobsTest, EncodeIntoTooSmallBufferReturnsZero) {
  const Bytes data = {0x11, 0x22, 0x00, 0x33};  // needs 5 bytes
  uint8_t out[8] = {};
  for (uint16_t cap = 0; cap < 5; ++cap) EXPECT_EQ(cobs_encode(data.data(), 4, out, cap), 0) << cap;
  EXPECT_EQ(cobs_encode(data.data(), 4, out, 5), 5);
}

TEST(CobsTest, WholeBufferDecodeRejectsMalformedInput) {
  bool ok = true;
  decode({0x03, 0x11}, &ok);  // block promises 2 bytes, 1 present
  EXPECT_FALSE(ok);
  decode({0x03, 0x11, 0x00, 0x22}, &ok);  // contains the delimiter
  EXPECT_FALSE(ok);
  decode({0x00}, &ok);
  EXPECT_FALSE(ok);
  uint8_t out[2];
  uint16_t n = 0;
  const uint8_t in[] = {0x04, 0x11, 0x22, 0x33};
  EXPECT_FALSE(cobs_decode(in, 4, out, 2, &n)) << "output beyond cap";
}

// The streaming decoder: one push per byte, the result of each 0x00.
template <uint16_t N>
std::vector<int> push_all(CobsDecoder<N>& d, const Bytes& in, std::vector<Bytes>* frames) {
  std::vector<int> results;
  for (uint8_t b : in) {
    const int r = d.push(b);
    if (r != CobsDecoder<N>::kNone) results.push_back(r);
    if (r == CobsDecoder<N>::kFrame) frames->emplace_back(d.data(), d.data() + d.length());
  }
  return results;
}

TEST(CobsTest, StreamingDecoderDeliversFramesBetweenDelimitersAndIgnoresEmptyOnes) {
  using D = CobsDecoder<600>;
  D d;
  const Bytes a = run(0x01, 255);
  const Bytes b(300, 0x00);
  const Bytes stream =
      cat(cat(cat(cat({0x00, 0x00}, encode(a)), {0x00, 0x00, 0x00}), encode(b)), {0x00});
  std::vector<Bytes> frames;
  EXPECT_EQ(push_all(d, stream, &frames), (std::vector<int>{D::kFrame, D::kFrame}));
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0], a);
  EXPECT_EQ(frames[1], b);
}

TEST(CobsTest, StreamingDecoderReportsTruncationAndResynchronises) {
  using D = CobsDecoder<64>;
  D d;
  const Bytes good = {0x11, 0x00, 0x22, 0x33};
  Bytes cut = encode(good);  // 02 11 03 22 33
  cut.pop_back();            // the last block now ends early
  std::vector<Bytes> frames;
  EXPECT_EQ(push_all(d, cat(cat(cat(cut, {0x00}), encode(good)), {0x00}), &frames),
            (std::vector<int>{D::kTruncated, D::kFrame}));
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0], good);
}

TEST(CobsTest, StreamingDecoderReportsOversizeOnceAndDiscardsToTheNextDelimiter) {
  using D = CobsDecoder<16>;
  D d;
  const Bytes good = run(0x01, 16);
  const Bytes big = run(0x01, 17);
  std::vector<Bytes> frames;
  EXPECT_EQ(
      push_all(d,
               cat(cat(cat(cat(cat(encode(big), {0x00}), Bytes(40, 0x01)), {0x00}), encode(good)),
                   {0x00}),
               &frames),
      (std::vector<int>{D::kOversized, D::kOversized, D::kFrame}));
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0], good) << "exactly N bytes still fit";
}

}  // namespace
