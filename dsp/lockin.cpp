#include "dsp/lockin.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace hc {

namespace {

[[noreturn]] void bad(const std::string& name, const std::string& rule, double got) {
  std::ostringstream os;
  os << "lockin." << name << " must be " << rule << ", got " << got;
  throw std::invalid_argument(os.str());
}

// c = mant / 2^shift with mant in [2^30, 2^31) (31 significant bits), shift <= max_shift.
LockinCoeff quantise(double c, unsigned max_shift) {
  int e = 0;
  std::frexp(c, &e);   // c = f 2^e, f in [0.5, 1)
  int shift = 31 - e;  // mant = c 2^shift in [2^30, 2^31)
  if (shift > static_cast<int>(max_shift)) shift = static_cast<int>(max_shift);
  double m = std::nearbyint(std::ldexp(c, shift));
  if (m >= 2147483648.0) {  // rounding up to 2^31: one bit less
    --shift;
    m = std::nearbyint(std::ldexp(c, shift));
  }
  LockinCoeff q;
  q.mant = static_cast<int32_t>(m);
  q.shift = static_cast<uint32_t>(shift);
  return q;
}

}  // namespace

double LockinCoeff::value() const {
  return std::ldexp(static_cast<double>(mant), -static_cast<int>(shift));
}

Lockin::Lockin(const LockinParams& p) : p_(p), mixer_(p.mixer) {
  const double nyq = kFs / 2.0;
  if (!(p.lpf_hz > 0 && p.lpf_hz < nyq)) bad("lpf_hz", "> 0 and < fs/2 = 200000 Hz", p.lpf_hz);
  if (!(p.gain > 0 && p.gain <= 1e6)) bad("gain", "> 0 and <= 1e6", p.gain);
  if (!(p.rail_lo_v > -16.0 && p.rail_lo_v < 16.0)) bad("rail_lo_v", "in (-16, 16) V", p.rail_lo_v);
  if (!(p.rail_hi_v > -16.0 && p.rail_hi_v < 16.0)) bad("rail_hi_v", "in (-16, 16) V", p.rail_hi_v);
  if (!(p.rail_hi_v > p.rail_lo_v)) bad("rail_hi_v", "> rail_lo_v", p.rail_hi_v);
  if (p.mixer != MixerKind::Square && p.mixer != MixerKind::SquareSampled &&
      p.mixer != MixerKind::Sine) {
    bad("mixer", "Square, SquareSampled or Sine", static_cast<double>(static_cast<int>(p.mixer)));
  }

  const double g = std::tan(M_PI * p.lpf_hz / kFs);
  const double k = 1.0 / kLockinLpfQ;
  const double d = 1.0 / (1.0 + g * (g + k));
  c_.b1 = quantise(g * (g + k) * d, 62);
  c_.a2 = quantise(g * d, 62);
  c_.a3 = quantise(g * g * d, 62);
  // gain.shift + 24 <= 62.
  c_.gain = quantise(p.gain, 62 - kLockinGuardBits);
  c_.rail_lo_q27 = q27_from_volts(p.rail_lo_v);
  c_.rail_hi_q27 = q27_from_volts(p.rail_hi_v);
}

std::complex<double> Lockin::lpf_response(double f_hz) const {
  // State-space form of the recursion (s' = A s + B m, y = C s + D m), a1 = 1 - b1 (so A11 = 2 a1 -
  // 1 = 1 - 2 b1).
  const double b1 = c_.b1.value(), a2 = c_.a2.value(), a3 = c_.a3.value();
  const double A11 = 1 - 2 * b1, A12 = -2 * a2, A21 = 2 * a2, A22 = 1 - 2 * a3;
  const double B1 = 2 * a2, B2 = 2 * a3, C1 = a2, C2 = 1 - a3, D = a3;
  const std::complex<double> z = std::polar(1.0, 2 * M_PI * f_hz / kFs);
  // (zI - A)^-1 B by Cramer's rule.
  const std::complex<double> m11 = z - A11, m12 = -A12, m21 = -A21, m22 = z - A22;
  const std::complex<double> det = m11 * m22 - m12 * m21;
  const std::complex<double> x1 = (m22 * B1 - m12 * B2) / det;
  const std::complex<double> x2 = (m11 * B2 - m21 * B1) / det;
  return C1 * x1 + C2 * x2 + D;
}

}  // namespace hc
