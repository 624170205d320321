// The firmware's portable numeric core: one 100 Hz frame of ADC codes in, per carrier the
// difference-over-sum ratios S_phi, S_psi, the position X, Y from the paper's calibration
// polynomial (Sensors 2017, 17, 2518, §5.1 Eq. 1) and the heading rotation (§5.2.7 Eq. 19),
// and validity flags out. Shared unchanged by the AVR firmware (avr-g++ 5.4, gnu++11, no C++
// standard library, 16-bit int) and the host (g++ / clang++, C++20). docs/firmware_core.md has
// the derivations; dsp/estimator_ref.hpp is the same pipeline in double.
//
// Arithmetic contract
// -------------------
// Channels: ch = 3 * carrier + photodiode, photodiode 0 = Ph_l, 1 = Ph_r, 2 = Ph_m
// (dsp/adc.hpp's AdcSchedule; 10 conversions per channel per 10 ms frame by default).
//
// 1. Oversampling: S_ch = sum of the frame's codes of channel ch (uint16, at most
//    kMaxConversionsPerChannel = 64 codes of <= 1023, so S <= 65472: no overflow). The sum, not
//    the average, is kept: the ratios are scale-free, so dividing by the count would only throw
//    away the log2(10) = 3.3 bits of resolution the oversampling gains (a 10-code sum resolves
//    0.1 LSB of the mean, assuming >= 1 LSB of noise to dither the quantizer). Codes above 1023
//    are clamped to 1023 (and flag saturation).
// 2. Difference over sum, Q2.29 in int32 (LSB 2^-29 = 1.9e-9; |S| <= 1 by construction):
//      S_phi = (S_r - S_l) / (S_r + S_l)
//      S_psi = (S_m - S_virt) / (S_m + S_virt),  S_virt = (S_l + S_r) / 2
//            = (2 S_m - S_l - S_r) / (2 S_m + S_l + S_r)        (exact: no halving)
//    Numerator and denominator are exact integers (|n| <= d < 2^18); the quotient is
//    round-half-away-from-zero(n * 2^29 / d) computed in uint64 as (2|n| 2^29 + d) / (2 d), the
//    sign applied after: plain unsigned integer division, identical on every target. A zero
//    denominator gives S = 0 and kFlagZeroSum. Why Q2.29 and not Q1.14: a 10-code sum resolves
//    about 1 part in 2^15 of full scale, so a Q1.14 ratio (LSB 6.1e-5) would add quantization of
//    the order of the signal's own resolution; Q2.29 makes the ratio's rounding (<= 2^-30)
//    negligible against it while every later product still fits int64 (below).
// 3. Eq. 1, per axis: r = a1 S_phi^2 + a2 S_phi + a3 S_psi^2 + a4 S_psi + b, with r = -X/Z
//    (axis phi) or -Y/Z (axis psi). Coefficients: int32 Q7.24 (range [-128, 128), LSB 6.0e-8).
//    S^2 = round_half_up(S * S / 2^29), Q2.29, in [0, 2^29]. Each product a * S is Q.53 in
//    int64, |.| <= 2^31 2^29 = 2^60; b is scaled by 2^29 (multiplication, no shift of a negative
//    value); the 5-term sum is <= 5 2^60 < 2^63: no overflow for any int32 coefficients and any
//    |S| <= 1. r is rounded half up to Q.29: int64, |r| < 5 2^36.
// 4. Height: Z in int32 micrometres (> 0). X = round_half_up(-r_phi * Z / 2^29) micrometres,
//    Y likewise from r_psi (fx::mul64x32_shr_round: exact 96-bit product on every target), then
//    saturated to int32 um (+-2147 m) with kFlagOverflow. check_config() proves from the
//    coefficients and Z that the saturation can never be reached.
// 5. Eq. 19 rotation by the heading psi (uint32, Q0.32 turns: 2^32 = 2 pi, the NCO's phase
//    convention; resolution 1.5 nrad):  x = cos psi X_s - sin psi Y_s,  y = sin psi X_s +
//    cos psi Y_s. sin/cos are Q2.30 int32 from sin_q30(): quadrant folding plus the degree-13
//    odd Taylor polynomial of sin(pi/2 t), t in [0, 1] Q30, Horner in int64 with round-half-up
//    steps; error <= 4 LSB of Q30 (4e-9, tested against double). Not dsp/nco.hpp's sin_q15: its
//    1025-entry int16 table would sit in the AVR's RAM (2 KB of 8 KB) without PROGMEM, and its
//    1.2 LSB Q15 error (3.7e-5) would be 0.1 mm at 3 m. Products Q30 x um <= 2^61, sums <= 2^62,
//    rounded half up by 2^30, saturated to int32 um with kFlagOverflow.
// No floating point, no libm, no division other than the unsigned 64-bit one of step 2, no
// signed overflow, no dependence on the width of int.
//
// On the AVR (avr-g++ with the hardware multiplier) the kernels are the same integers computed
// without avr-gcc's 64-bit library calls: products and sums in two uint32 words (dsp/fixed.hpp
// fx::avr), rounding shifts and saturation on bytes, step 2's quotient by a long division in
// assembly, step 5's sine by the unsigned steps of sin_q30_magnitudes. The host compiles the
// *_generic twins; tests/avr/fixed_avr_check.cpp checks each AVR kernel against its twin in simavr
// (docs/firmware_core.md).
#ifndef HC_FIRMWARE_CORE_FRAME_PIPELINE_HPP
#define HC_FIRMWARE_CORE_FRAME_PIPELINE_HPP

#include <stdint.h>

#include "dsp/fixed.hpp"

