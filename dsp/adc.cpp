// Construction of the ADC transition levels and of the multiplexer schedule (dsp/adc.hpp).
#include "dsp/adc.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace hc {

namespace {

[[noreturn]] void bad(const std::string& name, const std::string& rule, double got) {
  std::ostringstream s;
  s << name << " must be " << rule << ", got " << got;
  throw std::invalid_argument(s.str());
}

void check_vref(const char* name, double vref_v) {
  if (!(vref_v > 0.0) || !(vref_v <= 15.0)) bad(name, "in (0, 15] V", vref_v);
}

// ceil(k * vref * 2^27 / 1024) exactly: vref = m * 2^e with an integer 53-bit mantissa m, so the
// product k * m (< 2^63) is exact in uint64 and only the final power-of-two scaling rounds.
int32_t ideal_level_q27(uint32_t k, double vref_v) {
  int e = 0;
  const double f = std::frexp(vref_v, &e);  // vref = f * 2^e, f in [0.5, 1)
  const uint64_t m = static_cast<uint64_t>(std::ldexp(f, 53));
  const uint64_t prod = static_cast<uint64_t>(k) * m;
  // value = prod * 2^(e - 53 + 27 - 10)
  const int sh = e - 53 + 17;
  uint64_t q = 0;
  if (sh >= 0) {
    q = prod << sh;  // only for vref >= 2^36: excluded by check_vref
  } else {
    const unsigned n = static_cast<unsigned>(-sh);
    q = n >= 64 ? (prod != 0 ? 1 : 0) : (prod >> n) + ((prod & ((uint64_t{1} << n) - 1)) != 0);
  }
  return static_cast<int32_t>(q);  // <= 1023 * 15 V * 2^17 < 2^31
}

int32_t sat_level(double x) {
  const double c = std::ceil(x);
  if (c >= 2147483647.0) return fx::kInt32Max;
  if (c <= -2147483648.0) return fx::kInt32Min;
  return static_cast<int32_t>(c);
}

}  // namespace

std::vector<int32_t> adc_transitions_from_dnl(const std::vector<double>& dnl_lsb, double vref_v) {
  check_vref("adc.vref_v", vref_v);
  if (dnl_lsb.size() != kAdcTransitions - 1) {
    bad("adc.dnl_lsb.size()", "1022", static_cast<double>(dnl_lsb.size()));
  }
  const double lsb = adc_lsb_q27(vref_v);
  std::vector<int32_t> t(kAdcTransitions);
  double level = 1.0;  // T[1] in LSB
  t[0] = sat_level(level * lsb);
  for (uint32_t k = 1; k < kAdcTransitions; ++k) {
    const double d = dnl_lsb[k - 1];
    if (!(d >= -1.0)) bad("adc.dnl_lsb[" + std::to_string(k - 1) + "]", ">= -1", d);
    level += 1.0 + d;
    t[k] = sat_level(level * lsb);
  }
  return t;
}

std::vector<int32_t> adc_transitions_from_inl(const std::vector<double>& inl_lsb, double vref_v) {
  check_vref("adc.vref_v", vref_v);
  if (inl_lsb.size() != kAdcTransitions) {
    bad("adc.inl_lsb.size()", "1023", static_cast<double>(inl_lsb.size()));
  }
  const double lsb = adc_lsb_q27(vref_v);
  std::vector<int32_t> t(kAdcTransitions);
  for (uint32_t k = 1; k <= kAdcTransitions; ++k) {
    t[k - 1] = sat_level((k + inl_lsb[k - 1]) * lsb);
    if (k > 1 && t[k - 1] < t[k - 2]) {
      bad("adc.inl_lsb[" + std::to_string(k - 1) + "]", "such that the levels do not decrease",
          inl_lsb[k - 1]);
    }
  }
  return t;
}

std::vector<double> adc_inl_bow(double peak_lsb) {
  const double pi = 3.14159265358979323846;
  std::vector<double> inl(kAdcTransitions);
  for (uint32_t k = 1; k <= kAdcTransitions; ++k) {
    inl[k - 1] = peak_lsb * std::sin(pi * (k - 1) / (kAdcTransitions - 1));
  }
  return inl;
}

