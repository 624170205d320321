#include "sim/robot_kinematics.hpp"

#include <cmath>
#include <numbers>

namespace hc::sim::robot {

Eigen::Matrix<double, 4, 3> j0(const Geometry& g) {
  const double k = g.lever_m();
  Eigen::Matrix<double, 4, 3> j;
  j << 1, -1, -k,  //
      1, 1, k,     //
      1, 1, -k,    //
      1, -1, k;
  return j;
}

Eigen::Matrix<double, 3, 4> j0_pinv(const Geometry& g) {
  const double k = g.lever_m();
  Eigen::Matrix<double, 3, 4> p;
  p << 1, 1, 1, 1,   //
      -1, 1, 1, -1,  //
      -1 / k, 1 / k, -1 / k, 1 / k;
  return p / 4.0;
}

Vec4 wheel_speeds(const Geometry& g, const Vec3& v_body) {
  return j0(g) * v_body / g.wheel_radius_m;
}

Vec3 body_velocity(const Geometry& g, const Vec4& omega) {
  const double r4 = g.wheel_radius_m / 4.0;
  const double k = g.lever_m();
  return {r4 * (omega[0] + omega[1] + omega[2] + omega[3]),        // Eq. 4
          r4 * (-omega[0] + omega[1] + omega[2] - omega[3]),       // Eq. 5
          r4 / k * (-omega[0] + omega[1] - omega[2] + omega[3])};  // Eq. 6
}

Vec3 world_velocity(double psi, const Vec3& v) {
  const double c = std::cos(psi), s = std::sin(psi);
  return {c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]};
}

Vec3 body_from_world(double psi, const Vec3& v) {
  const double c = std::cos(psi), s = std::sin(psi);
  return {c * v[0] + s * v[1], -s * v[0] + c * v[1], v[2]};
}

double wrap_angle(double a) {
  constexpr double kTwoPi = 2 * std::numbers::pi;
  double w = std::remainder(a, kTwoPi);  // [-pi, pi]
  if (w <= -std::numbers::pi) w += kTwoPi;
  return w;
}

}  // namespace hc::sim::robot