namespace hc {
namespace fw {

static const uint8_t kCarriers = 2;
static const uint8_t kPhotodiodes = 3;
static const uint8_t kChannels = 6;
static const uint8_t kPhL = 0;
static const uint8_t kPhR = 1;
static const uint8_t kPhM = 2;

static const unsigned kRatioFracBits = 29;  // S_phi, S_psi, S^2, r: Q.29
static const unsigned kCoeffFracBits = 24;  // Eq. 1 coefficients: Q7.24
static const unsigned kTrigFracBits = 30;   // sin, cos: Q2.30
static const int32_t kRatioOne = INT32_C(1) << kRatioFracBits;
static const int32_t kTrigOne = INT32_C(1) << kTrigFracBits;
static const uint16_t kAdcMax = 1023;
static const uint8_t kMaxConversionsPerChannel = 64;  // 64 x 1023 fits uint16
static const uint8_t kCoeffsPerAxis = 5;
static const uint8_t kCoeffsPerCarrier = 10;

// Frame flags (bitmask per carrier). Any set bit means the position is not to be trusted.
static const uint8_t kFlagWeak = 0x01;       // S_r+S_l < min_sum or 2S_m+S_l+S_r < 2 min_sum
static const uint8_t kFlagUnlocked = 0x02;   // the carrier's PLL lock detector was off
static const uint8_t kFlagSaturated = 0x04;  // a code of the carrier reached sat_code
static const uint8_t kFlagZeroSum = 0x08;    // a ratio's denominator was 0 (S set to 0)
static const uint8_t kFlagBadCount = 0x10;   // a channel's conversion count != expected_count
static const uint8_t kFlagOverflow = 0x20;   // X or Y saturated to int32 um

// Eq. 1 coefficients of one axis, Q7.24: r = a1 S_phi^2 + a2 S_phi + a3 S_psi^2 + a4 S_psi + b.
struct AxisCoeffs {
  int32_t a1, a2, a3, a4, b;
};

// One carrier's calibration: phi gives -X/Z, psi gives -Y/Z.
struct CarrierCalibration {
  AxisCoeffs phi;
  AxisCoeffs psi;
};

struct PipelineConfig {
  CarrierCalibration cal[kCarriers];
  int32_t z_um;            // known height of the LED above the sensor, micrometres (> 0)
  uint16_t min_sum;        // weak threshold on S_r + S_l, in summed codes (S_virt side: x 2)
  uint16_t sat_code;       // a code >= sat_code flags saturation (1..1023)
  uint8_t expected_count;  // conversions per channel per frame (0 = do not check)
};

// Defaults: identity-like calibration r_phi = S_phi, r_psi = S_psi (a2 = a4 = 1), Z = 1.5 m (the
// paper's XY table), min_sum = 100 summed codes (two photodiodes averaging 5 LSB over 10
// conversions: below that the 0.5 LSB quantization step is > 10 % of the signal), sat 1023,
// 10 conversions per channel (AdcSchedule's default).
inline PipelineConfig default_config() {
  PipelineConfig c;
  for (uint8_t k = 0; k < kCarriers; ++k) {
    const AxisCoeffs phi = {0, INT32_C(1) << kCoeffFracBits, 0, 0, 0};
    const AxisCoeffs psi = {0, 0, 0, INT32_C(1) << kCoeffFracBits, 0};
    c.cal[k].phi = phi;
    c.cal[k].psi = psi;
  }
  c.z_um = INT32_C(1500000);
  c.min_sum = 100;
  c.sat_code = kAdcMax;
  c.expected_count = 10;
  return c;
}

// ---------------------------------------------------------------------------------------------
// Coefficient and configuration range checks (return codes, no exceptions).
// ---------------------------------------------------------------------------------------------
static const uint8_t kCheckOk = 0;
static const uint8_t kCheckCoeffOverflow = 1;   // a raw Q24 coefficient does not fit int32
static const uint8_t kCheckBadHeight = 2;       // z_um <= 0
static const uint8_t kCheckBadSatCode = 3;      // sat_code outside 1..1023
static const uint8_t kCheckOutputOverflow = 4;  // worst-case |x| + |y| could exceed int32 um
static const uint8_t kCheckBadCount = 5;        // expected_count > kMaxConversionsPerChannel

// Q7.24 coefficient from a wider raw value (round(c * 2^24) as the calibration tool computes it):
// kCheckOk and *out set, or kCheckCoeffOverflow (|c| >= 128) and *out untouched.
inline uint8_t coeff_from_raw_q24(int64_t raw, int32_t* out) {
  if (raw > fx::kInt32Max || raw < fx::kInt32Min) return kCheckCoeffOverflow;
  *out = static_cast<int32_t>(raw);
  return kCheckOk;
}

// Checks kCarriers * 10 raw Q24 coefficients, ordered carrier, axis (phi, psi), a1..a4, b. On
// failure *first_bad is the index of the first offending coefficient.
inline uint8_t check_coefficients(const int64_t* raw_q24, uint8_t count, uint8_t* first_bad) {
  int32_t tmp = 0;
  for (uint8_t i = 0; i < count; ++i) {
    if (coeff_from_raw_q24(raw_q24[i], &tmp) != kCheckOk) {
      *first_bad = i;
      return kCheckCoeffOverflow;
    }
  }
  return kCheckOk;
}

inline int64_t abs64(int64_t v) {
  return v < 0 ? -v : v;
}

// Sum of |coefficients| of one axis, Q24 (<= 5 2^31): since |S| <= 1 and S^2 <= 1, |r| <= it.
inline int64_t axis_bound_q24(const AxisCoeffs& a) {
  return abs64(a.a1) + abs64(a.a2) + abs64(a.a3) + abs64(a.a4) + abs64(a.b);
}

// Whole configuration. kCheckOutputOverflow (with *first_bad = carrier) when
// (B_phi + B_psi) * Z could exceed INT32_MAX um, B = axis_bound: then |x|, |y| after Eq. 19
// (<= |X_s| + |Y_s|) could saturate. Compared exactly as B <= floor(INT32_MAX 2^24 / Z).
inline uint8_t check_config(const PipelineConfig& c, uint8_t* first_bad) {
  *first_bad = 0;
  if (c.z_um <= 0) return kCheckBadHeight;
  if (c.sat_code < 1 || c.sat_code > kAdcMax) return kCheckBadSatCode;
  if (c.expected_count > kMaxConversionsPerChannel) return kCheckBadCount;
  const int64_t limit = (static_cast<int64_t>(fx::kInt32Max) << kCoeffFracBits) / c.z_um;
  for (uint8_t k = 0; k < kCarriers; ++k) {
    if (axis_bound_q24(c.cal[k].phi) + axis_bound_q24(c.cal[k].psi) > limit) {
      *first_bad = k;
      return kCheckOutputOverflow;
    }
  }
  return kCheckOk;
}

// ---------------------------------------------------------------------------------------------
// Oversampling
// ---------------------------------------------------------------------------------------------
struct FrameAccumulator {
  uint16_t sum[kChannels];
  uint8_t count[kChannels];
  uint16_t max_code[kChannels];