std::vector<double> adc_random_dnl(double rms_lsb, uint64_t seed) {
  if (!(rms_lsb >= 0.0) || !(rms_lsb <= 0.2)) bad("adc.dnl_rms_lsb", "in [0, 0.2] LSB", rms_lsb);
  const uint32_t n = kAdcTransitions - 1;
  std::vector<double> dnl(n, 0.0);
  if (rms_lsb == 0.0) return dnl;
  prng::Xoshiro256ss rng(seed, 0xAD0D);
  std::vector<double> e(kAdcTransitions);
  for (double& x : e) x = static_cast<double>(rng.gauss_raw());
  double mean = 0.0;
  for (uint32_t k = 0; k < n; ++k) {
    dnl[k] = e[k + 1] - e[k];
    mean += dnl[k];
  }
  mean /= n;
  double ss = 0.0;
  for (double& d : dnl) {
    d -= mean;
    ss += d * d;
  }
  const double scale = rms_lsb / std::sqrt(ss / n);
  for (double& d : dnl) d *= scale;
  return dnl;
}

std::vector<double> adc_dnl_of(const std::vector<int32_t>& t) {
  if (t.size() != kAdcTransitions) bad("adc.transitions.size()", "1023", double(t.size()));
  // Width of code k relative to the average width of codes 1..1022 (IEEE 1241 definition).
  const double avg = (static_cast<double>(t[kAdcTransitions - 1]) - t[0]) / (kAdcTransitions - 1);
  std::vector<double> dnl(kAdcTransitions - 1);
  for (uint32_t k = 0; k + 1 < kAdcTransitions; ++k) {
    dnl[k] = (static_cast<double>(t[k + 1]) - t[k]) / avg - 1.0;
  }
  return dnl;
}

std::vector<double> adc_inl_of(const std::vector<int32_t>& t) {
  if (t.size() != kAdcTransitions) bad("adc.transitions.size()", "1023", double(t.size()));
  // Endpoint fit through T[1] and T[1023] (the datasheet's "after adjusting offset and gain").
  const double t1 = t[0];
  const double avg = (static_cast<double>(t[kAdcTransitions - 1]) - t1) / (kAdcTransitions - 1);
  std::vector<double> inl(kAdcTransitions);
  for (uint32_t k = 0; k < kAdcTransitions; ++k) inl[k] = (t[k] - t1) / avg - k;
  return inl;
}

AdcParams adc_datasheet_typical(uint64_t seed) {
  AdcParams p;
  p.vref_v = kAdcVrefAvcc;
  p.offset_lsb = 0.75;
  p.gain_error = 0.5 / kAdcCodes;
  p.noise_lsb = 0.5;
  p.seed = seed;
  // Signs chosen so the errors add up (levels low everywhere): the envelope, not a best case.
  std::vector<double> inl = adc_inl_bow(-0.5);
  const std::vector<double> dnl = adc_random_dnl(0.08, seed);
  double acc = 0.0;  // INL of the DNL profile, T[1] fixed
  for (uint32_t k = 1; k < kAdcTransitions; ++k) {
    acc += dnl[k - 1];
    inl[k] += acc;
  }
  p.transitions_q27 = adc_transitions_from_inl(inl, p.vref_v);
  return p;
}

Adc::Adc(const AdcParams& p)
    : p_(p), t_(), noise_sigma_q16_(0), rng_(p.seed, p.stream), conversions_(0) {
  check_vref("adc.vref_v", p.vref_v);
  if (!(std::fabs(p.offset_lsb) <= 64.0)) bad("adc.offset_lsb", "in [-64, 64] LSB", p.offset_lsb);
  if (!(std::fabs(p.gain_error) < 0.5)) bad("adc.gain_error", "in (-0.5, 0.5)", p.gain_error);
  if (!(p.noise_lsb >= 0.0) || !(p.noise_lsb <= 8.0)) {
    bad("adc.noise_lsb", "in [0, 8] LSB", p.noise_lsb);
  }
  if (!p.transitions_q27.empty()) {
    if (p.transitions_q27.size() != kAdcTransitions) {
      bad("adc.transitions_q27.size()", "0 or 1023", static_cast<double>(p.transitions_q27.size()));
    }
    for (size_t k = 1; k < kAdcTransitions; ++k) {
      if (p.transitions_q27[k] < p.transitions_q27[k - 1]) {
        bad("adc.transitions_q27[" + std::to_string(k) + "]",
            ">= the previous level (non-decreasing)", p.transitions_q27[k]);
      }
    }
  }
  const double lsb = adc_lsb_q27(p.vref_v);
  const bool ideal_shape = p.transitions_q27.empty();
  t_[0] = fx::kInt32Min;
  for (uint32_t k = 1; k < kAdcCodes; ++k) {
    if (p.offset_lsb == 0.0 && p.gain_error == 0.0) {
      t_[k] = ideal_shape ? ideal_level_q27(k, p.vref_v) : p.transitions_q27[k - 1];
    } else {
      const double t0 = ideal_shape ? k * lsb : static_cast<double>(p.transitions_q27[k - 1]);
      t_[k] = sat_level(t0 / (1.0 + p.gain_error) - p.offset_lsb * lsb);
    }
  }
  noise_sigma_q16_ = static_cast<int64_t>(std::llround(p.noise_lsb * lsb * 65536.0));
  // gauss_scaled needs sigma_q16 < 2^40: 8 LSB at 15 V is 1.03e12 < 2^40 = 1.10e12.
}

