// Fixed-point primitives shared by every bit-exact block (host and AVR).
//
// Arithmetic contract
// -------------------
// * Qm.n names a two's-complement integer with n fractional bits: value = raw / 2^n.
//   q15_t = Q0.15 in int16_t, q31_t = Q0.31 in int32_t; other formats say their n explicitly.
// * Products are always formed in the next wider type (int32 -> int64) before any shift, so no
//   expression relies on the width of `int` (16 bits on AVR) and no signed overflow can occur.
// * Right shifts are named for their rounding: `shr_floor` rounds toward minus infinity,
//   `shr_round` rounds half up (toward +inf), both for negative operands too (C++20 defines >> of
//   a negative value as floor; g++/clang++/avr-g++ document the same; other compilers get a
//   portable formula).
// * Saturation is explicit: `sat32`/`sat16` clamp a wide value into range, never wrap.
// * On the AVR, mul32x32 is inline assembly (hardware MUL) instead of the library call; it
//   returns the same integer as the generic expression (mul32x32_generic) for every operand;
//   mul64x32_shr_round splits x with a signed low word so both partial products are mul32x32.
// * No floating point, no libm: everything here is bit-exact on g++, clang++ and avr-g++ 5.4
//   (gnu++11, no C++ standard library), at any optimisation level.
#ifndef HC_DSP_FIXED_HPP
#define HC_DSP_FIXED_HPP

#include <stdint.h>

