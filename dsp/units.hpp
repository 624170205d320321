// Rates and units shared by every block of the chain (docs/dsp.md, "Conventions").
#ifndef HC_DSP_UNITS_HPP
#define HC_DSP_UNITS_HPP

#include <stdint.h>

namespace hc {

// Simulation rate of the analog twin: 400 kHz (see docs/dsp.md for why).
static const uint32_t kFs = 400000;
// One 100 Hz output frame.
static const uint32_t kSamplesPerFrame = 4000;
// Stimulus envelopes are stored at 1 kHz and linearly interpolated.
static const uint32_t kSamplesPerEnvelope = 400;

// Voltages are int32 Q4.27: 1 V = 2^27.
static const unsigned kVoltFracBits = 27;
static const int32_t kOneVolt = int32_t{1} << kVoltFracBits;

// Conversions for design code and tests (never used inside a bit-exact process path).
inline double volts_from_q27(int32_t v) {
  return static_cast<double>(v) / kOneVolt;
}
inline int32_t q27_from_volts(double v) {
  const double s = v * kOneVolt;
  return static_cast<int32_t>(s >= 0 ? s + 0.5 : s - 0.5);
}

}  // namespace hc

#endif  // HC_DSP_UNITS_HPP
