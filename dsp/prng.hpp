// Integer random numbers with explicit seeds: xoshiro256** 1.0 (Blackman & Vigna, 2018), seeded
// through SplitMix64, and an approximately Gaussian generator built on it.
//
// Arithmetic contract
// -------------------
// * State: four uint64_t; all arithmetic is unsigned 64-bit (wrap-around is defined), so the
//   sequence is identical on every compiler, optimisation level and architecture.
// * Seeding: state[i] = successive SplitMix64 outputs from the 64-bit seed (the authors'
//   recommendation); `Xoshiro256ss(seed, stream)` mixes a stream index into the seed so that
//   independent noise sources (one per photodiode, ...) never share a sequence.
// * Gaussian: Irwin-Hall sum of the four 16-bit fields of one 64-bit output, centred:
//   g = sum(u_k) - 2 * 65535, u_k uniform on 0..65535. Mean 0, variance 4 * (65536^2 - 1) / 12,
//   so sigma = kGaussSigma = 37837.23 (= 65536 / sqrt(3)); range +-131070 (+-3.46 sigma).
//   Callers scale with `gauss_scaled`, which multiplies by sigma_q16 and divides by kGaussSigma's
//   Q16 value in integer arithmetic (see there).
#ifndef HC_DSP_PRNG_HPP
#define HC_DSP_PRNG_HPP

#include <stdint.h>

#include "dsp/fixed.hpp"

namespace hc {
namespace prng {

// One SplitMix64 step (Steele, Lea & Flood 2014; constants from Vigna's reference code).
inline uint64_t splitmix64(uint64_t& x) {
  uint64_t z = (x += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

inline uint64_t rotl64(uint64_t x, unsigned k) {
  return (x << k) | (x >> (64u - k));
}

// sigma of gauss_raw() in Q16: round(sqrt(4 * (65536^2 - 1) / 12) * 65536).
static const int64_t kGaussSigmaQ16 = 2479700524ll;

class Xoshiro256ss {
 public:
  explicit Xoshiro256ss(uint64_t seed, uint64_t stream = 0) { reseed(seed, stream); }

  void reseed(uint64_t seed, uint64_t stream) {
    uint64_t x = seed ^ (stream * 0xD1B54A32D192ED03ull);
    for (int i = 0; i < 4; ++i) s_[i] = splitmix64(x);
  }

  uint64_t next() {
    const uint64_t result = rotl64(s_[1] * 5u, 7) * 9u;
    const uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl64(s_[3], 45);
    return result;
  }

  // Uniform on 0..2^32-1 (the high half, the better-mixed bits).
  uint32_t next_u32() { return static_cast<uint32_t>(next() >> 32); }

  // Irwin-Hall(4) sample, mean 0, sigma kGaussSigmaQ16 / 2^16, range +-131070.
  int32_t gauss_raw() {
    const uint64_t r = next();
    const int32_t s = static_cast<int32_t>(r & 0xFFFFu) +
                      static_cast<int32_t>((r >> 16) & 0xFFFFu) +
                      static_cast<int32_t>((r >> 32) & 0xFFFFu) + static_cast<int32_t>(r >> 48);
    return s - 2 * 65535;
  }

  // Approximately N(0, sigma^2) with sigma given in Q16 of the caller's unit, result in that
  // unit, rounded half up: round(gauss_raw * sigma_q16 / kGaussSigmaQ16). |sigma_q16| < 2^40.
  int64_t gauss_scaled(int64_t sigma_q16) {
    // gauss_raw * sigma_q16 < 2^17 * 2^40 = 2^57: no overflow. Rounds half away from zero:
    // sign(num) * floor((|num| + K/2) / K), written without a data-dependent branch (the sign of
    // a noise sample is a coin toss, which a branch predictor cannot learn).
    const int64_t num = static_cast<int64_t>(gauss_raw()) * sigma_q16;
    const int64_t neg = -static_cast<int64_t>(num < 0);  // 0 or -1 (all ones)
    const uint64_t mag = static_cast<uint64_t>((num ^ neg) - neg);
    const uint64_t half = static_cast<uint64_t>(kGaussSigmaQ16 / 2);
    const int64_t q = static_cast<int64_t>((mag + half) / static_cast<uint64_t>(kGaussSigmaQ16));
    return (q ^ neg) - neg;
  }

  // The state, for digests and checkpoints; set_state restores one (and tests the reference).
  const uint64_t* state() const { return s_; }
  void set_state(const uint64_t s[4]) {
    for (int i = 0; i < 4; ++i) s_[i] = s[i];
  }

 private:
  uint64_t s_[4];
};

}  // namespace prng
}  // namespace hc

#endif  // HC_DSP_PRNG_HPP
