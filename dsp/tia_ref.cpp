#include "dsp/tia_ref.hpp"

#include <algorithm>

namespace hc {

TiaRef::TiaRef(const TiaParams& p) : p_(p) {
  afe_design::tia_design(p, b_, a_, c_);
}

void TiaRef::reset() {
  x_[0] = x_[1] = x_[2] = 0.0;
  y1_ = u_ = kv1_ = 0.0;
}

double TiaRef::process(double i_pa) {
  const double acc = b_[0] * i_pa + b_[1] * x_[0] + b_[2] * x_[1] + b_[3] * x_[2] - a_[1] * y1_;
  const double v = std::clamp(acc, -p_.rail_v, p_.rail_v);
  x_[2] = x_[1];
  x_[1] = x_[0];
  x_[0] = i_pa;
  y1_ = v;
  u_ += c_ * (kv1_ - u_);
  kv1_ = (1.0 - c_ / 2.0) * v;
  return std::clamp(kv1_ - u_, -p_.rail_v, p_.rail_v);
}

}  // namespace hc
