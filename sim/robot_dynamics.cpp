#include "sim/robot_dynamics.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace hc::sim::robot {

namespace {

void positive(const char* name, double v) {
  if (!std::isfinite(v) || !(v > 0))
    throw std::invalid_argument(std::string(name) + " must be a finite number > 0, got " +
                                std::to_string(v));
}

}  // namespace

void check_robot_params(const RobotParams& p) {
  positive("robot.wheel_radius_m", p.geometry.wheel_radius_m);
  positive("robot.half_length_m", p.geometry.half_length_m);
  positive("robot.half_width_m", p.geometry.half_width_m);
  positive("robot.mass_kg", p.mass_kg);
  positive("robot.iz_kg_m2", p.iz_kg_m2);
  positive("robot.iw_kg_m2", p.iw_kg_m2);
  positive("robot.torque_limit_n_m", p.torque_limit_n_m);
  if (!std::isfinite(p.friction_n_m_s) || p.friction_n_m_s < 0)
    throw std::invalid_argument("robot.friction_n_m_s must be a finite number >= 0, got " +
                                std::to_string(p.friction_n_m_s));
}

Eigen::Matrix4d inertia_matrix(const RobotParams& p) {
  const double rw = p.geometry.wheel_radius_m;
  const double k = p.geometry.lever_m();
  const double a = p.mass_kg * rw * rw / 8.0;
  const double b = p.iz_kg_m2 * rw * rw / (16.0 * k * k);
  const double d = a + b + p.iw_kg_m2;
  Eigen::Matrix4d m;
  m << d, -b, b, a - b,  //
      -b, d, a - b, b,   //
      b, a - b, d, -b,   //
      a - b, b, -b, d;
  return m;
}

RobotPlant::RobotPlant(const RobotParams& p, const RobotState& initial) : p_(p), s_(initial) {
  check_robot_params(p);
  m_inv_ = inertia_matrix(p).inverse();
}

RobotPlant::Deriv RobotPlant::deriv(double psi, const Vec4& omega, const Vec4& tau) const {
  Deriv d;
  d.pose = robot::world_velocity(psi, robot::body_velocity(p_.geometry, omega));
  d.theta = omega;
  d.omega = m_inv_ * (tau - p_.friction_n_m_s * omega);
  return d;
}

void RobotPlant::step(const Vec4& tau_in, double dt) {
  const double lim = p_.torque_limit_n_m;
  const Vec4 tau = tau_in.cwiseMax(-lim).cwiseMin(lim);
  const Vec3 pose0(s_.x, s_.y, s_.psi);
  const Deriv k1 = deriv(pose0[2], s_.omega, tau);
  const Deriv k2 = deriv(pose0[2] + 0.5 * dt * k1.pose[2], s_.omega + 0.5 * dt * k1.omega, tau);
  const Deriv k3 = deriv(pose0[2] + 0.5 * dt * k2.pose[2], s_.omega + 0.5 * dt * k2.omega, tau);
  const Deriv k4 = deriv(pose0[2] + dt * k3.pose[2], s_.omega + dt * k3.omega, tau);
  const Vec3 pose = pose0 + dt / 6.0 * (k1.pose + 2 * k2.pose + 2 * k3.pose + k4.pose);
  s_.x = pose[0];
  s_.y = pose[1];
  s_.psi = pose[2];
  s_.theta += dt / 6.0 * (k1.theta + 2 * k2.theta + 2 * k3.theta + k4.theta);
  s_.omega += dt / 6.0 * (k1.omega + 2 * k2.omega + 2 * k3.omega + k4.omega);
}

Vec3 RobotPlant::body_velocity() const {
  return robot::body_velocity(p_.geometry, s_.omega);
}

Vec3 RobotPlant::world_velocity() const {
  return robot::world_velocity(s_.psi, body_velocity());
}

}  // namespace hc::sim::robot
