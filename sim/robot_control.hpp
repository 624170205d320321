// The robot's autopilot (Sensors 2017, 17, 2518, §5.2.2, Eq. 9-18, Fig. 9): the sliding-mode
// position and heading controller, which turns the position estimate X^ = (x^, y^, psi^) and the
// reference xi_d into wheel-speed references omega*, and the per-wheel PI speed loops, which turn
// omega* into torques.
//
// Per axis i (1: x, 2: y, 3: psi), with z_i2 = x_i - xi_id (the error; for psi wrapped to
// (-pi, pi]) and z_i1 its integral (Eq. 12):
//   r_i = sigma_Mi3( xi'_id - sigma_Mi2( a_i1 z_i2 + sigma_Mi1( a_i2 z_i2 + a_i1 a_i2 z_i1 )))
//                                                                          (Eq. 16, Eq. 13)
//   u = [u1 u2 u3] = R(psi)^T [r1 r2 r3]     (Eq. 10: body velocity from the global one)
//   omega* = J0 u / R_w                      (Eq. 2)
// Unsaturated, the error obeys z'' + (a1 + a2) z' + a1 a2 z = 0: real poles -a1, -a2, so the
// loop cannot ring. From an offset, though, an integrator started at 0 must give its area back
// (the error crosses zero once); the controller starts (and, while a saturation is active, keeps)
// its integral on the slow mode, z_i1 = -z_i2 / a_i2, where the error decays as e^(-a_i2 t)
// without crossing zero. Outside saturation z_i1 integrates z_i2 (forward Euler at the 100 Hz
// update), which removes a constant disturbance. This integrator policy is ours: the paper
// (and its source [19]) does not say how the integral is initialised.
//
// Bounds (checked by tests/sim/robot_control_test.cpp): |r_i| <= M_i3, so with U = sqrt(M13^2 +
// M23^2) |u1|, |u2| <= U, |u3| <= M33 and every wheel |omega_i| <= (sqrt(2) U + (L+l) M33) / R_w.
// The paper's Eq. 17, max(M13, M23, 0.707 (M13 + M23)), equals U when M13 = M23 and is below it
// otherwise; its Eq. 18 gives wheels 2 and 3 a looser bound than ours, and wheels 1 and 4 only
// (L+l) M33 / R_w, which a translation alone exceeds (psi = 0, r = (M13, -M23): V_1 = u1 - u2 =
// M13 + M23): paper_bounds() returns the paper's numbers for comparison (docs/robot.md).
#ifndef HC_SIM_ROBOT_CONTROL_HPP
#define HC_SIM_ROBOT_CONTROL_HPP

#include "sim/robot_kinematics.hpp"

namespace hc::sim::robot {

// One axis of Eq. 14/16: the gains a_i1, a_i2 (1/s) and the saturations M_i1, M_i2, M_i3 (m/s
// for x and y, rad/s for psi).
struct AxisGains {
  double a1 = 4, a2 = 2;
  double m1 = 0.3, m2 = 0.4, m3 = 0.5;
};

struct ControlParams {
  AxisGains axis[3] = {AxisGains(), AxisGains(), AxisGains{6, 3, 1.0, 1.5, 2.0}};
};

// Throws std::invalid_argument naming a bad gain (a1, a2 > 0, 0 < M <= 1e3).
void check_control_params(const ControlParams& p);

// Eq. 13: s clipped to [-m, m].
double sat(double s, double m);

struct ControlOutput {
  Vec3 r = Vec3::Zero();                      // global velocity command (Eq. 16)
  Vec3 u = Vec3::Zero();                      // body velocity command (Eq. 10)
  Vec4 omega_ref = Vec4::Zero();              // wheel-speed references (Eq. 2), rad/s
  Vec3 error = Vec3::Zero();                  // z_i2 (psi wrapped)
  bool saturated[3] = {false, false, false};  // a saturation of axis i was active
};

class SlidingModeController {
 public:
  SlidingModeController(const ControlParams& p, const Geometry& g);
  // One update (every feedback frame, dt apart): measured pose, reference and its derivative.
  // The first update (and the first after reset()) starts the integrals on the slow mode.
  ControlOutput update(const Vec3& measured, const Vec3& ref_pos, const Vec3& ref_vel, double dt);
  void reset() { started_ = false; }
  const Vec3& integral() const { return z1_; }

 private:
  ControlParams p_;
  Geometry g_;
  Vec3 z1_ = Vec3::Zero();
  bool started_ = false;
};

struct ControlBounds {
  double r[3];      // |r_i| <= M_i3
  double u12;       // |u1|, |u2|
  double u3;        // |u3|
  double wheel[4];  // |omega_i|, rad/s
};
// The bounds this controller keeps (derived above).
ControlBounds control_bounds(const ControlParams& p, const Geometry& g);
// The paper's Eq. 17-18 (for comparison; wheels 1 and 4 do not hold, see above).
ControlBounds paper_bounds(const ControlParams& p, const Geometry& g);

// Per-wheel PI speed loop (the paper's Arduino wheel controller): tau = kp e + ki integral(e),
// e = omega* - omega, clipped to the torque limit; the integral is held while the output is
// clipped in the direction of e (conditional integration, no wind-up).
struct WheelPiParams {
  double kp_n_m_s = 0.15;  // N m per rad/s
  double ki_n_m = 3.0;     // N m per rad
};
void check_wheel_pi_params(const WheelPiParams& p);

class WheelPi {
 public:
  WheelPi(const WheelPiParams& p, double torque_limit_n_m);
  Vec4 update(const Vec4& omega_ref, const Vec4& omega, double dt);

 private:
  WheelPiParams p_;
  double limit_;
  Vec4 integral_ = Vec4::Zero();
};

}  // namespace hc::sim::robot

#endif  // HC_SIM_ROBOT_CONTROL_HPP
