// AVR-only fast paths of dsp/fixed.hpp against the generic C expressions, run in simavr
// (tests/cmake/fwperf.cmake): every AVR-specific routine must give the very integers of the
// host path. Edge operands (0, +-1, powers of two and their neighbours, INT32_MIN/MAX, byte
// patterns that exercise every carry) crossed with each other, then pseudo-random operands
// (xorshift32) of full width and of every byte length. Prints on UART0 (500000 baud) and halts
// (sleep with interrupts off ends a simavr run):
//   fixed_avr_check <routine> cases=<n> mismatches=<m> [first a=.. b=..]
//   fixed_avr_check cycles <routine> fast=<c> generic=<c>
//   fixed_avr_check total_mismatches=<m>
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>

#include "dsp/fixed.hpp"
#include "firmware/core/frame_pipeline.hpp"
#include "firmware/core/protocol.hpp"

namespace {

using namespace hc;

void uart_put(char c) {
  while (!(UCSR0A & _BV(UDRE0))) {
  }
  UDR0 = static_cast<uint8_t>(c);
}
void put_str(const char* t) {
  while (*t) uart_put(*t++);
}
void put_u32(uint32_t v) {
  char d[11];
  uint8_t n = 0;
  do {
    d[n++] = static_cast<char>('0' + v % 10u);
    v /= 10u;
  } while (v != 0);
  while (n > 0) uart_put(d[--n]);
}
void put_hex32(uint32_t v) {
  put_str("0x");
  for (int8_t i = 7; i >= 0; --i) {
    const uint8_t d = static_cast<uint8_t>((v >> (4 * i)) & 0xFu);
    uart_put(static_cast<char>(d < 10 ? '0' + d : 'a' + d - 10));
  }
}

uint32_t rng_state = 0x12345678u;
uint32_t xorshift32() {
  uint32_t x = rng_state;
  x ^= x << 13;
  x ^= x >> 17;
  x ^= x << 5;
  rng_state = x;
  return x;
}

const uint32_t kEdges[] = {
    0x00000000u, 0x00000001u, 0xFFFFFFFFu, 0x00000002u, 0xFFFFFFFEu, 0x7FFFFFFFu, 0x80000000u,
    0x80000001u, 0x7FFFFFFEu, 0x000000FFu, 0x0000FFFFu, 0x00FFFFFFu, 0xFF000000u, 0xFFFF0000u,
    0xFFFFFF00u, 0x00000100u, 0x00010000u, 0x01000000u, 0x40000000u, 0xC0000000u, 0x20000000u,
    0x55555555u, 0xAAAAAAAAu, 0x01010101u, 0xFEFEFEFEu, 0x00FF00FFu, 0xFF00FF00u, 0x12345678u,
    0x89ABCDEFu, 0x3B9ACA00u, 0xC4653600u, 0x00000080u, 0x00008000u, 0x00800000u, 0xFFFFFF7Fu,
    0xFFFF7FFFu, 0xFF7FFFFFu, 0x20000001u, 0xDFFFFFFFu, 0x0000007Fu, 0x00007FFFu, 0x007FFFFFu,
};
const uint8_t kNumEdges = sizeof kEdges / sizeof kEdges[0];

// A random operand whose magnitude has a random byte length (so small operands, whose high
// bytes are all 0x00 or 0xFF, are drawn as often as full-width ones).
int32_t random_operand() {
  const uint32_t r = xorshift32();
  const uint8_t bits = static_cast<uint8_t>(xorshift32() % 33u);
  uint32_t v = bits >= 32 ? r : (r & ((UINT32_C(1) << bits) - 1u));
  if (xorshift32() & 1u) v = ~v;  // negative values of the same size
  return static_cast<int32_t>(v);
}

uint32_t total_mismatches = 0;

struct Tally {
  const char* name;
  uint32_t cases;
  uint32_t mismatches;
};

void report(const Tally& t) {
  put_str("fixed_avr_check ");
  put_str(t.name);
  put_str(" cases=");
  put_u32(t.cases);
  put_str(" mismatches=");
  put_u32(t.mismatches);
  put_str("\n");
  total_mismatches += t.mismatches;
}

void first_mismatch(Tally* t, uint32_t a, uint32_t b) {
  if (t->mismatches++ == 0) {
    put_str("fixed_avr_check ");
    put_str(t->name);
    put_str(" first mismatch a=");
    put_hex32(a);
    put_str(" b=");
    put_hex32(b);
    put_str("\n");
  }
}

void check_mul(Tally* t, int32_t a, int32_t b) {
  ++t->cases;
  if (fx::mul32x32(a, b) != fx::mul32x32_generic(a, b)) {
    first_mismatch(t, static_cast<uint32_t>(a), static_cast<uint32_t>(b));
  }
}

void check_mul32x32() {
  Tally t = {"mul32x32", 0, 0};
  for (uint8_t i = 0; i < kNumEdges; ++i) {
    for (uint8_t j = 0; j < kNumEdges; ++j) {
      check_mul(&t, static_cast<int32_t>(kEdges[i]), static_cast<int32_t>(kEdges[j]));
    }
  }
  for (uint16_t k = 0; k < 6000; ++k) {
    const int32_t a = random_operand();
    const int32_t b = random_operand();
    check_mul(&t, a, b);
  }
  report(t);
}

// A random int64 of magnitude below 2^bits (bits <= 62), either sign.
int64_t random_wide(uint8_t bits) {
  union {
    uint64_t v;
    uint32_t w[2];
  } u;
  u.w[0] = xorshift32();
  u.w[1] = xorshift32();
  uint64_t m = bits == 0 ? 0u : (u.v & ((UINT64_C(1) << bits) - 1u));
  const int64_t v = static_cast<int64_t>(m);
  return (xorshift32() & 1u) ? -v : v;
}

uint8_t bit_length(uint64_t v) {
  uint8_t b = 0;
  while (v != 0) {
    ++b;
    v >>= 1;
  }
  return b;
}

// mul64x32_shr_round's AVR path against the portable path, within its contract: |x| < 2^62,
// 1 <= n <= 62, result in int64 (bit lengths: len(x) + len(c) - n <= 61 keeps every
// intermediate of the portable path in range too).
void check_mul64x32_shr_round() {
  Tally t = {"mul64x32_shr_round", 0, 0};
  const int64_t xs[] = {0,
                        1,
                        -1,
                        INT64_C(0x3FFFFFFFFFFFFFFF),
                        -INT64_C(0x3FFFFFFFFFFFFFFF),
                        INT64_C(0x80000000),
                        -INT64_C(0x80000000),
                        INT64_C(0x7FFFFFFF),
                        INT64_C(0xFFFFFFFF),
                        -INT64_C(0xFFFFFFFF),
                        INT64_C(0x17FFFFFFF),
                        -INT64_C(0x180000001),
                        INT64_C(-98765432109)};
  const int32_t cs[] = {0, 1, -1, 2345678, 1500000, fx::kInt32Max, fx::kInt32Min, -7};
  const uint8_t ns[] = {29, 33, 32, 31, 62, 40};
  for (uint8_t i = 0; i < sizeof xs / sizeof xs[0]; ++i) {
    for (uint8_t j = 0; j < sizeof cs / sizeof cs[0]; ++j) {
      for (uint8_t k = 0; k < sizeof ns / sizeof ns[0]; ++k) {
        const uint64_t ax = static_cast<uint64_t>(xs[i] < 0 ? -xs[i] : xs[i]);
        const uint64_t ac = static_cast<uint64_t>(cs[j] < 0 ? -static_cast<int64_t>(cs[j]) : cs[j]);
        if (bit_length(ax) + bit_length(ac) > 61 + ns[k]) continue;
        ++t.cases;
        if (fx::mul64x32_shr_round(xs[i], cs[j], ns[k]) !=
            fx::mul64x32_shr_round_portable(xs[i], cs[j], ns[k])) {
          first_mismatch(&t, static_cast<uint32_t>(xs[i]), static_cast<uint32_t>(cs[j]));
        }
      }
    }
  }
  for (uint16_t r = 0; r < 3000; ++r) {
    const int64_t x = random_wide(static_cast<uint8_t>(xorshift32() % 63u));
    const int32_t c = random_operand();
    // Mostly the firmware's n = 29, the rest anywhere in [1, 62].
    const uint8_t n = (r & 1u) ? 29 : static_cast<uint8_t>(1u + xorshift32() % 62u);
    const uint64_t ax = static_cast<uint64_t>(x < 0 ? -x : x);
    const uint64_t ac = static_cast<uint64_t>(c < 0 ? -static_cast<int64_t>(c) : c);
    if (bit_length(ax) + bit_length(ac) > 61 + n) continue;
    ++t.cases;
    if (fx::mul64x32_shr_round(x, c, n) != fx::mul64x32_shr_round_portable(x, c, n)) {
      first_mismatch(&t, static_cast<uint32_t>(x), static_cast<uint32_t>(c));
    }
  }
  report(t);
}

void check_ratio(Tally* t, int32_t num, uint32_t den) {
  ++t->cases;
  if (fw::ratio_q29(num, den) != fw::ratio_q29_generic(num, den)) {
    first_mismatch(t, static_cast<uint32_t>(num), den);
  }
}

// fw::ratio_q29's AVR long division against the 64-bit division, inside its contract
// (|num| <= den < 2^20) and outside it (the generic fallback), den = 0 included.
void check_ratio_q29() {
  Tally t = {"ratio_q29", 0, 0};
  const uint32_t dens[] = {0,
                           1,
                           2,
                           3,
                           7,
                           10,
                           255,
                           256,
                           1023,
                           1024,
                           10230,
                           65535,
                           65536,
                           UINT32_C(0x7FFFF),
                           UINT32_C(0x80000),
                           UINT32_C(0xFFFFE),
                           UINT32_C(0xFFFFF),
                           UINT32_C(0x100000),
                           UINT32_C(0x100001)};
  for (uint8_t i = 0; i < sizeof dens / sizeof dens[0]; ++i) {
    const uint32_t d = dens[i];
    const int32_t di = static_cast<int32_t>(d);
    const int32_t nums[] = {0,      1,         -1,     di,        -di,    di - 1,   -(di - 1),
                            di / 2, -(di / 2), di / 3, -(di / 3), di + 1, -(di + 1)};
    for (uint8_t j = 0; j < sizeof nums / sizeof nums[0]; ++j) check_ratio(&t, nums[j], d);
  }
  for (uint16_t r = 0; r < 4000; ++r) {
    const uint8_t bits = static_cast<uint8_t>(1u + xorshift32() % 20u);
    const uint32_t d = xorshift32() & ((UINT32_C(1) << bits) - 1u);
    const uint32_t m = d == 0 ? 0u : xorshift32() % (d + 1u);
    const int32_t num = (xorshift32() & 1u) ? -static_cast<int32_t>(m) : static_cast<int32_t>(m);
    check_ratio(&t, num, d);
  }
  report(t);
}

// The word-pair kernels of fx::avr against the int64 expressions, on the same operands as
// mul32x32 (edges crossed, then pseudo-random), from an accumulator that is itself random.
uint64_t words(uint32_t lo, uint32_t hi) {
  return (static_cast<uint64_t>(hi) << 32) | lo;
}

void check_words(Tally* t, int32_t a, int32_t b, uint32_t l0, uint32_t h0) {
  const uint64_t acc = words(l0, h0);
  const uint64_t p = static_cast<uint64_t>(fx::mul32x32_generic(a, b));
  uint32_t lo = 0;
  uint32_t hi = 0;
  bool ok = true;
  fx::avr::mul_words(a, b, &lo, &hi);
  ok = ok && words(lo, hi) == p;
  fx::avr::umul_words(static_cast<uint32_t>(a), static_cast<uint32_t>(b), &lo, &hi);
  ok = ok && words(lo, hi) == static_cast<uint64_t>(static_cast<uint32_t>(a)) *
                                  static_cast<uint64_t>(static_cast<uint32_t>(b));
  lo = l0;
  hi = h0;
  fx::avr::mac_words(a, b, &lo, &hi);
  ok = ok && words(lo, hi) == acc + p;
  lo = l0;
  hi = h0;
  fx::avr::msc_words(a, b, &lo, &hi);
  ok = ok && words(lo, hi) == acc - p;
  // round_shr_words: the low word of shr_round(x, n) and byte 7 of x + 2^(n-1)
  uint8_t top = 0;
  const int64_t x = static_cast<int64_t>(acc);
  const int64_t r29 = fx::shr_round(x >> 2, 29);  // |x| < 2^62 keeps shr_round in contract
  const int64_t r30 = fx::shr_round(x >> 2, 30);
  const uint64_t xs = static_cast<uint64_t>(x >> 2);
  ++t->cases;
  ok =
      ok && fx::avr::round_shr_words<29>(static_cast<uint32_t>(xs), static_cast<uint32_t>(xs >> 32),
                                         &top) == static_cast<uint32_t>(r29);
  ok = ok && top == static_cast<uint8_t>((xs + (UINT64_C(1) << 28)) >> 56);
  ok =
      ok && fx::avr::round_shr_words<30>(static_cast<uint32_t>(xs), static_cast<uint32_t>(xs >> 32),
                                         &top) == static_cast<uint32_t>(r30);
  ok = ok && top == static_cast<uint8_t>((xs + (UINT64_C(1) << 29)) >> 56);
  if (!ok) first_mismatch(t, static_cast<uint32_t>(a), static_cast<uint32_t>(b));
}

void check_word_kernels() {
  Tally t = {"mul_words/mac_words/msc_words/round_shr_words", 0, 0};
  for (uint8_t i = 0; i < kNumEdges; ++i) {
    for (uint8_t j = 0; j < kNumEdges; ++j) {
      check_words(&t, static_cast<int32_t>(kEdges[i]), static_cast<int32_t>(kEdges[j]),
                  kEdges[(i + j) % kNumEdges], kEdges[(i * 7 + j) % kNumEdges]);
    }
  }
  for (uint16_t k = 0; k < 2000; ++k) {
    const int32_t a = random_operand();
    const int32_t b = random_operand();
    const uint32_t l0 = static_cast<uint32_t>(random_operand());
    const uint32_t h0 = static_cast<uint32_t>(random_operand());
    check_words(&t, a, b, l0, h0);
  }
  report(t);
}

// The pipeline kernels of firmware/core/frame_pipeline.hpp against their generic twins.
void check_pipeline_kernels() {
  Tally sq = {"square_q29", 0, 0};
  Tally sn = {"sin_q30", 0, 0};
  Tally eq = {"eq1_q29", 0, 0};
  Tally of = {"offset_um", 0, 0};
  Tally ro = {"rotate_um", 0, 0};
  for (uint16_t k = 0; k < 1500; ++k) {
    // square: S in [-2^29, 2^29] in the pipeline; any int32 is checked
    const int32_t s = k < kNumEdges ? static_cast<int32_t>(kEdges[k]) : random_operand();
    ++sq.cases;
    if (fw::square_q29(s) != fw::square_q29_generic(s))
      first_mismatch(&sq, static_cast<uint32_t>(s), 0);
    // sin: every quadrant, edges and random turns
    const uint32_t turns = k < kNumEdges ? kEdges[k] : xorshift32();
    ++sn.cases;
    if (fw::sin_q30(turns) != fw::sin_q30_generic(turns) ||
        fw::cos_q30(turns) != fw::sin_q30_generic(turns + UINT32_C(0x40000000)))
      first_mismatch(&sn, turns, 0);
    // Eq. 1: any int32 coefficients, ratios in [-2^29, 2^29] and their squares
    fw::AxisCoeffs a;
    a.a1 = random_operand();
    a.a2 = random_operand();
    a.a3 = random_operand();
    a.a4 = random_operand();
    a.b = random_operand();
    const int32_t lim = fw::kRatioOne;
    int32_t sp = random_operand() % (lim + 1);
    int32_t ss = random_operand() % (lim + 1);
    if (k % 7 == 0) sp = (k & 8) ? lim : -lim;
    if (k % 11 == 0) ss = (k & 16) ? lim : -lim;
    if (k % 5 == 0) {
      a.a1 = (k & 1) ? fx::kInt32Min : fx::kInt32Max;
      a.a2 = a.a1;
      a.a3 = a.a1;
      a.a4 = a.a1;
      a.b = a.a1;
    }
    const int32_t sp2 = fw::square_q29_generic(sp);
    const int32_t ss2 = fw::square_q29_generic(ss);
    const int64_t r = fw::eq1_q29(a, sp, ss, sp2, ss2);
    ++eq.cases;
    if (r != fw::eq1_q29_generic(a, sp, ss, sp2, ss2))
      first_mismatch(&eq, static_cast<uint32_t>(a.a1), static_cast<uint32_t>(sp));
    // offset: that r, and r of every magnitude up to the contract's 5 2^36 (and beyond: the
    // generic fallback), with Z of every size and sign
    int32_t z = random_operand();
    if (k % 3 == 0) z = static_cast<int32_t>(xorshift32() % 4000000u) + 1;
    if (k % 17 == 0) z = fx::kInt32Max;
    const int64_t rr = (k & 1) ? r : random_wide(static_cast<uint8_t>(xorshift32() % 43u));
    bool o1 = false;
    bool o2 = false;
    ++of.cases;
    if (fw::offset_um(rr, z, &o1) != fw::offset_um_generic(rr, z, &o2) || o1 != o2)
      first_mismatch(&of, static_cast<uint32_t>(rr), static_cast<uint32_t>(z));
    // rotation: trig from the kernel, any int32 offsets (saturation included)
    fw::HeadingTrig tr;
    tr.set(fw::cos_q30(turns), fw::sin_q30(turns));
    if (k % 13 == 0) {
      tr.set((k & 2) ? fw::kTrigOne : -fw::kTrigOne, (k & 4) ? fw::kTrigOne : -fw::kTrigOne);
    }
    const int32_t xs = random_operand();
    const int32_t ys = random_operand();
    int32_t x1 = 0;
    int32_t y1 = 0;
    int32_t x2 = 0;
    int32_t y2 = 0;
    o1 = false;
    o2 = false;
    fw::rotate_um(xs, ys, tr, &x1, &y1, &o1);
    fw::rotate_um_generic(xs, ys, tr, &x2, &y2, &o2);
    ++ro.cases;
    if (x1 != x2 || y1 != y2 || o1 != o2)
      first_mismatch(&ro, static_cast<uint32_t>(xs), static_cast<uint32_t>(ys));
  }
  report(sq);
  report(sn);
  report(eq);
  report(of);
  report(ro);
}

// proto::crc16_update's table step against the bit-at-a-time division: every high byte of the
// running CRC with 16 bytes (every table index hi ^ byte 16 times), the low byte varied.
void check_crc16() {
  Tally t = {"crc16_update", 0, 0};
  for (uint16_t hi = 0; hi < 256; ++hi) {
    for (uint16_t b = 0; b < 256; b = static_cast<uint16_t>(b + 17u)) {
      const uint16_t crc = static_cast<uint16_t>((hi << 8) | ((hi * 31u + b * 7u) & 0xFFu));
      ++t.cases;
      if (proto::crc16_update(crc, static_cast<uint8_t>(b)) !=
          proto::crc16_update_bitwise(crc, static_cast<uint8_t>(b)))
        first_mismatch(&t, crc, b);
    }
  }
  static const uint8_t kCheck[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
  ++t.cases;
  if (proto::crc16(kCheck, sizeof kCheck) != proto::kCrc16Check) first_mismatch(&t, 0, 0);
  report(t);
}

// proto::encode_frame's direct path against the FrameWriter encoding of the same message:
// random fields, many of them with zero bytes (so COBS has blocks of every length), every
// capacity around the frame's size.
void check_encode_frame() {
  Tally t = {"encode_frame", 0, 0};
  for (uint16_t k = 0; k < 400; ++k) {
    proto::FrameMsg m;
    uint8_t* raw = reinterpret_cast<uint8_t*>(&m);
    for (uint16_t i = 0; i < sizeof m; ++i) {
      const uint32_t r = xorshift32();
      raw[i] = (r & 3u) == 0 ? 0 : static_cast<uint8_t>(r >> 8);
    }
    if (k % 5 == 0) {
      for (uint16_t i = 0; i < sizeof m; ++i) raw[i] = 0;
    }
    const uint16_t seq = static_cast<uint16_t>(k * 977u);
    uint8_t a[proto::kMaxWireFrame];
    uint8_t b[proto::kMaxWireFrame];
    const uint16_t cap = k < 40 ? static_cast<uint16_t>(proto::kFrameWireBytes - 20u + k)
                                : static_cast<uint16_t>(sizeof a);
    for (uint16_t i = 0; i < sizeof a; ++i) a[i] = b[i] = 0xA5u;
    const uint16_t na = proto::encode_frame(m, seq, a, cap);
    const uint16_t nb = proto::encode_frame_writer(m, seq, b, cap);
    ++t.cases;
    bool same = na == nb;
    for (uint16_t i = 0; same && i < na; ++i) same = a[i] == b[i];
    if (!same) first_mismatch(&t, k, cap);
  }
  report(t);
}

// Timer1 at the CPU clock, interrupts off: cycles of one call (probe cost subtracted).
uint16_t now() {
  return TCNT1;
}

void time_mul32x32() {
  volatile int32_t va = -123456789;
  volatile int32_t vb = 987654321;
  volatile int64_t sink;
  const uint16_t t0 = now();
  const uint16_t t1 = now();
  const uint16_t probe = static_cast<uint16_t>(t1 - t0);
  uint16_t s = now();
  sink = fx::mul32x32(va, vb);
  uint16_t e = now();
  const uint16_t fast = static_cast<uint16_t>(e - s - probe);
  s = now();
  sink = fx::mul32x32_generic(va, vb);
  e = now();
  const uint16_t generic = static_cast<uint16_t>(e - s - probe);
  (void)sink;
  put_str("fixed_avr_check cycles mul32x32 fast=");
  put_u32(fast);
  put_str(" generic=");
  put_u32(generic);
  put_str("\n");
}

}  // namespace

int main() {
  cli();
  UCSR0A = _BV(U2X0);  // 500000 baud: U2X first (simavr recomputes the rate on UBRR0L)
  UBRR0H = 0;
  UBRR0L = 3;
  UCSR0C = static_cast<uint8_t>(_BV(UCSZ01) | _BV(UCSZ00));
  UCSR0B = _BV(TXEN0);
  TCCR1A = 0;
  TCCR1B = _BV(CS10);  // Timer1 at clk/1
  check_mul32x32();
  check_mul64x32_shr_round();
  check_ratio_q29();
  check_word_kernels();
  check_pipeline_kernels();
  check_encode_frame();
  check_crc16();
  time_mul32x32();
  put_str("fixed_avr_check total_mismatches=");
  put_u32(total_mismatches);
  put_str("\n");
  while (!(UCSR0A & _BV(TXC0))) {
  }
  sleep_enable();
  sleep_cpu();  // interrupts are off: simavr ends the run here
  for (;;) {
  }
}
