#include "dsp/bandpass_ref.hpp"

#include <algorithm>

namespace hc {

BandpassRef::BandpassRef(const BandpassParams& p) : p_(p) {
  afe_design::bandpass_design(p, b_, a_);
}

void BandpassRef::reset() {
  x_[0] = x_[1] = x_[2] = 0.0;
  y_[0] = y_[1] = 0.0;
}

double BandpassRef::process(double v) {
  const double acc =
      b_[0] * v + b_[1] * x_[0] + b_[2] * x_[1] + b_[3] * x_[2] - a_[1] * y_[0] - a_[2] * y_[1];
  const double y = std::clamp(acc, -p_.rail_v, p_.rail_v);
  x_[2] = x_[1];
  x_[1] = x_[0];
  x_[0] = v;
  y_[1] = y_[0];
  y_[0] = y;
  return y;
}

}  // namespace hc