namespace hc {
namespace fx {

typedef int16_t q15_t;
typedef int32_t q31_t;

static const int32_t kInt32Max = 2147483647;
static const int32_t kInt32Min = -2147483647 - 1;
static const int16_t kInt16Max = 32767;
static const int16_t kInt16Min = -32768;

// Clamp a 64-bit value to int32 range.
inline int32_t sat32(int64_t x) {
  return x > kInt32Max ? kInt32Max : (x < kInt32Min ? kInt32Min : static_cast<int32_t>(x));
}

// Clamp a 32-bit value to int16 range.
inline int16_t sat16(int32_t x) {
  return x > kInt16Max ? kInt16Max : (x < kInt16Min ? kInt16Min : static_cast<int16_t>(x));
}

// Clamp x into [lo, hi].
inline int64_t clamp64(int64_t x, int64_t lo, int64_t hi) {
  return x < lo ? lo : (x > hi ? hi : x);
}
inline int32_t clamp32(int32_t x, int32_t lo, int32_t hi) {
  return x < lo ? lo : (x > hi ? hi : x);
}

// floor(x / 2^n) for 0 <= n <= 63, exact for every int64 x.
// C++20 defines >> of a negative value as floor division by 2^n; g++ and clang++ document the
// same (sign-extending shift) for earlier standards, avr-g++ 5.4 included. Any other compiler
// gets the portable formula, which the tests check against exact division.
inline int64_t shr_floor(int64_t x, unsigned n) {
#if (__cplusplus >= 202002L) || defined(__GNUC__) || defined(__clang__)
  return x >> n;
#else
  if (x >= 0) return static_cast<int64_t>(static_cast<uint64_t>(x) >> n);
  const uint64_t m = static_cast<uint64_t>(-(x + 1));  // = -x - 1 >= 0, no overflow at INT64_MIN
  return -static_cast<int64_t>(m >> n) - 1;
#endif
}

// floor(x / 2^n + 1/2): round half up, 1 <= n <= 62. Saturation is the caller's concern.
inline int64_t shr_round(int64_t x, unsigned n) {
  if (n == 0) return x;
  // x + 2^(n-1) cannot overflow for the ranges used in this project (|x| < 2^62).
  return shr_floor(x + (static_cast<int64_t>(1) << (n - 1)), n);
}

// Widening multiplies.
#if defined(__AVR__) && defined(__AVR_HAVE_MUL__)
// AVR: avr-gcc 5.4 calls libgcc's __mulsidi3 (a call through __umulsidi3_helper, four 16 x 16
// __umulhisi3 calls and 64-bit adds in fixed registers); this is the same product from the
// hardware MUL inline, schoolbook on bytes (the byte-column scheme of Atmel's AVR201 note on the
// hardware multiplier, widened to 4 x 4 bytes): the four diagonal products a_i b_i fill the
// result by MOVW without adds, the other twelve are added at byte i + j with the carry run to
// the top. That is the unsigned product of the bit patterns; the signed one follows mod 2^64 by
// subtracting b 2^32 when a < 0 and a 2^32 when b < 0. r1 (__zero_reg__) is cleared before the
// asm ends. Checked against mul32x32_generic on edge and pseudo-random operands by
// tests/avr/fixed_avr_check.cpp in simavr (CTest AvrRun.FixedAvrPathsMatchGenericInSimavr).
inline int64_t mul32x32(int32_t a, int32_t b) {
  // The product is built in r18..r25, where avr-gcc returns and passes a 64-bit value (so no
  // moves), bytes p0..p7 = r18..r25; the asm names them directly (avr-gcc's operand modifiers
  // reach only the first four bytes of an operand).
  register uint64_t p __asm__("r18");
  uint8_t z;
  __asm__(
      "clr %[z]\n\t"
      "mul %A[a], %A[b]\n\t"
      "movw r18, r0\n\t"
      "mul %B[a], %B[b]\n\t"
      "movw r20, r0\n\t"
      "mul %C[a], %C[b]\n\t"
      "movw r22, r0\n\t"
      "mul %D[a], %D[b]\n\t"
      "movw r24, r0\n\t"
      "mul %A[a], %B[b]\n\t"
      "add r19, r0\n\t"
      "adc r20, r1\n\t"
      "adc r21, %[z]\n\t"
      "adc r22, %[z]\n\t"
      "adc r23, %[z]\n\t"
      "adc r24, %[z]\n\t"
      "adc r25, %[z]\n\t"
      "mul %B[a], %A[b]\n\t"
      "add r19, r0\n\t"
      "adc r20, r1\n\t"
      "adc r21, %[z]\n\t"
      "adc r22, %[z]\n\t"
      "adc r23, %[z]\n\t"
      "adc r24, %[z]\n\t"
      "adc r25, %[z]\n\t"
      "mul %A[a], %C[b]\n\t"
      "add r20, r0\n\t"
      "adc r21, r1\n\t"
      "adc r22, %[z]\n\t"
      "adc r23, %[z]\n\t"
      "adc r24, %[z]\n\t"
      "adc r25, %[z]\n\t"
      "mul %C[a], %A[b]\n\t"
      "add r20, r0\n\t"
      "adc r21, r1\n\t"
      "adc r22, %[z]\n\t"
      "adc r23, %[z]\n\t"
      "adc r24, %[z]\n\t"
      "adc r25, %[z]\n\t"
      "mul %A[a], %D[b]\n\t"
      "add r21, r0\n\t"
      "adc r22, r1\n\t"
      "adc r23, %[z]\n\t"
      "adc r24, %[z]\n\t"
      "adc r25, %[z]\n\t"
      "mul %D[a], %A[b]\n\t"
      "add r21, r0\n\t"
      "adc r22, r1\n\t"
      "adc r23, %[z]\n\t"
      "adc r24, %[z]\n\t"
      "adc r25, %[z]\n\t"
      "mul %B[a], %C[b]\n\t"
      "add r21, r0\n\t"
      "adc r22, r1\n\t"
      "adc r23, %[z]\n\t"
      "adc r24, %[z]\n\t"
      "adc r25, %[z]\n\t"
      "mul %C[a], %B[b]\n\t"
      "add r21, r0\n\t"
      "adc r22, r1\n\t"
      "adc r23, %[z]\n\t"
      "adc r24, %[z]\n\t"
      "adc r25, %[z]\n\t"
      "mul %B[a], %D[b]\n\t"
      "add r22, r0\n\t"
      "adc r23, r1\n\t"
      "adc r24, %[z]\n\t"
      "adc r25, %[z]\n\t"
      "mul %D[a], %B[b]\n\t"
      "add r22, r0\n\t"
      "adc r23, r1\n\t"
      "adc r24, %[z]\n\t"
      "adc r25, %[z]\n\t"
      "mul %C[a], %D[b]\n\t"
      "add r23, r0\n\t"
      "adc r24, r1\n\t"
      "adc r25, %[z]\n\t"
      "mul %D[a], %C[b]\n\t"
      "add r23, r0\n\t"
      "adc r24, r1\n\t"
      "adc r25, %[z]\n\t"
      "clr r1\n\t"
      // a < 0: subtract b 2^32; b < 0: subtract a 2^32
      "sbrs %D[a], 7\n\t"
      "rjmp 1f\n\t"
      "sub r22, %A[b]\n\t"
      "sbc r23, %B[b]\n\t"
      "sbc r24, %C[b]\n\t"
      "sbc r25, %D[b]\n\t"
      "1:\n\t"
      "sbrs %D[b], 7\n\t"
      "rjmp 2f\n\t"
      "sub r22, %A[a]\n\t"
      "sbc r23, %B[a]\n\t"
      "sbc r24, %C[a]\n\t"
      "sbc r25, %D[a]\n\t"
      "2:"
      : "=&r"(p), [z] "=&d"(z)
      : [a] "r"(a), [b] "r"(b)
      : "r0");
  return static_cast<int64_t>(p);
}
#else
inline int64_t mul32x32(int32_t a, int32_t b) {
  return static_cast<int64_t>(a) * static_cast<int64_t>(b);
}
#endif
// The generic expression, on every target: the reference the AVR paths are checked against.
inline int64_t mul32x32_generic(int32_t a, int32_t b) {
  return static_cast<int64_t>(a) * static_cast<int64_t>(b);
}
inline int32_t mul16x16(int16_t a, int16_t b) {
  return static_cast<int32_t>(a) * static_cast<int32_t>(b);
}

#if defined(__AVR__) && defined(__AVR_HAVE_MUL__)
// AVR only: 64-bit products and sums held as two uint32 words (lo = bits 0..31, hi = bits
// 32..63, two's complement), so that no int64 arithmetic of avr-gcc (library calls for shifts,
// adds and compares) follows a product. The words are ordinary register operands, so the
// compiler allocates them; the asm reaches each byte with the A..D operand modifiers. Every
// routine is the exact integer of the generic expression named in its comment (mod 2^64), and is
// checked against it by tests/avr/fixed_avr_check.cpp in simavr
// (CTest AvrRun.FixedAvrPathsMatchGenericInSimavr).
namespace avr {

// Always inlined: an outlined call would pass the words through memory (pointer outputs).
#define HC_AVR_INLINE inline __attribute__((always_inline))

// Byte products a_i b_j (MUL, into r1:r0) added at bytes k and k + 1 of the accumulator, the
// carry run to byte 7 through %[z] (a zeroed register). The unsigned product of the bit
// patterns; the signed one follows by the correction of mul32x32 (subtract b 2^32 when a < 0,
// a 2^32 when b < 0).
#define HC_AVR_ADC7 "adc %D[h], %[z]\n\t"
#define HC_AVR_ADC6 "adc %C[h], %[z]\n\t" HC_AVR_ADC7
#define HC_AVR_ADC5 "adc %B[h], %[z]\n\t" HC_AVR_ADC6
#define HC_AVR_ADC4 "adc %A[h], %[z]\n\t" HC_AVR_ADC5
#define HC_AVR_ADC3 "adc %D[l], %[z]\n\t" HC_AVR_ADC4
#define HC_AVR_ADC2 "adc %C[l], %[z]\n\t" HC_AVR_ADC3
#define HC_AVR_SBC7 "sbc %D[h], %[z]\n\t"
#define HC_AVR_SBC6 "sbc %C[h], %[z]\n\t" HC_AVR_SBC7
#define HC_AVR_SBC5 "sbc %B[h], %[z]\n\t" HC_AVR_SBC6
#define HC_AVR_SBC4 "sbc %A[h], %[z]\n\t" HC_AVR_SBC5
#define HC_AVR_SBC3 "sbc %D[l], %[z]\n\t" HC_AVR_SBC4
#define HC_AVR_SBC2 "sbc %C[l], %[z]\n\t" HC_AVR_SBC3
// mul a_i b_j; acc[k..7] += r1:r0 (ai, bj: operand modifiers A..D; lk, lk1: the bytes k, k + 1)
#define HC_AVR_ADDP(ai, bj, lk, lk1, carry) \
  "mul %" ai "[a], %" bj "[b]\n\tadd " lk ", r0\n\tadc " lk1 ", r1\n\t" carry
#define HC_AVR_SUBP(ai, bj, lk, lk1, borrow) \
  "mul %" ai "[a], %" bj "[b]\n\tsub " lk ", r0\n\tsbc " lk1 ", r1\n\t" borrow
// The twelve off-diagonal byte products, added (mul32x32 and mac) or subtracted (msc).
// clang-format off
#define HC_AVR_OFFDIAG(P, C)                 \
  P("A", "B", "%B[l]", "%C[l]", C##3)        \
  P("B", "A", "%B[l]", "%C[l]", C##3)        \
  P("A", "C", "%C[l]", "%D[l]", C##4)        \
  P("C", "A", "%C[l]", "%D[l]", C##4)        \
  P("A", "D", "%D[l]", "%A[h]", C##5)        \
  P("D", "A", "%D[l]", "%A[h]", C##5)        \
  P("B", "C", "%D[l]", "%A[h]", C##5)        \
  P("C", "B", "%D[l]", "%A[h]", C##5)        \
  P("B", "D", "%A[h]", "%B[h]", C##6)        \
  P("D", "B", "%A[h]", "%B[h]", C##6)        \
  P("C", "D", "%B[h]", "%C[h]", C##7)        \
  P("D", "C", "%B[h]", "%C[h]", C##7)
// The four diagonal ones (mac and msc; mul32x32 places them by MOVW).
#define HC_AVR_DIAG(P, C)                    \
  P("A", "A", "%A[l]", "%B[l]", C##2)        \
  P("B", "B", "%C[l]", "%D[l]", C##4)        \
  P("C", "C", "%A[h]", "%B[h]", C##6)        \
  P("D", "D", "%C[h]", "%D[h]", "")
// hi -= b when a < 0, hi -= a when b < 0 (SUB/SBC); the msc form adds them back (ADD/ADC).
#define HC_AVR_SIGNFIX(op, opc)                                               \
  "sbrs %D[a], 7\n\trjmp 1f\n\t"                                             \
  op " %A[h], %A[b]\n\t" opc " %B[h], %B[b]\n\t"                              \
  opc " %C[h], %C[b]\n\t" opc " %D[h], %D[b]\n\t"                             \
  "1:\n\tsbrs %D[b], 7\n\trjmp 2f\n\t"                                      \
  op " %A[h], %A[a]\n\t" opc " %B[h], %B[a]\n\t"                              \
  opc " %C[h], %C[a]\n\t" opc " %D[h], %D[a]\n\t"                             \
  "2:\n\t"
// clang-format on

// (hi:lo) = a * b (mul32x32_generic). The four diagonal products land by MOVW, no adds.
HC_AVR_INLINE void mul_words(int32_t a, int32_t b, uint32_t* lo, uint32_t* hi) {
  uint32_t l;
  uint32_t h;
  uint8_t z;
  __asm__(
      "clr %[z]\n\t"
      "mul %A[a], %A[b]\n\tmovw %A[l], r0\n\t"
      "mul %B[a], %B[b]\n\tmovw %C[l], r0\n\t"
      "mul %C[a], %C[b]\n\tmovw %A[h], r0\n\t"
      "mul %D[a], %D[b]\n\tmovw %C[h], r0\n\t" HC_AVR_OFFDIAG(
          HC_AVR_ADDP, HC_AVR_ADC) "clr r1\n\t" HC_AVR_SIGNFIX("sub", "sbc")
      : [l] "=&r"(l), [h] "=&r"(h), [z] "=&r"(z)
      : [a] "r"(a), [b] "r"(b)
      : "r0");
  *lo = l;
  *hi = h;
}

// (hi:lo) = a * b of the unsigned operands (the product of uint32 a and b, exact).
HC_AVR_INLINE void umul_words(uint32_t a, uint32_t b, uint32_t* lo, uint32_t* hi) {
  uint32_t l;
  uint32_t h;
  uint8_t z;
  __asm__(
      "clr %[z]\n\t"
      "mul %A[a], %A[b]\n\tmovw %A[l], r0\n\t"
      "mul %B[a], %B[b]\n\tmovw %C[l], r0\n\t"
      "mul %C[a], %C[b]\n\tmovw %A[h], r0\n\t"
      "mul %D[a], %D[b]\n\tmovw %C[h], r0\n\t" HC_AVR_OFFDIAG(HC_AVR_ADDP, HC_AVR_ADC) "clr r1"
      : [l] "=&r"(l), [h] "=&r"(h), [z] "=&r"(z)
      : [a] "r"(a), [b] "r"(b)
      : "r0");
  *lo = l;
  *hi = h;
}

// (hi:lo) += a * b, modulo 2^64. Product scanning: the byte products of one column go to the
// sum's bytes k, k + 1 and a pending carry byte c for k + 2, folded into byte k + 2 before the
// next column (CLR keeps the carry flag): 5 cycles a product and 3 a column, against a carry
// run to byte 7 after every product (about 16 cycles less a product).
#define HC_AVR_PS(ai, bj, lk, lk1) \
  "mul %" ai "[a], %" bj "[b]\n\tadd " lk ", r0\n\tadc " lk1 ", r1\n\tadc %[c], %[z]\n\t"
#define HC_AVR_FOLD(lk2) "add " lk2 ", %[c]\n\tclr %[c]\n\tadc %[c], %[z]\n\t"
// clang-format off
#define HC_AVR_MAC_COLUMNS                                                      \
  HC_AVR_PS("A", "A", "%A[l]", "%B[l]") HC_AVR_FOLD("%C[l]")                    \
  HC_AVR_PS("A", "B", "%B[l]", "%C[l]") HC_AVR_PS("B", "A", "%B[l]", "%C[l]")   \
  HC_AVR_FOLD("%D[l]")                                                          \
  HC_AVR_PS("A", "C", "%C[l]", "%D[l]") HC_AVR_PS("B", "B", "%C[l]", "%D[l]")   \
  HC_AVR_PS("C", "A", "%C[l]", "%D[l]") HC_AVR_FOLD("%A[h]")                    \
  HC_AVR_PS("A", "D", "%D[l]", "%A[h]") HC_AVR_PS("B", "C", "%D[l]", "%A[h]")   \
  HC_AVR_PS("C", "B", "%D[l]", "%A[h]") HC_AVR_PS("D", "A", "%D[l]", "%A[h]")   \
  HC_AVR_FOLD("%B[h]")                                                          \
  HC_AVR_PS("B", "D", "%A[h]", "%B[h]") HC_AVR_PS("C", "C", "%A[h]", "%B[h]")   \
  HC_AVR_PS("D", "B", "%A[h]", "%B[h]") HC_AVR_FOLD("%C[h]")                    \
  HC_AVR_PS("C", "D", "%B[h]", "%C[h]") HC_AVR_PS("D", "C", "%B[h]", "%C[h]")   \
  "add %D[h], %[c]\n\t"                                                         \
  "mul %D[a], %D[b]\n\tadd %C[h], r0\n\tadc %D[h], r1\n\t"
// clang-format on
HC_AVR_INLINE void mac_words(int32_t a, int32_t b, uint32_t* lo, uint32_t* hi) {
  uint32_t l = *lo;
  uint32_t h = *hi;
  uint8_t z;
  uint8_t c;
  __asm__("clr %[z]\n\tclr %[c]\n\t" HC_AVR_MAC_COLUMNS "clr r1\n\t" HC_AVR_SIGNFIX("sub", "sbc")
          : [l] "+&r"(l), [h] "+&r"(h), [z] "=&r"(z), [c] "=&r"(c)
          : [a] "r"(a), [b] "r"(b)
          : "r0");
  *lo = l;
  *hi = h;
}

// (hi:lo) -= a * b, modulo 2^64.
HC_AVR_INLINE void msc_words(int32_t a, int32_t b, uint32_t* lo, uint32_t* hi) {
  uint32_t l = *lo;
  uint32_t h = *hi;
  uint8_t z;
  __asm__("clr %[z]\n\t" HC_AVR_DIAG(HC_AVR_SUBP, HC_AVR_SBC)
              HC_AVR_OFFDIAG(HC_AVR_SUBP, HC_AVR_SBC) "clr r1\n\t" HC_AVR_SIGNFIX("add", "adc")
          : [l] "+&r"(l), [h] "+&r"(h), [z] "=&r"(z)
          : [a] "r"(a), [b] "r"(b)
          : "r0");
  *lo = l;
  *hi = h;
}

// (hi:lo) += a[0] b[0] + ... + a[n-1] b[n-1] (1 <= n <= 255), modulo 2^64: mac_words in a loop
// inside the kernel, the operands loaded from memory (a C sequence of mac_words with eight
// operands live makes avr-gcc spill the word pair around every product).
HC_AVR_INLINE void mac_words_n(const int32_t* a, const int32_t* b, uint8_t n, uint32_t* lo,
                               uint32_t* hi) {
  uint32_t l = *lo;
  uint32_t h = *hi;
  uint32_t x;
  uint32_t y;
  uint8_t z;
  uint8_t c;
  uint8_t count = n;
  __asm__("5:\n\t"  // (labels 1 and 2 are HC_AVR_SIGNFIX's)
          "ld %A[a], Z+\n\tld %B[a], Z+\n\tld %C[a], Z+\n\tld %D[a], Z+\n\t"
          "ld %A[b], X+\n\tld %B[b], X+\n\tld %C[b], X+\n\tld %D[b], X+\n\t"
          "clr %[z]\n\tclr %[c]\n\t" HC_AVR_MAC_COLUMNS "clr r1\n\t" HC_AVR_SIGNFIX("sub", "sbc")
          "dec %[n]\n\tbreq 6f\n\trjmp 5b\n\t"
          "6:\n\t"
          : [l] "+&r"(l), [h] "+&r"(h), [a] "=&r"(x), [b] "=&r"(y), [z] "=&r"(z), [c] "=&r"(c),
            [n] "+&r"(count), "+z"(a), "+x"(b)
          :
          : "r0", "memory");
  *lo = l;
  *hi = h;
}

// t = (hi:lo) + 2^(n-1) for n = 29 or 30 (shr_round's constant: bits of byte 3 only); returns
// the low word of t >> n (bits n..n+31 of t: static_cast<int32_t>(shr_round(x, n)) for the x in
// the words), *top = byte 7 of t (its sign and the bits above the returned ones).
template <unsigned n>
HC_AVR_INLINE uint32_t round_shr_words(uint32_t lo, uint32_t hi, uint8_t* top) {
  static_assert(n == 29 || n == 30, "round_shr_words: n is 29 or 30");
  uint8_t t;
  __asm__(
      "ldi %[t], %[rb]\n\t"
      "add %D[l], %[t]\n\t"
      "clr %[t]\n\t"  // EOR: the carry survives
      "adc %A[h], %[t]\n\t"
      "adc %B[h], %[t]\n\t"
      "adc %C[h], %[t]\n\t"
      "adc %D[h], %[t]\n\t"
      "mov %[t], %D[h]\n\t"
      ".rept %[sc]\n\t"
      "lsl %D[l]\n\trol %A[h]\n\trol %B[h]\n\trol %C[h]\n\trol %D[h]\n\t"
      ".endr"
      : [l] "+r"(lo), [h] "+r"(hi), [t] "=&d"(t)
      : [rb] "n"(1u << (n - 25u)), [sc] "n"(32u - n));
  *top = t;
  return hi;
}

#undef HC_AVR_INLINE
#undef HC_AVR_ADDP
#undef HC_AVR_SUBP
#undef HC_AVR_OFFDIAG
#undef HC_AVR_DIAG
#undef HC_AVR_SIGNFIX
#undef HC_AVR_PS
#undef HC_AVR_FOLD
#undef HC_AVR_MAC_COLUMNS
#undef HC_AVR_ADC2
#undef HC_AVR_ADC3
#undef HC_AVR_ADC4
#undef HC_AVR_ADC5
#undef HC_AVR_ADC6
#undef HC_AVR_ADC7
#undef HC_AVR_SBC2
#undef HC_AVR_SBC3
#undef HC_AVR_SBC4
#undef HC_AVR_SBC5
#undef HC_AVR_SBC6
#undef HC_AVR_SBC7

}  // namespace avr
#endif

// a * b / 2^n with round-half-up and saturation to int32 (the general Qa x Qb -> Qc multiply).
inline int32_t mul_shr_round_sat(int32_t a, int32_t b, unsigned n) {
  return sat32(shr_round(mul32x32(a, b), n));
}

// Q31 x Q31 -> Q31, rounded, saturated (only -1 x -1 saturates).
inline q31_t mul_q31(q31_t a, q31_t b) {
  return mul_shr_round_sat(a, b, 31);
}

// Q15 x Q15 -> Q15, rounded, saturated.
inline q15_t mul_q15(q15_t a, q15_t b) {
  int32_t p = mul16x16(a, b);
  return sat16(static_cast<int32_t>(shr_round(p, 15)));
}

// round_half_up(x * c / 2^n), exact, for |x| < 2^62, any int32 c, 1 <= n <= 62, provided the
// result fits in int64. Where the compiler has a 128-bit integer (g++ and clang++ on 64-bit
// hosts) it is one widening multiply; elsewhere (avr-g++, 32-bit hosts) the same value is built
// from two 32 x 32 -> 64 partial products: x = hi 2^32 + lo with 0 <= lo < 2^32, so
// x c = (hi c) 2^32 + lo c with |hi c| < 2^61 and |lo c| < 2^63. Both paths are checked against
// each other in tests/dsp/fixed_test.cpp.
inline int64_t mul64x32_shr_round_portable(int64_t x, int32_t c, unsigned n) {
  const int64_t hi = shr_floor(x, 32);
  const int64_t lo = static_cast<int64_t>(static_cast<uint64_t>(x) & 0xFFFFFFFFull);
  const int64_t ph = hi * c;
  const int64_t pl = lo * c;
  if (n >= 33) {
    // floor(pl / 2^32) and the rounding constant fold into the high product before the one
    // final shift (the floor of a floor is exact).
    return shr_floor(ph + shr_floor(pl, 32) + (static_cast<int64_t>(1) << (n - 33)), n - 32);
  }
  // n <= 32: the high product is an exact multiple of 2^n.
  return ph * (static_cast<int64_t>(1) << (32 - n)) +
         shr_floor(pl + (static_cast<int64_t>(1) << (n - 1)), n);
}

#if defined(__SIZEOF_INT128__)
__extension__ typedef __int128 hc_int128_t;
inline int64_t mul64x32_shr_round(int64_t x, int32_t c, unsigned n) {
  const hc_int128_t p = static_cast<hc_int128_t>(x) * c;  // |p| < 2^93
  // floor(p / 2^n + 1/2) = floor((floor(p / 2^(n-1)) + 1) / 2). For n >= 33 the first shift is
  // split into a constant 32 (cheap on a 128-bit pair) and a 64-bit shift by n - 33; the shifts
  // of signed values are sign-extending (floor) on g++ and clang++.
  if (n >= 33) {
    const int64_t t = static_cast<int64_t>(p >> 32);
    return ((t >> (n - 33)) + 1) >> 1;
  }
  return static_cast<int64_t>(((p >> (n - 1)) + 1) >> 1);
}
#elif defined(__AVR__)
// AVR: the portable path's two products are int64 x int64 (__muldi3). Split x instead with a
// signed low word, x = h 2^32 + l with -2^31 <= l < 2^31 (h = floor(x / 2^32) + [bit 31 of x]),
// so |h| <= 2^30 and both partial products are int32 x int32 (mul32x32, hardware MUL); the same
// floor identities as in the portable path give the same value. Checked against
// mul64x32_shr_round_portable by tests/avr/fixed_avr_check.cpp in simavr.
inline int64_t mul64x32_shr_round(int64_t x, int32_t c, unsigned n) {
  union {
    int64_t v;
    uint32_t w[2];  // little-endian: w[0] low word, w[1] high word
  } u;
  u.v = x;
  const int32_t l = static_cast<int32_t>(u.w[0]);
  const int32_t h = static_cast<int32_t>(u.w[1]) + (l < 0 ? 1 : 0);  // no overflow: |x| < 2^62
  const int64_t ph = mul32x32(h, c);
  const int64_t pl = mul32x32(l, c);
  if (n >= 33) {
    return shr_floor(ph + shr_floor(pl, 32) + (static_cast<int64_t>(1) << (n - 33)), n - 32);
  }
  return ph * (static_cast<int64_t>(1) << (32 - n)) +
         shr_floor(pl + (static_cast<int64_t>(1) << (n - 1)), n);
}
#else
inline int64_t mul64x32_shr_round(int64_t x, int32_t c, unsigned n) {
  return mul64x32_shr_round_portable(x, c, n);
}
#endif

// Saturating add/sub in int32.
inline int32_t add_sat32(int32_t a, int32_t b) {
  return sat32(static_cast<int64_t>(a) + static_cast<int64_t>(b));
}
inline int32_t sub_sat32(int32_t a, int32_t b) {
  return sat32(static_cast<int64_t>(a) - static_cast<int64_t>(b));
}

// Integer square root: floor(sqrt(x)) for every uint64 x (bit-by-bit, no floating point).
inline uint32_t isqrt64(uint64_t x) {
  uint64_t res = 0;
  uint64_t bit = static_cast<uint64_t>(1) << 62;
  while (bit > x) bit >>= 2;
  while (bit != 0) {
    if (x >= res + bit) {
      x -= res + bit;
      res = (res >> 1) + bit;
    } else {
      res >>= 1;
    }
    bit >>= 2;
  }
  return static_cast<uint32_t>(res);
}

}  // namespace fx
}  // namespace hc

#endif  // HC_DSP_FIXED_HPP
