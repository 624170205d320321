// Double-precision twin of Tia: the same design with unquantised coefficients, the same clamps,
// picoamperes in, volts out.
#ifndef HC_DSP_TIA_REF_HPP
#define HC_DSP_TIA_REF_HPP

#include <vector>

#include "dsp/tia.hpp"

namespace hc {

class TiaRef {
 public:
  explicit TiaRef(const TiaParams& p);
  void reset();
  double process(double i_pa);  // picoamperes in, volts out

 private:
  TiaParams p_;
  std::vector<double> b_, a_;
  double c_ = 0.0;
  double x_[3] = {0, 0, 0}, y1_ = 0.0;
  double u_ = 0.0, kv1_ = 0.0;
};

}  // namespace hc

#endif  // HC_DSP_TIA_REF_HPP
