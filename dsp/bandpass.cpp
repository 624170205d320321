#include "dsp/bandpass.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "dsp/units.hpp"

namespace hc {

namespace afe_design {

namespace {
const double kPi = 3.14159265358979323846;
// Upper edge of the fit band: covers every test frequency up to the 40 kHz ballast.
const double kFitHiHz = 45000.0;

void require(bool ok, const char* name, const char* what, double got) {
  if (!ok) {
    throw std::invalid_argument(std::string("bandpass.") + name + " must be " + what + ", got " +
                                std::to_string(got));
  }
}
}  // namespace

cplx bandpass_analog(const BandpassParams& p, double f_hz) {
  const cplx s(0.0, 2.0 * kPi * f_hz);
  const double w0 = 2.0 * kPi * p.f0_hz;
  return p.gain * (w0 / p.q) * s / (s * s + (w0 / p.q) * s + w0 * w0);
}

void bandpass_design(const BandpassParams& p, std::vector<double>& b, std::vector<double>& a) {
  const double fs = static_cast<double>(kFs);
  require(p.f0_hz > 0.0 && p.f0_hz < fs / 2.0, "f0_hz", "in (0, fs/2 = 200000)", p.f0_hz);
  require(p.q > 0.5, "q", "> 0.5", p.q);
  require(p.gain > 0.0, "gain", "> 0", p.gain);
  require(p.rail_v > 0.0 && p.rail_v < 16.0, "rail_v", "in (0, 16)", p.rail_v);
  a = matched_pole_pair(p.f0_hz, p.q, fs);
  b = fit_numerator(
      a, [&p](double f) { return bandpass_analog(p, f); }, 4, 0.0, kFitHiHz, fs);
}

}  // namespace afe_design

namespace {
Biquad make(const BandpassParams& p) {
  std::vector<double> b, a;
  afe_design::bandpass_design(p, b, a);
  const int32_t rail = q27_from_volts(p.rail_v);
  return Biquad(afe_design::quantise(b, a, 0.0, 29, -rail, rail), "bandpass");
}
}  // namespace

Bandpass::Bandpass(const BandpassParams& p) : p_(p), bq_(make(p)) {}

}  // namespace hc
