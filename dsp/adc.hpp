// ATmega2560 ADC: 10-bit successive-approximation quantizer with offset, gain, INL/DNL and noise
// options, and the Timer1-driven sequential multiplexer schedule that decides when each channel
// is sampled (datasheet ATmega640/1280/1281/2560/2561 §26, docs/dsp/adc.md).
//
// Arithmetic contract (Adc::convert, the only per-sample path)
// ------------------------------------------------------------
// * Input: int32 Q4.27 volts (1 V = 2^27), the lock-in output.
// * Transfer: 1023 transition levels T[1..1023], int32 Q4.27 volts, non-decreasing; the output
//   code is the largest k with v >= T[k] (0 if v < T[1]), so clipping to 0..1023 is inherent.
//   Ideal levels: T[k] = ceil(k * Vref * 2^27 / 1024), computed exactly from the double Vref
//   (mantissa x k in uint64), so code = floor(V * 1024 / Vref) exactly for every Q27 input.
//   Offset o (LSB) and gain error g are input-referred and folded into the levels at
//   construction: code = #{k : (V + o * LSB) * (1 + g) >= T0[k]}, i.e.
//   T[k] = ceil(T0[k] / (1 + g) - o * LSB) in Q27 (double at construction, saturated to int32).
// * Noise (optional): n = round(g_raw * sigma_q16 / sigma_raw_q16) Q27 units
//   (prng::Xoshiro256ss::gauss_scaled, Irwin-Hall(4), range +-3.46 sigma), sigma_q16 =
//   round(noise_lsb * LSB_q27 * 2^16) < 2^40; the sum v + n is formed in int64 (no overflow,
//   no saturation needed: the comparison is done in int64).
// * Search: 10 comparisons, MSB first (what the SAR's capacitive DAC does): trial = code | bit,
//   keep the bit if v >= T[trial]. Exact for any non-decreasing table (missing codes allowed).
// * No floating point, no allocation, no libm in convert(); the levels are exposed (coeffs()).
#ifndef HC_DSP_ADC_HPP
#define HC_DSP_ADC_HPP

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "dsp/digest.hpp"
#include "dsp/prng.hpp"
#include "dsp/units.hpp"