void Adc::reset() {
  rng_.reseed(p_.seed, p_.stream);
  conversions_ = 0;
}

void Adc::digest(Digest& d) const {
  for (int i = 0; i < 4; ++i) d.u64(rng_.state()[i]);
  d.u64(conversions_);
}

AdcSchedule::AdcSchedule(const AdcScheduleParams& p) : p_(p), sh_offset_(0), frame_() {
  if (p.f_cpu_hz == 0) bad("adc_schedule.f_cpu_hz", "> 0", 0);
  const uint32_t ps = p.prescaler;
  if (ps < 2 || ps > 128 || (ps & (ps - 1)) != 0) {
    bad("adc_schedule.prescaler", "a power of two in 2..128", ps);
  }
  const uint64_t f_adc = p.f_cpu_hz / ps;
  if (f_adc < 50000 || f_adc > 200000 || p.f_cpu_hz % ps != 0) {
    bad("adc_schedule.prescaler", "such that f_cpu_hz / prescaler is 50..200 kHz",
        static_cast<double>(ps));
  }
  if (p.slot_samples == 0) bad("adc_schedule.slot_samples", "> 0", 0);
  // slot_samples / kFs >= 13.5 * prescaler / f_cpu  <=>  2 * slot * f_cpu >= 27 * ps * kFs.
  const uint64_t lhs = 2ull * p.slot_samples * p.f_cpu_hz;
  const uint64_t rhs = uint64_t{kAdcAutoConversionClocksX2} * ps * kFs;
  if (lhs < rhs) {
    const double min_samples = static_cast<double>(rhs) / (2.0 * p.f_cpu_hz);
    bad("adc_schedule.slot_samples",
        ">= the auto-triggered conversion time (13.5 ADC clocks = " + std::to_string(min_samples) +
            " samples)",
        p.slot_samples);
  }
  if (p.num_channels == 0) bad("adc_schedule.num_channels", "> 0", 0);
  if (p.round.empty()) bad("adc_schedule.round.size()", "> 0", 0);
  for (size_t i = 0; i < p.round.size(); ++i) {
    const int c = p.round[i];
    if (c != kAdcIdle && (c < 0 || static_cast<uint32_t>(c) >= p.num_channels)) {
      bad("adc_schedule.round[" + std::to_string(i) + "]",
          "kAdcIdle (-1) or a channel < num_channels = " + std::to_string(p.num_channels), c);
    }
  }
  if (p.rounds_per_frame == 0) bad("adc_schedule.rounds_per_frame", "> 0", 0);
  const uint64_t used = uint64_t{p.slot_samples} * p.round.size() * p.rounds_per_frame;
  if (p.frame_samples == 0 || used != p.frame_samples) {
    bad("adc_schedule.rounds_per_frame",
        "such that slot_samples * round.size() * rounds_per_frame = frame_samples = " +
            std::to_string(p.frame_samples),
        p.rounds_per_frame);
  }
  // round(sh_clocks * ps * kFs / f_cpu), half up, in integers.
  const uint64_t num = uint64_t{p.sh_delay_adc_clocks} * ps * kFs;
  sh_offset_ = static_cast<uint32_t>((2 * num + p.f_cpu_hz) / (2ull * p.f_cpu_hz));
  if (sh_offset_ >= p.slot_samples) {
    bad("adc_schedule.sh_delay_adc_clocks", "shorter than a slot", p.sh_delay_adc_clocks);
  }
  const uint32_t slots = p.frame_samples / p.slot_samples;
  for (uint32_t s = 0; s < slots; ++s) {
    const int c = p.round[s % p.round.size()];
    if (c != kAdcIdle) frame_.push_back({s * p.slot_samples + sh_offset_, c});
  }
}

uint32_t AdcSchedule::samples_per_channel(int channel) const {
  uint32_t n = 0;
  for (const AdcSampleInstant& s : frame_) n += (s.channel == channel);
  return n;
}

AdcSampler::AdcSampler(const AdcParams& adc, const AdcScheduleParams& schedule)
    : adc_(adc), schedule_(schedule), last_(schedule.num_channels, 0) {}

void AdcSampler::reset() {
  adc_.reset();
  for (uint16_t& c : last_) c = 0;
}

void AdcSampler::digest(Digest& d) const {
  adc_.digest(d);
  for (uint16_t c : last_) d.u32(c);
}

}  // namespace hc
