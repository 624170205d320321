// Dynamics of the mecanum-wheeled robot (Sensors 2017, 17, 2518, §5.2.1, Eq. 8): the wheels'
// angles theta and speeds thetadot driven by the wheel torques tau,
//   d/dt [theta; thetadot] = [0 I; 0 -M^-1 D] [theta; thetadot] + [0; M^-1] tau      (Eq. 8)
//   M = A P + B c c^T + I_w I,  A = m R_w^2 / 8,  B = I_z R_w^2 / (16 (L+l)^2)
// with P the 4 x 4 matrix of ones on the diagonal and on the (1,4), (2,3) pairs and c =
// (-1, 1, -1, 1): the paper's M entry by entry (it is the kinetic energy 1/2 m (xdot_m^2 +
// ydot_m^2) + 1/2 I_z psidot^2 + 1/2 I_w sum omega_i^2 written in wheel speeds through Eq. 4-6).
// D = D_theta I, viscous friction at each wheel. The wheels roll without slip, so the pose
// follows from the wheel speeds by Eq. 4-7. Eq. 8, like the paper's source, leaves out the
// body-frame Coriolis terms (m psidot ydot_m and the like), which are small at the speeds here.
//
// Integration: classical Runge-Kutta 4 over a step dt with the torques held (zero-order hold).
// The parameters are the paper's symbols; it gives no values, so the defaults describe a robot of
// the size in its Fig. 11 (docs/robot.md says where each comes from).
#ifndef HC_SIM_ROBOT_DYNAMICS_HPP
#define HC_SIM_ROBOT_DYNAMICS_HPP

#include <Eigen/Dense>

#include "sim/robot_kinematics.hpp"

namespace hc::sim::robot {

struct RobotParams {
  Geometry geometry;
  double mass_kg = 8.0;           // m: platform, batteries, electronics, the sensor
  double iz_kg_m2 = 0.2;          // I_z: about the vertical axis
  double iw_kg_m2 = 2.5e-4;       // I_w: one wheel (with its rollers and gear) about its axle
  double friction_n_m_s = 0.01;   // D_theta: viscous friction per wheel, N m s/rad
  double torque_limit_n_m = 1.5;  // the wheel motors' peak torque (after the gear)
};

// Checks every parameter (finite, > 0; friction >= 0); throws std::invalid_argument naming it.
void check_robot_params(const RobotParams& p);

// Eq. 8's inertia matrix M (kg m^2).
Eigen::Matrix4d inertia_matrix(const RobotParams& p);

struct RobotState {
  double x = 0, y = 0, psi = 0;  // pose, global frame (m, m, rad; psi not wrapped)
  Vec4 theta = Vec4::Zero();     // wheel angles, rad
  Vec4 omega = Vec4::Zero();     // wheel speeds, rad/s
};

class RobotPlant {
 public:
  explicit RobotPlant(const RobotParams& p, const RobotState& initial = RobotState());
  // Advances by dt (s) with the torques `tau` (N m, clipped to +-torque_limit) held.
  void step(const Vec4& tau, double dt);
  const RobotState& state() const { return s_; }
  // Body and global velocity now (Eq. 4-7).
  Vec3 body_velocity() const;
  Vec3 world_velocity() const;
  const RobotParams& params() const { return p_; }

 private:
  struct Deriv {
    Vec3 pose;
    Vec4 theta, omega;
  };
  Deriv deriv(double psi, const Vec4& omega, const Vec4& tau) const;

  RobotParams p_;
  Eigen::Matrix4d m_inv_;
  RobotState s_;
};

}  // namespace hc::sim::robot

#endif  // HC_SIM_ROBOT_DYNAMICS_HPP
