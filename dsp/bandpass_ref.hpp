// Double-precision twin of Bandpass: the same matched-pole, fitted-numerator design with
// unquantised coefficients, the same output clamp, volts in and out.
#ifndef HC_DSP_BANDPASS_REF_HPP
#define HC_DSP_BANDPASS_REF_HPP

#include <vector>

#include "dsp/bandpass.hpp"

namespace hc {

class BandpassRef {
 public:
  explicit BandpassRef(const BandpassParams& p);
  void reset();
  double process(double v);  // volts in, volts out
  const std::vector<double>& b() const { return b_; }
  const std::vector<double>& a() const { return a_; }

 private:
  BandpassParams p_;
  std::vector<double> b_, a_;
  double x_[3] = {0, 0, 0}, y_[2] = {0, 0};
};

}  // namespace hc

#endif  // HC_DSP_BANDPASS_REF_HPP
