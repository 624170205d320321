#include "sim/robot_kinematics.hpp"

#include <gtest/gtest.h>

#include <numbers>

using namespace hc::sim::robot;

namespace {

// The defaults: R_w = 0.05 m, L = l = 0.15 m, so l + L = 0.3 m.
const Geometry kG;

// Tolerance: a few ulps of the O(10) values below (the formulas are exact in real arithmetic).
constexpr double kTol = 1e-12;

void expect_vec(const Vec4& got, const Vec4& want) {
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(got[i], want[i], kTol) << "wheel " << i + 1;
}
void expect_vec(const Vec3& got, const Vec3& want) {
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(got[i], want[i], kTol) << "component " << i;
}

}  // namespace

TEST(RobotKinematicsTest, ForwardMotionTurnsEveryWheelAlike) {
  // V_w = J0 (0.2, 0, 0) = (0.2, 0.2, 0.2, 0.2) m/s; / R_w = 4 rad/s.
  expect_vec(wheel_speeds(kG, Vec3(0.2, 0, 0)), Vec4(4, 4, 4, 4));
}

TEST(RobotKinematicsTest, SidewaysMotionTurnsTheDiagonalPairsOppositely) {
  // Eq. 2 column 2: (-1, 1, 1, -1) 0.1 m/s / 0.05 m.
  expect_vec(wheel_speeds(kG, Vec3(0, 0.1, 0)), Vec4(-2, 2, 2, -2));
}

TEST(RobotKinematicsTest, RotationTurnsTheSidesOppositely) {
  // Eq. 2 column 3: (-(l+L), l+L, -(l+L), l+L) 1 rad/s / 0.05 m = (-6, 6, -6, 6).
  expect_vec(wheel_speeds(kG, Vec3(0, 0, 1)), Vec4(-6, 6, -6, 6));
}

TEST(RobotKinematicsTest, BodyVelocityFromWheelSpeedsIsEq4To6) {
  // omega = (1, 2, 3, 4): xdot = 0.05/4 (10) = 0.125, ydot = 0.0125 (-1 + 2 + 3 - 4) = 0,
  // psidot = 0.0125 / 0.3 (-1 + 2 - 3 + 4) = 0.08333...
  expect_vec(body_velocity(kG, Vec4(1, 2, 3, 4)), Vec3(0.125, 0, 0.025 / 0.3));
}

TEST(RobotKinematicsTest, PseudoInverseTimesJ0IsIdentity) {
  const Eigen::Matrix3d i = j0_pinv(kG) * j0(kG);
  EXPECT_TRUE(i.isApprox(Eigen::Matrix3d::Identity(), 1e-14)) << i;
  // The closed form is (J0^T J0)^-1 J0^T.
  const Eigen::Matrix<double, 4, 3> j = j0(kG);
  const Eigen::Matrix<double, 3, 4> p = (j.transpose() * j).inverse() * j.transpose();
  EXPECT_TRUE(p.isApprox(j0_pinv(kG), 1e-14));
  // And for another geometry.
  Geometry g;
  g.half_length_m = 0.21;
  g.half_width_m = 0.07;
  EXPECT_TRUE((j0_pinv(g) * j0(g)).isApprox(Eigen::Matrix3d::Identity(), 1e-14));
}

TEST(RobotKinematicsTest, WheelSpeedsAndBodyVelocityRoundTrip) {
  const Vec3 v(0.13, -0.07, 0.4);
  expect_vec(body_velocity(kG, wheel_speeds(kG, v)), v);
}

TEST(RobotKinematicsTest, Eq7RotatesTheBodyVelocityByTheHeading) {
  const double q = std::numbers::pi / 2;
  expect_vec(world_velocity(q, Vec3(1, 0, 0.5)), Vec3(0, 1, 0.5));
  expect_vec(world_velocity(q, Vec3(0, 1, 0)), Vec3(-1, 0, 0));
  expect_vec(body_from_world(0.7, world_velocity(0.7, Vec3(0.3, -0.2, 0.1))), Vec3(0.3, -0.2, 0.1));
}

TEST(RobotKinematicsTest, WrapAngleKeepsMinusPiToPi) {
  const double pi = std::numbers::pi;
  EXPECT_NEAR(wrap_angle(3 * pi / 2), -pi / 2, kTol);
  EXPECT_NEAR(wrap_angle(-3 * pi / 2), pi / 2, kTol);
  EXPECT_NEAR(wrap_angle(0.1), 0.1, kTol);
  EXPECT_GT(wrap_angle(-pi), 0);  // (-pi, pi]
}
