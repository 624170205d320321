#include "dsp/lockin_ref.hpp"

#include <cmath>

namespace hc {

LockinRef::LockinRef(const LockinParams& p) : p_(p) {
  Lockin validate(p);  // throws std::invalid_argument naming the parameter
  (void)validate;
  const double g = std::tan(M_PI * p.lpf_hz / kFs);
  const double k = 1.0 / kLockinLpfQ;
  const double d = 1.0 / (1.0 + g * (g + k));
  b1_ = g * (g + k) * d;
  a2_ = g * d;
  a3_ = g * g * d;
}

double LockinRef::process(double v, int32_t ref_square, int16_t ref_sin_q15) {
  double m;
  if (p_.mixer == MixerKind::Sine) {
    m = v * ref_sin_q15 / 32767.0;
  } else {
    m = ref_square < 0 ? -v : v;
    if (p_.mixer == MixerKind::Square) {
      const int s = ref_sin_q15, d = s - prev_sin_, ad = d < 0 ? -d : d;
      prev_sin_ = s;
      if (2 * (s < 0 ? -s : s) < ad) m = v * 2.0 * s / ad;
    }
  }
  const double v3 = m - s2_;
  const double v1 = s1_ - b1_ * s1_ + a2_ * v3;
  const double v2 = s2_ + a2_ * s1_ + a3_ * v3;
  s1_ = 2 * v1 - s1_;
  s2_ = 2 * v2 - s2_;
  const double o = v2 * p_.gain;
  return o < p_.rail_lo_v ? p_.rail_lo_v : (o > p_.rail_hi_v ? p_.rail_hi_v : o);
}

std::complex<double> LockinRef::prototype(double f_hz, double fc_hz) {
  const double w0 = 2 * M_PI * fc_hz;
  const std::complex<double> s(0.0, 2 * M_PI * f_hz);
  return w0 * w0 / (s * s + (w0 / kLockinLpfQ) * s + w0 * w0);
}

}  // namespace hc