namespace hc {

static const unsigned kAdcBits = 10;
static const uint32_t kAdcCodes = 1u << kAdcBits;       // 1024
static const uint32_t kAdcTransitions = kAdcCodes - 1;  // 1023 levels T[1..1023]
static const uint16_t kAdcMaxCode = kAdcCodes - 1;

// ATmega2560 reference choices (datasheet §26.5: AVCC, internal 1.1 V, internal 2.56 V).
static const double kAdcVrefAvcc = 5.0;
static const double kAdcVrefInternal1V1 = 1.1;
static const double kAdcVrefInternal2V56 = 2.56;

struct AdcParams {
  // Reference voltage, V (> 0, <= 15). Default AVCC = 5 V (docs/dsp.md).
  double vref_v = kAdcVrefAvcc;
  // Input-referred offset, LSB: code = floor(V/LSB + offset_lsb) ideally. |offset| <= 64.
  double offset_lsb = 0.0;
  // Gain error, fraction (0.001 = +0.1 %: codes 0.1 % high). |gain_error| < 0.5.
  double gain_error = 0.0;
  // Input-referred Gaussian noise sigma, LSB (>= 0, <= 8). 0 = noiseless.
  double noise_lsb = 0.0;
  // Noise generator seed and stream (prng::Xoshiro256ss(seed, stream)).
  uint64_t seed = 1;
  uint64_t stream = 0;
  // Transition levels before offset/gain, Q4.27 volts, T[k] for k = 1..1023 (entry k-1):
  // code >= k iff V >= T[k]. Empty = ideal k * Vref / 1024. Must be non-decreasing. Build from
  // DNL or INL with adc_transitions_from_dnl / adc_transitions_from_inl.
  std::vector<int32_t> transitions_q27;
};

// 1 LSB of a reference, in Q27 units (design/test helper, double).
inline double adc_lsb_q27(double vref_v) {
  return vref_v * kOneVolt / kAdcCodes;
}

// Transition levels (Q27) from a DNL profile: dnl_lsb[k-1] is the width error of code k,
// k = 1..1022 (1022 entries; codes 0 and 1023 are open-ended). T[1] = 1 LSB, T[k+1] = T[k] +
// (1 + dnl[k]) LSB. A non-zero sum of the DNL moves T[1023], i.e. appears as a gain error.
// Throws if an entry is < -1 (a width below zero is not a converter).
std::vector<int32_t> adc_transitions_from_dnl(const std::vector<double>& dnl_lsb, double vref_v);
// Transition levels (Q27) from an INL profile: inl_lsb[k-1] = T[k]/LSB - k, k = 1..1023.
// Throws if the resulting levels decrease.
std::vector<int32_t> adc_transitions_from_inl(const std::vector<double>& inl_lsb, double vref_v);
// INL bow: peak_lsb * sin(pi * (k - 1) / 1022), k = 1..1023 (1023 entries), zero at T[1] and
// T[1023] (the endpoint-corrected INL the datasheet defines).
std::vector<double> adc_inl_bow(double peak_lsb);
// Random DNL profile (1022 entries) with mean exactly 0 and rms exactly rms_lsb: differences of
// independent transition errors (each level jitters around its ideal place, so the INL stays
// bounded instead of random-walking), then centred and scaled. Deterministic for a seed.
// rms_lsb in [0, 0.2]: the Irwin-Hall noise is bounded (|DNL| <= 4.9 rms before scaling), so
// every width stays > 0.
std::vector<double> adc_random_dnl(double rms_lsb, uint64_t seed);
// DNL (1022 entries, LSB) and endpoint-corrected INL (1023 entries, LSB) of a transition table.
std::vector<double> adc_dnl_of(const std::vector<int32_t>& transitions_q27);
std::vector<double> adc_inl_of(const std::vector<int32_t>& transitions_q27);

// A preset matching the datasheet's accuracy envelope (§26.1 Features: +-2 LSB absolute
// accuracy, 0.5-1 LSB INL; see docs/dsp/adc.md for the sources): offset +0.75 LSB,
// gain error +0.5 LSB at full scale, INL bow -0.5 LSB, random DNL rms 0.08 LSB (|DNL| max about
// 0.25 LSB), noise 0.5 LSB (an assumption: the datasheet gives no noise figure). Every level
// stays within 2 LSB of the ideal one (tested).
AdcParams adc_datasheet_typical(uint64_t seed = 1);

class Adc {
 public:
  explicit Adc(const AdcParams& p);

  // Restart the noise generator; levels are unchanged.
  void reset();

  // One conversion of a Q27 voltage held by the sample-and-hold.
  uint16_t convert(int32_t v_q27) {
    int64_t v = v_q27;
    if (noise_sigma_q16_ != 0) v += rng_.gauss_scaled(noise_sigma_q16_);
    ++conversions_;
    uint32_t code = 0;
    for (uint32_t bit = kAdcCodes >> 1; bit != 0; bit >>= 1) {
      const uint32_t trial = code | bit;
      if (v >= t_[trial]) code = trial;
    }
    return static_cast<uint16_t>(code);
  }
  uint16_t process(int32_t v_q27) { return convert(v_q27); }

  // The transition levels in use, T[0..1023] with T[0] = INT32_MIN (unused: code >= 0 always).
  const std::array<int32_t, kAdcCodes>& coeffs() const { return t_; }
  // Noise sigma in Q16 of Q27 units (0 when noiseless).
  int64_t noise_sigma_q16() const { return noise_sigma_q16_; }
  uint64_t conversions() const { return conversions_; }
  const AdcParams& params() const { return p_; }

  void digest(Digest& d) const;

