// Numerically controlled oscillator: 32-bit phase accumulator with square and sine outputs.
//
// Arithmetic contract
// -------------------
// * Phase: uint32_t, full turn = 2^32 (wraps by unsigned overflow, which is defined).
// * Frequency word: uint32_t, w = round(f * 2^32 / fs); resolution fs / 2^32 (93 uHz at 400 kHz).
//   `freq_word` computes it from integer millihertz with 64-bit integer arithmetic only.
// * Square outputs: `square_i` is +1 for phase in [0, pi), -1 in [pi, 2pi) (the sign of sin);
//   `square_q` is the sign of cos. These are the CD4046-style logic-level references.
// * Sine: Q15 (amplitude 32767), 1024-entry table (dsp/sine_table.cpp, committed) indexed by the
//   top 10 phase bits, linearly interpolated with the next 16 bits; the interpolation product is
//   formed in int64 and rounded half up (shr_round). Worst error vs. 32767*sin: 1.2 LSB (tested).
#ifndef HC_DSP_NCO_HPP
#define HC_DSP_NCO_HPP

#include <stdint.h>

#include "dsp/fixed.hpp"

namespace hc {
namespace nco {

static const unsigned kSineTableBits = 10;
static const unsigned kSineTableSize = 1u << kSineTableBits;
extern const int16_t kSineTable[kSineTableSize + 1];

// round(f_millihz * 2^32 / (fs_hz * 1000)) for f < fs and fs < 4 MHz (so fs_hz * 1000 < 2^32 and
// the remainder shifted by 32 stays below 2^64).
inline uint32_t freq_word(uint64_t f_millihz, uint32_t fs_hz) {
  const uint64_t den = static_cast<uint64_t>(fs_hz) * 1000u;
  const uint64_t q = f_millihz / den;  // 0 for f < fs
  const uint64_t r = f_millihz % den;
  return static_cast<uint32_t>((q << 32) + ((r << 32) + den / 2) / den);
}

// Q15 sine of a 32-bit phase.
inline int16_t sin_q15(uint32_t phase) {
  const uint32_t idx = phase >> (32 - kSineTableBits);
  const int32_t frac = static_cast<int32_t>((phase >> (32 - kSineTableBits - 16)) & 0xFFFFu);
  const int32_t a = kSineTable[idx];
  const int32_t b = kSineTable[idx + 1];
  const int64_t step = static_cast<int64_t>(b - a) * frac;  // |b-a| <= 202, fits easily
  return static_cast<int16_t>(a + static_cast<int32_t>(fx::shr_round(step, 16)));
}

// Q15 cosine of a 32-bit phase.
inline int16_t cos_q15(uint32_t phase) {
  return sin_q15(phase + 0x40000000u);
}

// Sign of sin / cos of the phase: +1 or -1.
inline int32_t square_i(uint32_t phase) {
  return (phase & 0x80000000u) ? -1 : 1;
}
inline int32_t square_q(uint32_t phase) {
  return ((phase + 0x40000000u) & 0x80000000u) ? -1 : 1;
}

// A free-running phase accumulator.
struct Nco {
  uint32_t phase;
  uint32_t word;
  Nco() : phase(0), word(0) {}
  Nco(uint32_t w, uint32_t p0) : phase(p0), word(w) {}
  // Returns the phase of the current sample, then advances.
  uint32_t step() {
    const uint32_t p = phase;
    phase += word;
    return p;
  }
};

}  // namespace nco
}  // namespace hc

#endif  // HC_DSP_NCO_HPP