  FrameAccumulator() { reset(); }
  void reset() {
    for (uint8_t c = 0; c < kChannels; ++c) {
      sum[c] = 0;
      count[c] = 0;
      max_code[c] = 0;
    }
  }
  // One conversion. Channels >= kChannels are ignored; conversions beyond
  // kMaxConversionsPerChannel are counted (saturating at 255) but not summed, so the sum never
  // wraps and the count mismatch flags the frame.
  void add(uint8_t channel, uint16_t code) {
    if (channel >= kChannels) return;
    const uint16_t c = code > kAdcMax ? kAdcMax : code;
    if (code > max_code[channel]) max_code[channel] = code;
    if (count[channel] < kMaxConversionsPerChannel) {
      sum[channel] = static_cast<uint16_t>(static_cast<uint32_t>(sum[channel]) + c);  // <= 65472
    }
    if (count[channel] < 255) count[channel] = static_cast<uint8_t>(count[channel] + 1);
  }
};

// ---------------------------------------------------------------------------------------------
// Arithmetic kernels
// ---------------------------------------------------------------------------------------------

// round_half_away(num * 2^29 / den), Q2.29, for |num| <= den < 2^20; 0 when den == 0.
inline int32_t ratio_q29_generic(int32_t num, uint32_t den) {
  if (den == 0) return 0;
  const uint32_t mag =
      num < 0 ? static_cast<uint32_t>(-static_cast<int64_t>(num)) : static_cast<uint32_t>(num);
  const uint64_t n2 = static_cast<uint64_t>(mag) << (kRatioFracBits + 1);  // 2 |n| 2^29
  const uint64_t q = (n2 + den) / (static_cast<uint64_t>(den) * 2u);       // <= 2^29
  const int32_t r = static_cast<int32_t>(q);
  return num < 0 ? -r : r;
}
#if defined(__AVR__)
// AVR: the same quotient without the 64-bit library division (__udivdi3, ~1,500 cycles). The
// dividend 2 |n| 2^29 + den is |n| 2^30 | den (den < 2^30: no carry), the divisor D = 2 den.
// |n| <= den < D, so its high part |n| gives quotient 0 and remainder |n|; a restoring long
// division then brings down den's 30 bits one by one, the quotient bits entering the low end of
// the same word as den's bits leave it: exactly floor(dividend / D), the generic path's q. In
// assembly: the remainder stays below D < 2^21, so 2r + 1 and the compare need 3 bytes (about
// 12 to 15 cycles a step unrolled; the C form of the same loop took 1,124 cycles a ratio). Inputs
// outside |n| <= den < 2^20 take the generic path. Checked against ratio_q29_generic by
// tests/avr/fixed_avr_check.cpp in simavr.
// Out of line, so that the fast path below needs no stack frame for the 64-bit division.
__attribute__((noinline)) inline int32_t ratio_q29_fallback(int32_t num, uint32_t den) {
  return ratio_q29_generic(num, den);
}
inline int32_t ratio_q29(int32_t num, uint32_t den) {
  const bool negative = num < 0;
  const uint32_t mag = negative ? 0u - static_cast<uint32_t>(num) : static_cast<uint32_t>(num);
  if (den == 0 || den >= (UINT32_C(1) << 20) || mag > den) return ratio_q29_fallback(num, den);
  const uint32_t d2 = den * 2u;
  uint32_t rem = mag;    // bytes A..C used (< 2^22 at every step)
  uint32_t w = d2 + d2;  // den's bit 29 at bit 31 (den << 2: a shift loop in avr-gcc)
  // The 30 steps unrolled (no loop counter): 12 cycles a step when the remainder stays below
  // D, 15 when D is subtracted.
  __asm__(
      ".rept %[n]\n\t"
      "lsl %A[w]\n\trol %B[w]\n\trol %C[w]\n\trol %D[w]\n\t"  // w <<= 1, its top bit
      "rol %A[r]\n\trol %B[r]\n\trol %C[r]\n\t"               // into rem << 1
      "cp %A[r], %A[d]\n\tcpc %B[r], %B[d]\n\tcpc %C[r], %C[d]\n\t"
      "brlo 1f\n\t"
      "sub %A[r], %A[d]\n\tsbc %B[r], %B[d]\n\tsbc %C[r], %C[d]\n\t"
      "inc %A[w]\n\t"  // quotient bit 1 (bit 0 is 0 after the shift)
      "1:\n\t"
      ".endr"
      : [w] "+r"(w), [r] "+r"(rem)
      : [d] "r"(d2), [n] "n"(kRatioFracBits + 1));
  const int32_t r = static_cast<int32_t>(w);  // den's bits are all out: w = q <= 2^29
  return negative ? -r : r;
}
#else
inline int32_t ratio_q29(int32_t num, uint32_t den) {
  return ratio_q29_generic(num, den);
}
#endif

// S^2 in Q2.29, round half up; S in [-2^29, 2^29] gives [0, 2^29].
inline int32_t square_q29_generic(int32_t s) {
  return static_cast<int32_t>(fx::shr_round(fx::mul32x32(s, s), kRatioFracBits));
}

// Eq. 1 for one axis: r in Q.29 (int64, |r| < 5 2^36), from S_phi, S_psi in Q2.29 and their
// squares (square_q29; computed once per carrier, shared by both axes).
inline int64_t eq1_q29_generic(const AxisCoeffs& a, int32_t s_phi, int32_t s_psi, int32_t s_phi2,
                               int32_t s_psi2) {
  const int64_t acc = fx::mul32x32(a.a1, s_phi2) + fx::mul32x32(a.a2, s_phi) +
                      fx::mul32x32(a.a3, s_psi2) + fx::mul32x32(a.a4, s_psi) +
                      fx::mul32x32(a.b, kRatioOne);  // Q.53, |acc| <= 5 2^60
  return fx::shr_round(acc, kCoeffFracBits);
}

// Offset in um from -offset/Z = r: round_half_up(-r * Z / 2^29); *overflow set on saturation.
inline int32_t offset_um_generic(int64_t r_q29, int32_t z_um, bool* overflow) {
  const int64_t v = fx::mul64x32_shr_round(-r_q29, z_um, kRatioFracBits);
  const int32_t s = fx::sat32(v);
  if (s != v) *overflow = true;
  return s;
}

#if defined(__AVR__) && defined(__AVR_HAVE_MUL__)
#define HC_FW_AVR_ALWAYS_INLINE inline __attribute__((always_inline))
// floor((m u + bias) / 2^S), S = 29 or 30, for unsigned m of N bytes (its higher bytes not
// read), u and bias of four; the product in the word pair, row by row (each row m_i u built in a
// scratch word by MOVW and three adds, then added once), no sign correction. Requires the result to
// fit uint32.
template <uint8_t N, uint8_t S>
HC_FW_AVR_ALWAYS_INLINE uint32_t umul_shr(uint32_t m, uint32_t u, uint32_t bias) {
  uint32_t l = bias;
  uint32_t h;
  uint32_t t;
  uint8_t z;
  static_assert(N >= 1 && N <= 4, "umul_shr: 1..4 bytes");
  static_assert(S == 29 || S == 30, "umul_shr: a shift of 29 or 30");
  // clang-format off
#define HC_FW_UMUL_HEAD "clr %[z]\n\tclr %A[h]\n\tclr %B[h]\n\tmovw %C[h], %A[h]\n\t"
#define HC_FW_UMUL_TAIL \
  "clr r1\n\t" \
  ".rept %[sh]\n\tlsl %D[l]\n\trol %A[h]\n\trol %B[h]\n\trol %C[h]\n\trol %D[h]\n\t.endr"
#define HC_FW_UMUL_OPS \
  : [l] "+&r"(l), [h] "=&r"(h), [t] "=&r"(t), [z] "=&r"(z) : [m] "r"(m), [u] "r"(u), [sh] "n"(32 - S) : "r0"
  if (N == 1) {
    __asm__(HC_FW_UMUL_HEAD
      // row 0: m_0 u, then into bytes 0..4
      "mul %A[m], %A[u]\n\tmovw %A[t], r0\n\tmul %A[m], %C[u]\n\tmovw %C[t], r0\n\tmul %A[m], %B[u]\n\tadd %B[t], r0\n\tadc %C[t], r1\n\tadc %D[t], %[z]\n\tmul %A[m], %D[u]\n\tadd %D[t], r0\n\tadc r1, %[z]\n\t"
      "add %A[l], %A[t]\n\tadc %B[l], %B[t]\n\tadc %C[l], %C[t]\n\tadc %D[l], %D[t]\n\tadc %A[h], r1\n\t"
      HC_FW_UMUL_TAIL HC_FW_UMUL_OPS);
  } else if (N == 2) {
    __asm__(HC_FW_UMUL_HEAD
      // row 0: m_0 u, then into bytes 0..5
      "mul %A[m], %A[u]\n\tmovw %A[t], r0\n\tmul %A[m], %C[u]\n\tmovw %C[t], r0\n\tmul %A[m], %B[u]\n\tadd %B[t], r0\n\tadc %C[t], r1\n\tadc %D[t], %[z]\n\tmul %A[m], %D[u]\n\tadd %D[t], r0\n\tadc r1, %[z]\n\t"
      "add %A[l], %A[t]\n\tadc %B[l], %B[t]\n\tadc %C[l], %C[t]\n\tadc %D[l], %D[t]\n\tadc %A[h], r1\n\tadc %B[h], %[z]\n\t"
      // row 1: m_1 u, then into bytes 1..5
      "mul %B[m], %A[u]\n\tmovw %A[t], r0\n\tmul %B[m], %C[u]\n\tmovw %C[t], r0\n\tmul %B[m], %B[u]\n\tadd %B[t], r0\n\tadc %C[t], r1\n\tadc %D[t], %[z]\n\tmul %B[m], %D[u]\n\tadd %D[t], r0\n\tadc r1, %[z]\n\t"
      "add %B[l], %A[t]\n\tadc %C[l], %B[t]\n\tadc %D[l], %C[t]\n\tadc %A[h], %D[t]\n\tadc %B[h], r1\n\t"
      HC_FW_UMUL_TAIL HC_FW_UMUL_OPS);
  } else if (N == 3) {
    __asm__(HC_FW_UMUL_HEAD
      // row 0: m_0 u, then into bytes 0..6
      "mul %A[m], %A[u]\n\tmovw %A[t], r0\n\tmul %A[m], %C[u]\n\tmovw %C[t], r0\n\tmul %A[m], %B[u]\n\tadd %B[t], r0\n\tadc %C[t], r1\n\tadc %D[t], %[z]\n\tmul %A[m], %D[u]\n\tadd %D[t], r0\n\tadc r1, %[z]\n\t"
      "add %A[l], %A[t]\n\tadc %B[l], %B[t]\n\tadc %C[l], %C[t]\n\tadc %D[l], %D[t]\n\tadc %A[h], r1\n\tadc %B[h], %[z]\n\tadc %C[h], %[z]\n\t"
      // row 1: m_1 u, then into bytes 1..6
      "mul %B[m], %A[u]\n\tmovw %A[t], r0\n\tmul %B[m], %C[u]\n\tmovw %C[t], r0\n\tmul %B[m], %B[u]\n\tadd %B[t], r0\n\tadc %C[t], r1\n\tadc %D[t], %[z]\n\tmul %B[m], %D[u]\n\tadd %D[t], r0\n\tadc r1, %[z]\n\t"
      "add %B[l], %A[t]\n\tadc %C[l], %B[t]\n\tadc %D[l], %C[t]\n\tadc %A[h], %D[t]\n\tadc %B[h], r1\n\tadc %C[h], %[z]\n\t"
      // row 2: m_2 u, then into bytes 2..6
      "mul %C[m], %A[u]\n\tmovw %A[t], r0\n\tmul %C[m], %C[u]\n\tmovw %C[t], r0\n\tmul %C[m], %B[u]\n\tadd %B[t], r0\n\tadc %C[t], r1\n\tadc %D[t], %[z]\n\tmul %C[m], %D[u]\n\tadd %D[t], r0\n\tadc r1, %[z]\n\t"
      "add %C[l], %A[t]\n\tadc %D[l], %B[t]\n\tadc %A[h], %C[t]\n\tadc %B[h], %D[t]\n\tadc %C[h], r1\n\t"
      HC_FW_UMUL_TAIL HC_FW_UMUL_OPS);
  } else {
    __asm__(HC_FW_UMUL_HEAD
      // row 0: m_0 u, then into bytes 0..7
      "mul %A[m], %A[u]\n\tmovw %A[t], r0\n\tmul %A[m], %C[u]\n\tmovw %C[t], r0\n\tmul %A[m], %B[u]\n\tadd %B[t], r0\n\tadc %C[t], r1\n\tadc %D[t], %[z]\n\tmul %A[m], %D[u]\n\tadd %D[t], r0\n\tadc r1, %[z]\n\t"
      "add %A[l], %A[t]\n\tadc %B[l], %B[t]\n\tadc %C[l], %C[t]\n\tadc %D[l], %D[t]\n\tadc %A[h], r1\n\tadc %B[h], %[z]\n\tadc %C[h], %[z]\n\tadc %D[h], %[z]\n\t"
      // row 1: m_1 u, then into bytes 1..7
      "mul %B[m], %A[u]\n\tmovw %A[t], r0\n\tmul %B[m], %C[u]\n\tmovw %C[t], r0\n\tmul %B[m], %B[u]\n\tadd %B[t], r0\n\tadc %C[t], r1\n\tadc %D[t], %[z]\n\tmul %B[m], %D[u]\n\tadd %D[t], r0\n\tadc r1, %[z]\n\t"
      "add %B[l], %A[t]\n\tadc %C[l], %B[t]\n\tadc %D[l], %C[t]\n\tadc %A[h], %D[t]\n\tadc %B[h], r1\n\tadc %C[h], %[z]\n\tadc %D[h], %[z]\n\t"
      // row 2: m_2 u, then into bytes 2..7
      "mul %C[m], %A[u]\n\tmovw %A[t], r0\n\tmul %C[m], %C[u]\n\tmovw %C[t], r0\n\tmul %C[m], %B[u]\n\tadd %B[t], r0\n\tadc %C[t], r1\n\tadc %D[t], %[z]\n\tmul %C[m], %D[u]\n\tadd %D[t], r0\n\tadc r1, %[z]\n\t"
      "add %C[l], %A[t]\n\tadc %D[l], %B[t]\n\tadc %A[h], %C[t]\n\tadc %B[h], %D[t]\n\tadc %C[h], r1\n\tadc %D[h], %[z]\n\t"
      // row 3: m_3 u, then into bytes 3..7
      "mul %D[m], %A[u]\n\tmovw %A[t], r0\n\tmul %D[m], %C[u]\n\tmovw %C[t], r0\n\tmul %D[m], %B[u]\n\tadd %B[t], r0\n\tadc %C[t], r1\n\tadc %D[t], %[z]\n\tmul %D[m], %D[u]\n\tadd %D[t], r0\n\tadc r1, %[z]\n\t"
      "add %D[l], %A[t]\n\tadc %A[h], %B[t]\n\tadc %B[h], %C[t]\n\tadc %C[h], %D[t]\n\tadc %D[h], r1\n\t"
      HC_FW_UMUL_TAIL HC_FW_UMUL_OPS);
  }
#undef HC_FW_UMUL_HEAD
#undef HC_FW_UMUL_TAIL
#undef HC_FW_UMUL_OPS
  // clang-format on
  return h;  // bits S..S+31 of l + 2^32 h
}
// AVR: the same integers from the word-pair kernels of dsp/fixed.hpp (fx::avr): the products
// and their sums stay in two uint32 words, and the rounding shifts are byte moves plus two or
// three bit shifts (no int64 library call). Checked against the *_generic twins by
// tests/avr/fixed_avr_check.cpp in simavr.
// S^2 = |S|^2: the unsigned product of the magnitude (|INT32_MIN| = 2^31 fits uint32), rounded
// by its bias 2^28; the low 32 bits of the shift, as the generic cast keeps them.
HC_FW_AVR_ALWAYS_INLINE int32_t square_q29(int32_t s) {
  const uint32_t m = s < 0 ? 0u - static_cast<uint32_t>(s) : static_cast<uint32_t>(s);
  return static_cast<int32_t>(umul_shr<4, 29>(m, m, UINT32_C(1) << 28));
}

// The sum starts at b 2^29 + 2^23 (the rounding constant of the shift by 24): b 2^29 has b's
// bits 0..2 at bits 29..31 and b >> 3 (floor) in the high word; the four products are added
// modulo 2^64 like the generic sum (which cannot overflow). r = bytes 3..7, sign-extended.
HC_FW_AVR_ALWAYS_INLINE int64_t eq1_q29(const AxisCoeffs& a, int32_t s_phi, int32_t s_psi,
                                        int32_t s_phi2, int32_t s_psi2) {
  union {
    uint32_t w;
    uint8_t b[4];
  } init;
  init.b[0] = 0;
  init.b[1] = 0;
  init.b[2] = 0x80u;  // 2^23
  init.b[3] = static_cast<uint8_t>(static_cast<uint8_t>(a.b) << 5);
  uint32_t lo = init.w;
  uint32_t hi = static_cast<uint32_t>(a.b >> 3);
  fx::avr::mac_words(a.a1, s_phi2, &lo, &hi);
  fx::avr::mac_words(a.a2, s_phi, &lo, &hi);
  fx::avr::mac_words(a.a3, s_psi2, &lo, &hi);
  fx::avr::mac_words(a.a4, s_psi, &lo, &hi);
  union {
    int64_t v;
    uint32_t w[2];
  } r;
  r.w[0] = (lo >> 24) | (hi << 8);
  r.w[1] = static_cast<uint32_t>(static_cast<int32_t>(hi) >> 24);
  return r.v;
}

// For |r| < 2^39 and Z > 0 (anything else: the generic path). With m the magnitude and the
// product P = |r| Z < 2^70 (unsigned, 9 bytes): -r >= 0 gives v = floor((P + 2^28) / 2^29);
// -r < 0 gives v = floor((2^28 - P) / 2^29) = -floor((P + 2^28 - 1) / 2^29). The magnitude's
// shift by 29 is three bit shifts of bytes 3..8 (the bits above 68 collected in a tenth byte),
// so v fits int32 exactly when those high bytes are 0 and the low word is <= 2^31 - 1 (or 2^31
// for a negative v).
// Out of line: inlined, its int64 library calls gave the fast path a stack frame.
__attribute__((noinline)) inline int32_t offset_um_fallback(int64_t r_q29, int32_t z_um,
                                                            bool* overflow) {
  return offset_um_generic(r_q29, z_um, overflow);
}
inline int32_t offset_um(int64_t r_q29, int32_t z_um, bool* overflow) {
  union {
    int64_t v;
    uint32_t w[2];
    uint8_t b[8];
  } u;
  u.v = r_q29;
  const uint8_t sign = (u.b[4] & 0x80u) ? 0xFFu : 0x00u;
  if (z_um <= 0 || u.b[5] != sign || u.b[6] != sign || u.b[7] != sign) {
    return offset_um_fallback(r_q29, z_um, overflow);
  }
  uint32_t ml = u.w[0];  // |r| = mh 2^32 + ml, mh <= 0x80
  uint8_t mh = u.b[4];
  const bool r_negative = sign != 0;  // then -r > 0
  if (r_negative) {
    ml = 0u - ml;
    mh = static_cast<uint8_t>(~mh + (ml == 0 ? 1u : 0u));
  }
  uint32_t lo;
  uint32_t hi;
  fx::avr::umul_words(ml, static_cast<uint32_t>(z_um), &lo, &hi);
  const uint32_t bias = r_negative ? UINT32_C(0x10000000) : UINT32_C(0x0FFFFFFF);
  uint8_t p8;  // byte 8 of P, then bits 61..68 of m
  uint8_t e;   // bits 69..71 of m
  uint8_t z;
  __asm__(
      "clr %[z]\n\t"
      "clr %[p]\n\t"
      "clr %[e]\n\t"
      // P += mh Z 2^32
      "mul %[m], %A[c]\n\tadd %A[h], r0\n\tadc %B[h], r1\n\tadc %C[h], %[z]\n\t"
      "adc %D[h], %[z]\n\tadc %[p], %[z]\n\t"
      "mul %[m], %B[c]\n\tadd %B[h], r0\n\tadc %C[h], r1\n\tadc %D[h], %[z]\n\t"
      "adc %[p], %[z]\n\t"
      "mul %[m], %C[c]\n\tadd %C[h], r0\n\tadc %D[h], r1\n\tadc %[p], %[z]\n\t"
      "mul %[m], %D[c]\n\tadd %D[h], r0\n\tadc %[p], r1\n\t"
      "clr r1\n\t"
      // + the rounding bias
      "add %A[l], %A[s]\n\tadc %B[l], %B[s]\n\tadc %C[l], %C[s]\n\tadc %D[l], %D[s]\n\t"
      "adc %A[h], %[z]\n\tadc %B[h], %[z]\n\tadc %C[h], %[z]\n\tadc %D[h], %[z]\n\t"
      "adc %[p], %[z]\n\t"
      // >> 29: bytes 3..8 (and e) shifted left by 3, m = e:p:hi
      ".rept 3\n\t"
      "lsl %D[l]\n\trol %A[h]\n\trol %B[h]\n\trol %C[h]\n\trol %D[h]\n\trol %[p]\n\t"
      "rol %[e]\n\t"
      ".endr"
      : [l] "+&r"(lo), [h] "+&r"(hi), [p] "=&r"(p8), [e] "=&r"(e), [z] "=&r"(z)
      : [m] "r"(mh), [c] "r"(z_um), [s] "r"(bias)
      : "r0");
  const bool big = (p8 | e) != 0;  // m >= 2^32
  if (r_negative) {
    if (big || (hi & UINT32_C(0x80000000)) != 0) {
      *overflow = true;
      return fx::kInt32Max;
    }
    return static_cast<int32_t>(hi);
  }
  if (big || hi > UINT32_C(0x80000000)) {
    *overflow = true;
    return fx::kInt32Min;
  }
  return static_cast<int32_t>(0u - hi);
}
#else
inline int32_t square_q29(int32_t s) {
  return square_q29_generic(s);
}
inline int64_t eq1_q29(const AxisCoeffs& a, int32_t s_phi, int32_t s_psi, int32_t s_phi2,
                       int32_t s_psi2) {
  return eq1_q29_generic(a, s_phi, s_psi, s_phi2, s_psi2);
}
inline int32_t offset_um(int64_t r_q29, int32_t z_um, bool* overflow) {
  return offset_um_generic(r_q29, z_um, overflow);
}
#endif

inline int64_t eq1_q29(const AxisCoeffs& a, int32_t s_phi, int32_t s_psi) {
  return eq1_q29(a, s_phi, s_psi, square_q29(s_phi), square_q29(s_psi));
}

// sin(2 pi t) in Q2.30 for t = turns / 2^32. Quadrant folding, then the odd Taylor polynomial of
// sin(pi/2 u), u in [0, 1] (Q30), degree 13: coefficients round((-1)^k (pi/2)^(2k+1) /
// (2k+1)! 2^30); truncation error (pi/2)^15/15! = 6.7e-10. Horner in int64, every step
// round-half-up by 2^30: |p| <= 2^31, u^2 <= 2^30, products < 2^61. Result clamped to
// [-2^30, 2^30].
inline int32_t sin_q30_generic(uint32_t turns) {
  const uint32_t quadrant = turns >> 30;
  uint32_t frac = turns & UINT32_C(0x3FFFFFFF);
  if (quadrant & 1u) frac = UINT32_C(0x40000000) - frac;  // sin(pi - x) = sin(x)
  // Every operand fits int32 (u, u2 <= 2^30, |p| < 2^31 at every step), so the products are
  // 32 x 32 -> 64 (fx::mul32x32), the cheap multiply on the AVR.
  const int32_t u = static_cast<int32_t>(frac);
  const int32_t u2 = static_cast<int32_t>(fx::shr_round(fx::mul32x32(u, u), 30));
  int32_t p = INT32_C(61);
  p = INT32_C(-3864) + static_cast<int32_t>(fx::shr_round(fx::mul32x32(p, u2), 30));
  p = INT32_C(172272) + static_cast<int32_t>(fx::shr_round(fx::mul32x32(p, u2), 30));
  p = INT32_C(-5026995) + static_cast<int32_t>(fx::shr_round(fx::mul32x32(p, u2), 30));
  p = INT32_C(85569306) + static_cast<int32_t>(fx::shr_round(fx::mul32x32(p, u2), 30));
  p = INT32_C(-693598668) + static_cast<int32_t>(fx::shr_round(fx::mul32x32(p, u2), 30));
  p = INT32_C(1686629713) + static_cast<int32_t>(fx::shr_round(fx::mul32x32(p, u2), 30));
  p = static_cast<int32_t>(fx::shr_round(fx::mul32x32(p, u), 30));
  if (p > kTrigOne) p = kTrigOne;
  if (p < 0) p = 0;
  const int32_t s = static_cast<int32_t>(p);
  return (quadrant & 2u) ? -s : s;
}

// sin_q30_generic's Horner steps on magnitudes, the form the AVR kernel computes (below): every
// step's sign is fixed by its constant, so each step is an unsigned product and a rounding bias,
// floor((M u2 + bias) / 2^30), bias 2^29 after a positive p and 2^29 - 1 after a negative one.
// Equal to sin_q30_generic for every one of the 2^32 inputs (checked once exhaustively;
// FramePipelineTest.MagnitudeHornerEqualsSignedHorner on a dense sample).
inline uint32_t sin_q30_step(uint32_t m, uint32_t u, uint32_t bias) {
  return static_cast<uint32_t>((static_cast<uint64_t>(m) * u + bias) >> 30);
}
inline int32_t sin_q30_magnitudes(uint32_t turns) {
  const uint32_t quadrant = turns >> 30;
  uint32_t frac = turns & UINT32_C(0x3FFFFFFF);
  if (quadrant & 1u) frac = UINT32_C(0x40000000) - frac;
  const uint32_t up = UINT32_C(1) << 29;
  const uint32_t un = up - 1u;
  const uint32_t u2 = sin_q30_step(frac, frac, up);
  uint32_t m = UINT32_C(3864) - sin_q30_step(61u, u2, up);
  m = UINT32_C(172272) - sin_q30_step(m, u2, un);
  m = UINT32_C(5026995) - sin_q30_step(m, u2, up);
  m = UINT32_C(85569306) - sin_q30_step(m, u2, un);
  m = UINT32_C(693598668) - sin_q30_step(m, u2, up);
  m = UINT32_C(1686629713) - sin_q30_step(m, u2, un);
  uint32_t p = sin_q30_step(m, frac, up);
  if (p > static_cast<uint32_t>(kTrigOne)) p = static_cast<uint32_t>(kTrigOne);
  const int32_t v = static_cast<int32_t>(p);
  return (quadrant & 2u) ? -v : v;
}

#if defined(__AVR__) && defined(__AVR_HAVE_MUL__)
// AVR: sin_q30_magnitudes with the products by umul_shr. The magnitudes fit 1, 2, 3, 3, 4, 4
// and 4 bytes (61, 3864, 172272, 5026995, then < 2^31), so the early steps take 4, 8 and 12
// byte products instead of 16, and no step needs a sign correction. Checked against
// sin_q30_generic in simavr by tests/avr/fixed_avr_check.cpp (edges and random turns).
inline int32_t sin_q30(uint32_t turns) {
  // The quadrant's bits tested in the top byte (avr-gcc shifts by 30 or 6 in a loop).
  const uint8_t top = static_cast<uint8_t>(turns >> 24);
  uint32_t frac = turns & UINT32_C(0x3FFFFFFF);
  if (top & 0x40u) frac = UINT32_C(0x40000000) - frac;
  const uint32_t up = UINT32_C(1) << 29;  // bias after a positive p
  const uint32_t un = up - 1u;            // after a negative one
  const uint32_t u2 = umul_shr<4, 30>(frac, frac, up);
  uint32_t m = UINT32_C(3864) - umul_shr<1, 30>(61u, u2, up);  // p < 0
  m = UINT32_C(172272) - umul_shr<2, 30>(m, u2, un);           // p > 0
  m = UINT32_C(5026995) - umul_shr<3, 30>(m, u2, up);          // p < 0
  m = UINT32_C(85569306) - umul_shr<3, 30>(m, u2, un);         // p > 0
  m = UINT32_C(693598668) - umul_shr<4, 30>(m, u2, up);        // p < 0
  m = UINT32_C(1686629713) - umul_shr<4, 30>(m, u2, un);       // p > 0
  uint32_t p = umul_shr<4, 30>(m, frac, up);
  if (p > static_cast<uint32_t>(kTrigOne)) p = static_cast<uint32_t>(kTrigOne);
  const int32_t v = static_cast<int32_t>(p);
  return (top & 0x80u) ? -v : v;
}
#else
inline int32_t sin_q30(uint32_t turns) {
  return sin_q30_generic(turns);
}
#endif

inline int32_t cos_q30(uint32_t turns) {
  return sin_q30(turns + UINT32_C(0x40000000));
}

// The heading's cosine and sine, Q2.30: computed once per frame, shared by the carriers. The
// rows of R(psi) follow in memory for the AVR's dot products: (c, -s) gives x, (s, c) gives y.
struct HeadingTrig {
  int32_t c, ns, s, c2;  // cos, -sin, sin, cos
  void set(int32_t cos_value, int32_t sin_value) {
    c = cos_value;
    ns = -sin_value;  // |sin| <= 2^30: exact
    s = sin_value;
    c2 = cos_value;
  }
};
inline HeadingTrig heading_trig(uint32_t heading_turns) {
  HeadingTrig t;
  t.set(cos_q30(heading_turns), sin_q30(heading_turns));
  return t;
}

// Eq. 19: (x, y) = R(psi) (x_s, y_s), Q30 trig, um in and out, round half up, saturated.
inline void rotate_um_generic(int32_t xs, int32_t ys, const HeadingTrig& t, int32_t* x, int32_t* y,
                              bool* overflow) {
  const int32_t c = t.c;
  const int32_t s = t.s;
  const int64_t xr = fx::shr_round(fx::mul32x32(c, xs) - fx::mul32x32(s, ys), kTrigFracBits);
  const int64_t yr = fx::shr_round(fx::mul32x32(s, xs) + fx::mul32x32(c, ys), kTrigFracBits);
  *x = fx::sat32(xr);
  *y = fx::sat32(yr);
  if (*x != xr || *y != yr) *overflow = true;
}

#if defined(__AVR__) && defined(__AVR_HAVE_MUL__)
// AVR: each row's two products summed from 2^29 (the rounding constant of the shift by 30) by
// one dot-product kernel over the row in memory, (c, -s) or (s, c), and (X_s, Y_s): t = sum +
// 2^29 (|sum| <= 2^62: exact). t >> 30 fits int32 exactly when t's bits 61..63 (the top three
// of its byte 7) are equal; otherwise it saturates toward t's sign and *overflow is set.
inline int32_t rotate_row_q30(const int32_t* row, const int32_t* v, bool* overflow) {
  uint32_t lo = UINT32_C(1) << 29;
  uint32_t hi = 0;
  fx::avr::mac_words_n(row, v, 2, &lo, &hi);
  uint8_t top = static_cast<uint8_t>(hi >> 24);
  __asm__(".rept 2\n\tlsl %D[l]\n\trol %A[h]\n\trol %B[h]\n\trol %C[h]\n\trol %D[h]\n\t.endr"
          : [l] "+r"(lo), [h] "+r"(hi));
  const uint8_t t3 = static_cast<uint8_t>(top & 0xE0u);
  if (t3 == 0 || t3 == 0xE0u) return static_cast<int32_t>(hi);
  *overflow = true;
  return (top & 0x80u) ? fx::kInt32Min : fx::kInt32Max;
}
inline void rotate_um(int32_t xs, int32_t ys, const HeadingTrig& t, int32_t* x, int32_t* y,
                      bool* overflow) {
  const int32_t v[2] = {xs, ys};
  *x = rotate_row_q30(&t.c, v, overflow);
  *y = rotate_row_q30(&t.s, v, overflow);
}
#else
inline void rotate_um(int32_t xs, int32_t ys, const HeadingTrig& t, int32_t* x, int32_t* y,
                      bool* overflow) {
  rotate_um_generic(xs, ys, t, x, y, overflow);
}
#endif

inline void rotate_um(int32_t xs, int32_t ys, uint32_t heading_turns, int32_t* x, int32_t* y,
                      bool* overflow) {
  rotate_um(xs, ys, heading_trig(heading_turns), x, y, overflow);
}

// ---------------------------------------------------------------------------------------------
// The pipeline
// ---------------------------------------------------------------------------------------------
struct CarrierOutput {
  int32_t s_phi_q29;  // Q2.29
  int32_t s_psi_q29;  // Q2.29
  int64_t r_phi_q29;  // Eq. 1, -X/Z, Q.29
  int64_t r_psi_q29;  // Eq. 1, -Y/Z, Q.29
  int32_t xs_um;      // sensor frame X, um
  int32_t ys_um;      // sensor frame Y, um
  int32_t x_um;       // after Eq. 19, um
  int32_t y_um;       // after Eq. 19, um
  uint8_t flags;      // kFlag* bitmask
};

struct FrameOutput {
  CarrierOutput carrier[kCarriers];
};

// One carrier of one frame.
inline void process_carrier(const PipelineConfig& cfg, const FrameAccumulator& acc, uint8_t carrier,
                            bool locked, const HeadingTrig& heading, CarrierOutput& out) {
  const uint8_t base = static_cast<uint8_t>(kPhotodiodes * carrier);
  const uint32_t sl = acc.sum[base + kPhL];
  const uint32_t sr = acc.sum[base + kPhR];
  const uint32_t sm = acc.sum[base + kPhM];
  uint8_t flags = 0;
  for (uint8_t p = 0; p < kPhotodiodes; ++p) {
    const uint8_t ch = static_cast<uint8_t>(base + p);
    if (acc.max_code[ch] >= cfg.sat_code) flags |= kFlagSaturated;
    if (cfg.expected_count != 0 && acc.count[ch] != cfg.expected_count) flags |= kFlagBadCount;
  }
  if (!locked) flags |= kFlagUnlocked;
  const uint32_t d_phi = sr + sl;            // < 2^17
  const uint32_t d_psi = 2u * sm + sl + sr;  // < 2^18
  const int32_t n_phi = static_cast<int32_t>(sr) - static_cast<int32_t>(sl);
  const int32_t n_psi = static_cast<int32_t>(2u * sm) - static_cast<int32_t>(sl + sr);
  if (d_phi == 0 || d_psi == 0) flags |= kFlagZeroSum;
  const uint32_t min_sum = cfg.min_sum;
  if (d_phi < min_sum || d_psi < 2u * min_sum) flags |= kFlagWeak;
  out.s_phi_q29 = ratio_q29(n_phi, d_phi);
  out.s_psi_q29 = ratio_q29(n_psi, d_psi);
  const CarrierCalibration& cal = cfg.cal[carrier];
  const int32_t s_phi2 = square_q29(out.s_phi_q29);
  const int32_t s_psi2 = square_q29(out.s_psi_q29);
  bool overflow = false;
  // The two axes in one loop: on the AVR one inlined copy of Eq. 1 and of the offset.
  for (uint8_t k = 0; k < 2; ++k) {
    const int64_t r =
        eq1_q29(k == 0 ? cal.phi : cal.psi, out.s_phi_q29, out.s_psi_q29, s_phi2, s_psi2);
    const int32_t offset = offset_um(r, cfg.z_um, &overflow);
    if (k == 0) {
      out.r_phi_q29 = r;
      out.xs_um = offset;
    } else {
      out.r_psi_q29 = r;
      out.ys_um = offset;
    }
  }
  rotate_um(out.xs_um, out.ys_um, heading, &out.x_um, &out.y_um, &overflow);
  if (overflow) flags |= kFlagOverflow;
  out.flags = flags;
}

// The whole frame: locked[k] is carrier k's PLL lock flag, heading_turns the externally supplied
// heading (Q0.32 turns).
inline void process_frame(const PipelineConfig& cfg, const FrameAccumulator& acc,
                          const bool* locked, uint32_t heading_turns, FrameOutput& out) {
  const HeadingTrig trig = heading_trig(heading_turns);  // once per frame: 2 x 1.5k AVR cycles
  for (uint8_t k = 0; k < kCarriers; ++k) {
    process_carrier(cfg, acc, k, locked[k], trig, out.carrier[k]);
  }
}

}  // namespace fw
}  // namespace hc

#endif  // HC_FIRMWARE_CORE_FRAME_PIPELINE_HPP
