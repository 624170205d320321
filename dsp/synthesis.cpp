#include "dsp/synthesis.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "dsp/fixed.hpp"

namespace hc {

namespace {

const uint64_t kNyquistMhz = static_cast<uint64_t>(kFs) * 1000u / 2u;
const double kElectronCharge = 1.602176634e-19;  // C
const double kBoltzmann = 1.380649e-23;          // J/K

[[noreturn]] void bad(const std::string& name, const std::string& rule, const std::string& got) {
  throw std::invalid_argument("synthesis." + name + " must be " + rule + ", got " + got);
}

void check_freq(const std::string& name, uint64_t f_mhz) {
  if (f_mhz == 0 || f_mhz >= kNyquistMhz)
    bad(name, "in (0, " + std::to_string(kNyquistMhz) + ") mHz (below Nyquist kFs/2)",
        std::to_string(f_mhz));
  if (nco::freq_word(f_mhz, kFs) == 0)
    bad(name, "high enough for a non-zero frequency word (>= 1 mHz at 400 kHz)",
        std::to_string(f_mhz));
}

// Length of [a, b) ∩ [lo, hi).
uint64_t overlap(uint64_t a, uint64_t b, uint64_t lo, uint64_t hi) {
  const uint64_t s = a > lo ? a : lo;
  const uint64_t e = b < hi ? b : hi;
  return e > s ? e - s : 0;
}

void check_depth(const std::string& name, int32_t d) {
  if (d < 0 || d > kQ15One) bad(name, "in [0, 32768] (Q15)", std::to_string(d));
}

void check_finite_range(const std::string& name, double v, double lo, double hi) {
  if (!(std::isfinite(v) && v >= lo && v <= hi))
    bad(name, "in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]", std::to_string(v));
}

int64_t pwm_level_q30(int32_t depth_q15, uint64_t fraction_2p32) {
  // 2 * depth * fraction in Q30 = depth_q15 * fraction / 2^16, rounded (product < 2^48).
  return fx::shr_round(static_cast<int64_t>(depth_q15) * static_cast<int64_t>(fraction_2p32), 16);
}

// floor(a / b) for b > 0.
int64_t floor_div(int64_t a, int64_t b) {
  int64_t q = a / b;
  if ((a % b != 0) && (a < 0)) --q;
  return q;
}

}  // namespace

int64_t led_area_fraction_q30(uint32_t phase, uint32_t w, uint32_t thr) {
  // Unrolled coordinates: the interval [a, a + w) with a < 2^32 meets the on-set
  // [0, thr) u [2^32, 2^32 + thr) (w < 2^31, so at most one wrap).
  const uint64_t a = static_cast<uint32_t>(phase - (w >> 1));
  const uint64_t b = a + w;
  const uint64_t m = uint64_t{1} << 32;
  const uint64_t ov = overlap(a, b, 0, thr) + overlap(a, b, m, m + thr);
  if (ov == 0) return 0;
  if (ov >= w) return int64_t{1} << 30;
  return static_cast<int64_t>(((ov << 30) + (w >> 1)) / w);
}

void validate(const SynthesisParams& p) {
  for (int k = 0; k < kNumCarriers; ++k) {
    const std::string n = "led[" + std::to_string(k) + "]";
    check_freq(n + ".freq_mhz", p.led[k].freq_mhz);
    if (p.led[k].duty_threshold == 0) bad(n + ".duty_threshold", "> 0", "0");
  }
  if (p.dark_pa < 0 || p.dark_pa > kSynthesisMaxDarkPa)
    bad("dark_pa", "in [0, " + std::to_string(kSynthesisMaxDarkPa) + "] pA",
        std::to_string(p.dark_pa));

  const FlickerParams& f = p.flicker;
  check_depth("flicker.depth_q15", f.depth_q15);
  if (f.harmonics_q15.size() > static_cast<size_t>(kMaxFlickerHarmonics))
    bad("flicker.harmonics_q15", "at most " + std::to_string(kMaxFlickerHarmonics) + " entries",
        std::to_string(f.harmonics_q15.size()));
  int64_t harm_abs_sum = 0;
  for (size_t h = 0; h < f.harmonics_q15.size(); ++h) {
    const int32_t a = f.harmonics_q15[h];
    if (a < -kQ15One || a > kQ15One)
      bad("flicker.harmonics_q15[" + std::to_string(h) + "]", "in [-32768, 32768] (Q15)",
          std::to_string(a));
    harm_abs_sum += a < 0 ? -static_cast<int64_t>(a) : a;
  }
  if (f.depth_q15 > 0) {
    if (f.mains_mhz == 0) bad("flicker.mains_mhz", "> 0", "0");
    const uint64_t top = 2u * f.mains_mhz * (f.harmonics_q15.empty() ? 1u : f.harmonics_q15.size());
    if (top >= kNyquistMhz)
      bad("flicker.mains_mhz", "such that its highest flicker harmonic is below Nyquist",
          std::to_string(f.mains_mhz));
  }
  check_depth("ballast.depth_q15", p.ballast.depth_q15);
  check_freq("ballast.freq_mhz", p.ballast.freq_mhz);
  check_depth("pwm.depth_q15", p.pwm.depth_q15);
  check_freq("pwm.freq_mhz", p.pwm.freq_mhz);
  if (p.pwm.duty_threshold == 0) bad("pwm.duty_threshold", "> 0", "0");

  // Peak modulation (Q30) must not exceed 1, or the ambient light would go negative.
  const int64_t on = pwm_level_q30(p.pwm.depth_q15, (uint64_t{1} << 32) - p.pwm.duty_threshold);
  const int64_t off = pwm_level_q30(p.pwm.depth_q15, p.pwm.duty_threshold);
  const int64_t peak = static_cast<int64_t>(f.depth_q15) * harm_abs_sum +
                       static_cast<int64_t>(p.ballast.depth_q15) * kQ15One + (on > off ? on : off);
  if (peak > (int64_t{1} << 30))
    bad("ambient modulation (flicker.depth_q15 * sum|harmonics| + ballast.depth_q15 + pwm peak)",
        "<= 1.0 so that the ambient light stays >= 0", std::to_string(double(peak) / 1073741824.0));

  const NoiseParams& z = p.noise;
  check_finite_range("noise.temperature_k", z.temperature_k, 0.0, 1000.0);
  check_finite_range("noise.rf_ohm", z.rf_ohm, 1e3, 1e12);
  check_finite_range("noise.amp_floor_pa_rthz", z.amp_floor_pa_rthz, 0.0, 50.0);
}

Synthesis::Synthesis(const SynthesisParams& p) : p_(p) {
  validate(p_);
  for (int k = 0; k < kNumCarriers; ++k) {
    c_.led_word[k] = nco::freq_word(p_.led[k].freq_mhz, kFs);
    c_.led_threshold[k] = p_.led[k].duty_threshold;
  }
  c_.flicker_word = nco::freq_word(2u * p_.flicker.mains_mhz, kFs);
  c_.ballast_word = nco::freq_word(p_.ballast.freq_mhz, kFs);
  c_.pwm_word = nco::freq_word(p_.pwm.freq_mhz, kFs);
  c_.pwm_threshold = p_.pwm.duty_threshold;
  c_.pwm_on_q30 = pwm_level_q30(p_.pwm.depth_q15, (uint64_t{1} << 32) - p_.pwm.duty_threshold);
  c_.pwm_off_q30 = -pwm_level_q30(p_.pwm.depth_q15, p_.pwm.duty_threshold);

  // Variance per sample in pA^2: q * I * fs (shot, 2qI over fs/2) + S_floor * fs / 2.
  const double two_p32 = 4294967296.0;
  c_.k_shot_q32 = std::llround(kElectronCharge * kFs * 1e12 * two_p32);
  const double s_floor_pa2_hz = 4.0 * kBoltzmann * p_.noise.temperature_k / p_.noise.rf_ohm * 1e24 +
                                p_.noise.amp_floor_pa_rthz * p_.noise.amp_floor_pa_rthz;
  c_.floor_q32 = std::llround(s_floor_pa2_hz * (kFs / 2.0) * two_p32);

  n_harm_ = static_cast<int>(p_.flicker.harmonics_q15.size());
  for (int h = 0; h < kMaxFlickerHarmonics; ++h)
    harm_q15_[h] = h < n_harm_ ? p_.flicker.harmonics_q15[static_cast<size_t>(h)] : 0;
  reset();
}

void Synthesis::reset() {
  for (int k = 0; k < kNumCarriers; ++k) led_[k] = nco::Nco(c_.led_word[k], p_.led[k].phase0);
  flicker_ = nco::Nco(c_.flicker_word, p_.flicker.phase0);
  ballast_ = nco::Nco(c_.ballast_word, p_.ballast.phase0);
  pwm_ = nco::Nco(c_.pwm_word, p_.pwm.phase0);
  for (int pd = 0; pd < kNumPhotodiodes; ++pd)
    rng_[pd].reseed(p_.noise.seed, static_cast<uint64_t>(pd));
  have_start_ = false;
  have_end_ = false;
  m_ = 0;
  n_ = 0;
  start_ = SynthesisPoint{};
  end_ = SynthesisPoint{};
  for (int pd = 0; pd < kNumPhotodiodes; ++pd) {
    for (int k = 0; k < kNumCarriers; ++k) env_[pd][k] = Interp{};
    amb_[pd] = Interp{};
    for (int s = 0; s < 4; ++s) sigma_q16_[pd][s] = 0;
  }
}

int64_t Synthesis::sigma_q16_for(int64_t i_pa) const {
  // k_shot_q32 < 2^29 and i_pa < 2^31: the sum stays below 2^61.
  const int64_t var_q32 = c_.k_shot_q32 * i_pa + c_.floor_q32;
  return static_cast<int64_t>(fx::isqrt64(static_cast<uint64_t>(var_q32)));
}

void Synthesis::interp_start(Interp& s, int32_t a, int32_t b) {
  const int64_t diff = static_cast<int64_t>(b) - a;
  const int64_t n = kSamplesPerEnvelope;
  s.base = a;
  s.dq = floor_div(diff, n);
  s.dr = static_cast<int32_t>(diff - s.dq * n);
  s.q = 0;
  s.r = static_cast<int32_t>(n / 2);  // the +200 of round half up
}

void Synthesis::interp_step(Interp& s) {
  s.q += s.dq;
  s.r += s.dr;
  if (s.r >= static_cast<int32_t>(kSamplesPerEnvelope)) {
    s.r -= static_cast<int32_t>(kSamplesPerEnvelope);
    ++s.q;
  }
}

void Synthesis::push(const SynthesisPoint& pt) {
  for (int pd = 0; pd < kNumPhotodiodes; ++pd) {
    for (int k = 0; k < kNumCarriers; ++k) {
      const int32_t v = pt.env[pd][k];
      if (v < 0 || v > kSynthesisMaxPointPa)
        bad("point.env[" + std::to_string(pd) + "][" + std::to_string(k) + "]",
            "in [0, " + std::to_string(kSynthesisMaxPointPa) + "] pA", std::to_string(v));
    }
    const int32_t a = pt.ambient[pd];
    if (a < 0 || a > kSynthesisMaxPointPa)
      bad("point.ambient[" + std::to_string(pd) + "]",
          "in [0, " + std::to_string(kSynthesisMaxPointPa) + "] pA", std::to_string(a));
  }
  if (!have_start_) {
    start_ = pt;
    have_start_ = true;
    return;
  }
  if (have_end_)
    throw std::logic_error("synthesis: push() while the segment's end point is already known");
  end_ = pt;
  have_end_ = true;
  for (int pd = 0; pd < kNumPhotodiodes; ++pd) {
    for (int k = 0; k < kNumCarriers; ++k)
      interp_start(env_[pd][k], start_.env[pd][k], pt.env[pd][k]);
    interp_start(amb_[pd], start_.ambient[pd], pt.ambient[pd]);
    // Shot noise follows the instantaneous current: one sigma per LED on/off combination.
    for (unsigned mask = 0; mask < 4; ++mask) {
      int64_t i = static_cast<int64_t>(p_.dark_pa) + start_.ambient[pd];
      if (mask & 1u) i += start_.env[pd][0];
      if (mask & 2u) i += start_.env[pd][1];
      sigma_q16_[pd][mask] = sigma_q16_for(i);
    }
  }
}

void Synthesis::process(int32_t i_pd[kNumPhotodiodes]) {
  if (!have_end_)
    throw std::logic_error("synthesis: process() before the segment's end point was pushed");
  // LED gates: naive (on/off at the sample instant) or the area-sampled on-fraction in Q30.
  bool on[kNumCarriers];
  int64_t frac_q30[kNumCarriers];
  for (int k = 0; k < kNumCarriers; ++k) {
    const uint32_t ph = led_[k].step();
    if (p_.led[k].area_sampled) {
      frac_q30[k] = led_area_fraction_q30(ph, c_.led_word[k], c_.led_threshold[k]);
      on[k] = frac_q30[k] >= (int64_t{1} << 29);
    } else {
      on[k] = ph < c_.led_threshold[k];
      frac_q30[k] = on[k] ? int64_t{1} << 30 : 0;
    }
  }

  int64_t mod_q30 = 0;
  if (p_.flicker.depth_q15 != 0) {
    const uint32_t ph = flicker_.step();
    int64_t s = 0;  // Q30, |s| < 8 * 2^30
    for (int h = 0; h < n_harm_; ++h)
      s += static_cast<int64_t>(harm_q15_[h]) * nco::sin_q15(ph * static_cast<uint32_t>(h + 1));
    mod_q30 += fx::shr_round(s * p_.flicker.depth_q15, 15);
  }
  if (p_.ballast.depth_q15 != 0)
    mod_q30 += static_cast<int64_t>(p_.ballast.depth_q15) * nco::sin_q15(ballast_.step());
  if (p_.pwm.depth_q15 != 0)
    mod_q30 += pwm_.step() < c_.pwm_threshold ? c_.pwm_on_q30 : c_.pwm_off_q30;

  const unsigned mask = (on[0] ? 1u : 0u) | (on[1] ? 2u : 0u);
  for (int pd = 0; pd < kNumPhotodiodes; ++pd) {
    int64_t i = p_.dark_pa;
    for (int k = 0; k < kNumCarriers; ++k) {
      const int64_t e = env_[pd][k].base + env_[pd][k].q;
      if (frac_q30[k] == (int64_t{1} << 30))
        i += e;
      else if (frac_q30[k] != 0)
        i += fx::shr_round(e * frac_q30[k], 30);  // e < 2^29: product < 2^59
    }
    const int64_t a = amb_[pd].base + amb_[pd].q;
    i += a + fx::shr_round(a * mod_q30, 30);
    if (p_.noise.enabled) i += rng_[pd].gauss_scaled(sigma_q16_[pd][mask]);
    i_pd[pd] = fx::sat32(i);
    interp_step(env_[pd][0]);
    interp_step(env_[pd][1]);
    interp_step(amb_[pd]);
  }
  ++n_;
  if (++m_ == kSamplesPerEnvelope) {
    m_ = 0;
    start_ = end_;
    have_end_ = false;
  }
}

void Synthesis::process_block(int32_t (*out)[kNumPhotodiodes], size_t n) {
  for (size_t j = 0; j < n; ++j) process(out[j]);
}

void Synthesis::digest(Digest& d) const {
  for (int k = 0; k < kNumCarriers; ++k) d.u32(led_[k].phase);
  d.u32(flicker_.phase);
  d.u32(ballast_.phase);
  d.u32(pwm_.phase);
  d.byte(have_start_ ? 1 : 0);
  d.byte(have_end_ ? 1 : 0);
  d.u32(m_);
  d.u64(n_);
  const SynthesisPoint* pts[2] = {&start_, &end_};
  for (const SynthesisPoint* s : pts) {
    for (int pd = 0; pd < kNumPhotodiodes; ++pd) {
      for (int k = 0; k < kNumCarriers; ++k) d.i32(s->env[pd][k]);
      d.i32(s->ambient[pd]);
    }
  }
  for (int pd = 0; pd < kNumPhotodiodes; ++pd) {
    const Interp* in[3] = {&env_[pd][0], &env_[pd][1], &amb_[pd]};
    for (const Interp* s : in) {
      d.i32(s->base);
      d.i64(s->q);
      d.i32(s->r);
      d.i64(s->dq);
      d.i32(s->dr);
    }
    for (int s = 0; s < 4; ++s) d.i64(sigma_q16_[pd][s]);
    if (p_.noise.enabled) {
      const uint64_t* st = rng_[pd].state();
      for (int w = 0; w < 4; ++w) d.u64(st[w]);
    }
  }
}

}  // namespace hc
