#include "dsp/adc_ref.hpp"

#include <algorithm>
#include <cmath>

namespace hc {

AdcRef::AdcRef(const AdcParams& p)
    : p_(p),
      lsb_v_(0.0),
      t_v_(),
      rng_(p.seed, p.stream ^ 0x5EF0ull),
      have_spare_(false),
      spare_(0.0) {
  const Adc validate(p);  // the same parameter checks and messages as the bit-exact block
  (void)validate;
  lsb_v_ = p.vref_v / kAdcCodes;
  for (int32_t t : p.transitions_q27) t_v_.push_back(volts_from_q27(t));
}

void AdcRef::reset() {
  rng_.reseed(p_.seed, p_.stream ^ 0x5EF0ull);
  have_spare_ = false;
}

double AdcRef::gauss() {
  if (have_spare_) {
    have_spare_ = false;
    return spare_;
  }
  // Uniforms in (0, 1]: 53-bit mantissas, never 0 so log() is finite.
  const double u1 = (static_cast<double>(rng_.next() >> 11) + 1.0) / 9007199254740992.0;
  const double u2 = static_cast<double>(rng_.next() >> 11) / 9007199254740992.0;
  const double r = std::sqrt(-2.0 * std::log(u1));
  const double a = 6.283185307179586 * u2;
  spare_ = r * std::sin(a);
  have_spare_ = true;
  return r * std::cos(a);
}

double AdcRef::code_real(double v_volts) const {
  return (v_volts + p_.offset_lsb * lsb_v_) * (1.0 + p_.gain_error) * kAdcCodes / p_.vref_v;
}

int AdcRef::convert(double v_volts) {
  double v = v_volts;
  if (p_.noise_lsb > 0.0) v += p_.noise_lsb * lsb_v_ * gauss();
  if (t_v_.empty()) {
    const double c = std::floor(code_real(v));
    return static_cast<int>(std::min(1023.0, std::max(0.0, c)));
  }
  const double x = (v + p_.offset_lsb * lsb_v_) * (1.0 + p_.gain_error);
  // Number of levels <= x.
  return static_cast<int>(std::upper_bound(t_v_.begin(), t_v_.end(), x) - t_v_.begin());
}

}  // namespace hc
