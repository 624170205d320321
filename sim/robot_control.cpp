#include "sim/robot_control.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace hc::sim::robot {

namespace {

const char* const kAxisNames[3] = {"x", "y", "heading"};

void check_gain(int axis, const char* name, double v, double hi) {
  if (!std::isfinite(v) || !(v > 0) || v > hi)
    throw std::invalid_argument(std::string("control.") + kAxisNames[axis] + "." + name +
                                " must be > 0 and <= " + std::to_string(hi) + ", got " +
                                std::to_string(v));
}

}  // namespace

void check_control_params(const ControlParams& p) {
  for (int i = 0; i < 3; ++i) {
    check_gain(i, "a1", p.axis[i].a1, 1e3);
    check_gain(i, "a2", p.axis[i].a2, 1e3);
    check_gain(i, "m1", p.axis[i].m1, 1e3);
    check_gain(i, "m2", p.axis[i].m2, 1e3);
    check_gain(i, "m3", p.axis[i].m3, 1e3);
  }
}

double sat(double s, double m) {
  return std::clamp(s, -m, m);
}

SlidingModeController::SlidingModeController(const ControlParams& p, const Geometry& g)
    : p_(p), g_(g) {
  check_control_params(p);
}

ControlOutput SlidingModeController::update(const Vec3& x, const Vec3& ref_pos, const Vec3& ref_vel,
                                            double dt) {
  ControlOutput o;
  Vec3 z2 = x - ref_pos;
  z2[2] = wrap_angle(z2[2]);
  if (!started_) {
    for (int i = 0; i < 3; ++i) z1_[i] = -z2[i] / p_.axis[i].a2;
    started_ = true;
  }
  for (int i = 0; i < 3; ++i) {
    const AxisGains& a = p_.axis[i];
    const double in1 = a.a2 * z2[i] + a.a1 * a.a2 * z1_[i];
    const double s1 = sat(in1, a.m1);
    const double in2 = a.a1 * z2[i] + s1;
    const double s2 = sat(in2, a.m2);
    const double in3 = ref_vel[i] - s2;
    o.r[i] = sat(in3, a.m3);
    o.saturated[i] = std::abs(in1) > a.m1 || std::abs(in2) > a.m2 || std::abs(in3) > a.m3;
    if (o.saturated[i]) {
      z1_[i] = -z2[i] / a.a2;  // back on the slow mode: no wind-up, no overshoot
    } else {
      z1_[i] += z2[i] * dt;
    }
  }
  o.error = z2;
  o.u = body_from_world(x[2], o.r);
  o.omega_ref = wheel_speeds(g_, o.u);
  return o;
}

ControlBounds control_bounds(const ControlParams& p, const Geometry& g) {
  ControlBounds b;
  for (int i = 0; i < 3; ++i) b.r[i] = p.axis[i].m3;
  b.u12 = std::hypot(p.axis[0].m3, p.axis[1].m3);
  b.u3 = p.axis[2].m3;
  const double w = (std::sqrt(2.0) * b.u12 + g.lever_m() * b.u3) / g.wheel_radius_m;
  for (double& x : b.wheel) x = w;
  return b;
}

ControlBounds paper_bounds(const ControlParams& p, const Geometry& g) {
  ControlBounds b;
  for (int i = 0; i < 3; ++i) b.r[i] = p.axis[i].m3;
  const double m13 = p.axis[0].m3, m23 = p.axis[1].m3, m33 = p.axis[2].m3;
  b.u12 = std::max({m13, m23, 0.707 * (m13 + m23)});  // Eq. 17
  b.u3 = m33;
  const double k = g.lever_m(), rw = g.wheel_radius_m;
  b.wheel[0] = b.wheel[3] = k * m33 / rw;                // Eq. 18, wheels 1 and 4
  b.wheel[1] = b.wheel[2] = (2 * b.u12 + k * m33) / rw;  // Eq. 18, wheels 2 and 3
  return b;
}

void check_wheel_pi_params(const WheelPiParams& p) {
  if (!std::isfinite(p.kp_n_m_s) || !(p.kp_n_m_s > 0) || p.kp_n_m_s > 1e3)
    throw std::invalid_argument("wheel_pi.kp_n_m_s must be > 0 and <= 1000, got " +
                                std::to_string(p.kp_n_m_s));
  if (!std::isfinite(p.ki_n_m) || p.ki_n_m < 0 || p.ki_n_m > 1e5)
    throw std::invalid_argument("wheel_pi.ki_n_m must be >= 0 and <= 100000, got " +
                                std::to_string(p.ki_n_m));
}

WheelPi::WheelPi(const WheelPiParams& p, double torque_limit_n_m)
    : p_(p), limit_(torque_limit_n_m) {
  check_wheel_pi_params(p);
}

Vec4 WheelPi::update(const Vec4& omega_ref, const Vec4& omega, double dt) {
  Vec4 tau;
  for (int i = 0; i < 4; ++i) {
    const double e = omega_ref[i] - omega[i];
    const double candidate = integral_[i] + p_.ki_n_m * e * dt;
    const double raw = p_.kp_n_m_s * e + candidate;
    const double out = sat(raw, limit_);
    // Integrate unless the output is clipped and the error would push it further out.
    if (raw == out || (raw > limit_ && e < 0) || (raw < -limit_ && e > 0)) integral_[i] = candidate;
    tau[i] = sat(p_.kp_n_m_s * e + integral_[i], limit_);
  }
  return tau;
}

}  // namespace hc::sim::robot
