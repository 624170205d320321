#include "sim/robot_reference.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace hc::sim::robot {

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;

void check(const char* name, double v, double lo, double hi, bool lo_open) {
  const bool ok = std::isfinite(v) && (lo_open ? v > lo : v >= lo) && v <= hi;
  if (!ok)
    throw std::invalid_argument(std::string(name) + " must be " + (lo_open ? "> " : ">= ") +
                                std::to_string(lo) + " and <= " + std::to_string(hi) + ", got " +
                                std::to_string(v));
}

}  // namespace

void check_reference_params(const ReferenceParams& p) {
  check("reference.center_m[0]", p.center_x_m, -1000, 1000, false);
  check("reference.center_m[1]", p.center_y_m, -1000, 1000, false);
  check("reference.radius_m", p.radius_m, 0, 100, false);
  check("reference.period_s", p.period_s, 0, 1e6, true);
  check("reference.heading_deg", p.heading_deg, -360, 360, false);
  check("reference.heading_amp_deg", p.heading_amp_deg, 0, 180, false);
  check("reference.heading_period_s", p.heading_period_s, 0, 1e6, true);
  check("reference.start_s", p.start_s, 0, 600, false);
  check("reference.ramp_s", p.ramp_s, 0, 600, false);
}

ReferencePoint reference_at(const ReferenceParams& p, double t_s) {
  const double dt = t_s - p.start_s;
  double tau = 0, rate = 0;  // warped time and its rate
  if (dt <= 0) {
    tau = 0;
    rate = 0;
  } else if (dt < p.ramp_s) {
    tau = dt * dt / (2 * p.ramp_s);
    rate = dt / p.ramp_s;
  } else {
    tau = dt - p.ramp_s / 2;
    rate = 1;
  }
  const double w = 2 * kPi / p.period_s;
  const double th = w * tau;
  const double wh = 2 * kPi / p.heading_period_s;
  const double amp = p.heading_amp_deg * kDeg;
  ReferencePoint r;
  r.pos = {p.center_x_m + p.radius_m * std::cos(th), p.center_y_m + p.radius_m * std::sin(th),
           p.heading_deg * kDeg + amp * std::sin(wh * tau)};
  r.vel = {-p.radius_m * w * std::sin(th) * rate, p.radius_m * w * std::cos(th) * rate,
           amp * wh * std::cos(wh * tau) * rate};
  return r;
}

}  // namespace hc::sim::robot