 private:
  AdcParams p_;
  std::array<int32_t, kAdcCodes> t_;
  int64_t noise_sigma_q16_;
  prng::Xoshiro256ss rng_;
  uint64_t conversions_;
};

// ---------------------------------------------------------------------------------------------
// Multiplexer schedule: Timer1 compare triggers a conversion at the start of every slot (ADC auto
// trigger, datasheet §26.4); the sample-and-hold closes 2 ADC clocks after the trigger; the mux
// steps through a round of slots (channel index or idle), rounds repeat to fill the frame.
// ---------------------------------------------------------------------------------------------

static const int kAdcIdle = -1;

// Auto-triggered conversion time (Table 26-1: 13.5 ADC clocks; 13 for a normal conversion,
// 25 for the first one after ADEN, which the firmware performs once at start-up).
static const uint32_t kAdcAutoConversionClocksX2 = 27;  // 13.5 clocks, in half clocks
static const uint32_t kAdcNormalConversionClocks = 13;
static const uint32_t kAdcFirstConversionClocks = 25;

struct AdcScheduleParams {
  // CPU clock, Hz, and ADC prescaler (2..128, power of two): 16 MHz / 128 = 125 kHz. The ADC
  // clock must be 50..200 kHz for 10-bit resolution (datasheet §26.4).
  uint32_t f_cpu_hz = 16000000;
  uint32_t prescaler = 128;
  // Slot (trigger) period, in samples at kFs: 50 = 125 us (Timer1 compare at 8 kHz). Must be at
  // least the auto-triggered conversion time (13.5 ADC clocks = 108 us at 125 kHz).
  uint32_t slot_samples = 50;
  // The round of slots: channel index (< num_channels) or kAdcIdle. Default: channels 0..5
  // (ch = 3 * carrier + photodiode, so the three photodiodes of a carrier are adjacent slots),
  // then 2 idle slots.
  std::vector<int> round = {0, 1, 2, 3, 4, 5, kAdcIdle, kAdcIdle};
  uint32_t num_channels = 6;
  // Rounds per frame: 10 rounds x 8 slots x 50 samples = 4000 = frame_samples.
  uint32_t rounds_per_frame = 10;
  uint32_t frame_samples = kSamplesPerFrame;
  // Sample-and-hold delay after the trigger, ADC clocks (§26.4: 2 for auto-triggered
  // conversions). Converted to whole samples: round(2 * 128 / 16 MHz / 2.5 us) = round(6.4) = 6
  // samples = 15 us, i.e. 1 us early (the 3 CPU clocks of trigger synchronisation, 0.19 us, are
  // below the rounding too).
  uint32_t sh_delay_adc_clocks = 2;
};

struct AdcSampleInstant {
  uint32_t sample;  // index within the frame, 0..frame_samples-1
  int channel;
};

class AdcSchedule {
 public:
  explicit AdcSchedule(const AdcScheduleParams& p);

  // Channel whose sample-and-hold closes at sample n (any n: taken modulo the frame), or
  // kAdcIdle if no conversion samples at n.
  int channel_at(uint64_t n) const {
    const uint32_t s = static_cast<uint32_t>(n % p_.frame_samples);
    if (s % p_.slot_samples != sh_offset_) return kAdcIdle;
    return p_.round[(s / p_.slot_samples) % p_.round.size()];
  }
  bool samples_at(uint64_t n) const { return channel_at(n) != kAdcIdle; }

  // Every conversion of one frame, in time order.
  const std::vector<AdcSampleInstant>& frame() const { return frame_; }
  // Sample-and-hold offset within a slot, samples.
  uint32_t sh_offset_samples() const { return sh_offset_; }
  uint32_t slot_samples() const { return p_.slot_samples; }
  // Conversions per channel per frame.
  uint32_t samples_per_channel(int channel) const;
  const AdcScheduleParams& params() const { return p_; }

 private:
  AdcScheduleParams p_;
  uint32_t sh_offset_;
  std::vector<AdcSampleInstant> frame_;
};

// The ADC and its schedule together: call process() every sample with the current voltage of
// every channel; a conversion happens when the schedule says so (the sample-and-hold instant;
// the result becomes readable 13.5 ADC clocks later in the hardware, which the firmware model
// does not need to see). Conversions use one shared Adc (one converter, one noise stream).
class AdcSampler {
 public:
  AdcSampler(const AdcParams& adc, const AdcScheduleParams& schedule);
  void reset();
  // v_q27[c] for c < num_channels. Returns the channel converted at sample n, or kAdcIdle.
  int process(uint64_t n, const int32_t* v_q27) {
    const int ch = schedule_.channel_at(n);
    if (ch == kAdcIdle) return kAdcIdle;
    last_[static_cast<std::size_t>(ch)] = adc_.convert(v_q27[ch]);
    return ch;
  }
  uint16_t code(int channel) const { return last_[static_cast<std::size_t>(channel)]; }
  const Adc& adc() const { return adc_; }
  const AdcSchedule& schedule() const { return schedule_; }
  void digest(Digest& d) const;

 private:
  Adc adc_;
  AdcSchedule schedule_;
  std::vector<uint16_t> last_;
};

}  // namespace hc

#endif  // HC_DSP_ADC_HPP
