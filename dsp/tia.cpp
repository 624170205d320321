#include "dsp/tia.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "dsp/units.hpp"

namespace hc {

namespace afe_design {

namespace {
const double kPi = 3.14159265358979323846;
const double kFitHiHz = 45000.0;  // fit band edge: every test frequency up to the 40 kHz ballast

void require(bool ok, const char* name, const char* what, double got) {
  if (!ok) {
    throw std::invalid_argument(std::string("tia.") + name + " must be " + what + ", got " +
                                std::to_string(got));
  }
}
}  // namespace

cplx tia_lp_analog(const TiaParams& p, double f_hz) {
  const cplx s(0.0, 2.0 * kPi * f_hz);
  return p.rf_ohm / (1.0 + s * p.rf_ohm * p.cf_farad);
}

cplx tia_hp_analog(const TiaParams& p, double f_hz) {
  const cplx s(0.0, 2.0 * kPi * f_hz);
  return s / (s + 2.0 * kPi * p.hp_hz);
}

void tia_design(const TiaParams& p, std::vector<double>& b, std::vector<double>& a, double& c) {
  require(p.rf_ohm > 0.0 && p.rf_ohm <= 100e6, "rf_ohm", "in (0, 1e8]", p.rf_ohm);
  require(p.cf_farad > 0.0, "cf_farad", "> 0", p.cf_farad);
  require(p.hp_hz > 0.0 && p.hp_hz <= 10e3, "hp_hz", "in (0, 10000]", p.hp_hz);
  require(p.rail_v > 0.0 && p.rail_v < 16.0, "rail_v", "in (0, 16)", p.rail_v);
  const double fs = static_cast<double>(kFs);
  const double tau = p.rf_ohm * p.cf_farad;
  a = {1.0, -std::exp(-1.0 / (tau * fs))};
  TiaParams unit = p;
  unit.rf_ohm = 1.0;  // fit the shape (unit DC gain), scale by Rf afterwards
  unit.cf_farad = tau;
  b = fit_numerator(
      a, [&unit](double f) { return tia_lp_analog(unit, f); }, 4, 1.0 + a[1], kFitHiHz, fs);
  for (double& x : b) x *= p.rf_ohm * 1e-12;  // V per pA
  c = 1.0 - std::exp(-2.0 * kPi * p.hp_hz / fs);
}

cplx tia_hp_response(const TiaCoeffs& c, double f_hz) {
  const double cc = std::ldexp(static_cast<double>(c.hp_c), -static_cast<int>(c.hp_shift));
  const cplx z1 = std::exp(cplx(0.0, -2.0 * kPi * f_hz / static_cast<double>(kFs)));
  return (1.0 - cc / 2.0) * (1.0 - z1) / (1.0 - (1.0 - cc) * z1);
}

cplx tia_response(const TiaCoeffs& c, double f_hz) {
  // Biquad output LSB (Q27 V) per input LSB (pA) -> V/A.
  const double v_per_a = 1e12 / static_cast<double>(kOneVolt);
  return response(c.tia, f_hz, static_cast<double>(kFs)) * v_per_a * tia_hp_response(c, f_hz);
}

}  // namespace afe_design

namespace {
TiaCoeffs make(const TiaParams& p) {
  std::vector<double> b, a;
  double c = 0.0;
  afe_design::tia_design(p, b, a, c);
  TiaCoeffs k;
  k.rail = q27_from_volts(p.rail_v);
  // b in V/pA -> Q27 LSB per pA.
  double dc = 0.0;
  for (double& x : b) {
    x *= static_cast<double>(kOneVolt);
    dc += x;
  }
  k.tia = afe_design::quantise(b, a, dc, 29, -k.rail, k.rail);
  unsigned n = 62;
  while (c * std::ldexp(1.0, static_cast<int>(n)) >= 2147483647.0) --n;
  k.hp_shift = n;
  k.hp_c = static_cast<int32_t>(std::llround(c * std::ldexp(1.0, static_cast<int>(n))));
  return k;
}
}  // namespace

Tia::Tia(const TiaParams& p) : p_(p), c_(make(p)), lp_(c_.tia, "tia") {}

}  // namespace hc
