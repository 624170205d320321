#include "dsp/synthesis_ref.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace hc {

namespace {

const double kTwoP32 = 4294967296.0;
const double kTwoPi = 6.283185307179586476925286766559;

// Advance a phase in turns; exact for multiples of 2^-32 (see the header).
double advance(double& ph, double inc) {
  const double p = ph;
  ph += inc;
  if (ph >= 1.0) ph -= 1.0;
  return p;
}

}  // namespace

SynthesisRef::SynthesisRef(const SynthesisParams& p) : p_(p) {
  validate(p_);
  for (int k = 0; k < kNumCarriers; ++k) {
    led_inc_[k] = nco::freq_word(p_.led[k].freq_mhz, kFs) / kTwoP32;
    led_thr_[k] = p_.led[k].duty_threshold / kTwoP32;
  }
  flicker_inc_ = nco::freq_word(2u * p_.flicker.mains_mhz, kFs) / kTwoP32;
  ballast_inc_ = nco::freq_word(p_.ballast.freq_mhz, kFs) / kTwoP32;
  pwm_inc_ = nco::freq_word(p_.pwm.freq_mhz, kFs) / kTwoP32;
  pwm_thr_ = p_.pwm.duty_threshold / kTwoP32;
  s_floor_ = 4.0 * 1.380649e-23 * p_.noise.temperature_k / p_.noise.rf_ohm * 1e24 +
             p_.noise.amp_floor_pa_rthz * p_.noise.amp_floor_pa_rthz;
  reset();
}

void SynthesisRef::reset() {
  for (int k = 0; k < kNumCarriers; ++k) led_ph_[k] = p_.led[k].phase0 / kTwoP32;
  flicker_ph_ = p_.flicker.phase0 / kTwoP32;
  ballast_ph_ = p_.ballast.phase0 / kTwoP32;
  pwm_ph_ = p_.pwm.phase0 / kTwoP32;
  have_start_ = have_end_ = false;
  m_ = 0;
  start_ = end_ = SynthesisPoint{};
  last_mod_ = 0;
}

void SynthesisRef::push(const SynthesisPoint& pt) {
  if (!have_start_) {
    start_ = pt;
    have_start_ = true;
    return;
  }
  if (have_end_)
    throw std::logic_error("synthesis_ref: push() while the segment's end point is already known");
  end_ = pt;
  have_end_ = true;
}

void SynthesisRef::process(double i_pd[kNumPhotodiodes]) {
  if (!have_end_)
    throw std::logic_error("synthesis_ref: process() before the segment's end point was pushed");
  double gate[kNumCarriers];
  for (int k = 0; k < kNumCarriers; ++k) {
    const double ph = advance(led_ph_[k], led_inc_[k]);
    if (p_.led[k].area_sampled) {
      // On-fraction of [ph - w/2, ph + w/2) (w/2 floored in 2^-32 units, as the model does).
      double a = ph - std::floor(led_inc_[k] * kTwoP32 / 2) / kTwoP32;
      if (a < 0) a += 1.0;
      const double b = a + led_inc_[k];
      const double ov = std::max(0.0, std::min(b, led_thr_[k]) - a) +
                        std::max(0.0, std::min(b, 1.0 + led_thr_[k]) - std::max(a, 1.0));
      gate[k] = ov / led_inc_[k];
    } else {
      gate[k] = ph < led_thr_[k] ? 1.0 : 0.0;
    }
  }
  double mod = 0;
  if (p_.flicker.depth_q15 != 0) {
    const double ph = advance(flicker_ph_, flicker_inc_);
    double s = 0;
    for (size_t h = 0; h < p_.flicker.harmonics_q15.size(); ++h)
      s += p_.flicker.harmonics_q15[h] / 32768.0 * std::sin(kTwoPi * double(h + 1) * ph);
    mod += p_.flicker.depth_q15 / 32768.0 * s;
  }
  if (p_.ballast.depth_q15 != 0)
    mod += p_.ballast.depth_q15 / 32768.0 * std::sin(kTwoPi * advance(ballast_ph_, ballast_inc_));
  if (p_.pwm.depth_q15 != 0) {
    const double d = p_.pwm.depth_q15 / 32768.0;
    mod += advance(pwm_ph_, pwm_inc_) < pwm_thr_ ? 2.0 * d * (1.0 - pwm_thr_) : -2.0 * d * pwm_thr_;
  }
  last_mod_ = mod;
  const double t = double(m_) / kSamplesPerEnvelope;
  for (int pd = 0; pd < kNumPhotodiodes; ++pd) {
    double i = p_.dark_pa;
    for (int k = 0; k < kNumCarriers; ++k)
      i += gate[k] * (start_.env[pd][k] + (double(end_.env[pd][k]) - start_.env[pd][k]) * t);
    const double a = start_.ambient[pd] + (double(end_.ambient[pd]) - start_.ambient[pd]) * t;
    i_pd[pd] = i + a * (1.0 + mod);
  }
  if (++m_ == kSamplesPerEnvelope) {
    m_ = 0;
    start_ = end_;
    have_end_ = false;
  }
}

double SynthesisRef::sigma_pa(double i_pa) const {
  return std::sqrt(1.602176634e-19 * i_pa * 1e12 * kFs + s_floor_ * (kFs / 2.0));
}

}  // namespace hc
