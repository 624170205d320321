#include "sim/robot_control.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

using namespace hc::sim::robot;

namespace {

const Geometry kG;
const ControlParams kP;  // x, y: a1 4, a2 2, M 0.3/0.4/0.5 m/s; heading: 6, 3, 1/1.5/2 rad/s

}  // namespace

TEST(RobotControlTest, SaturationIsEq13) {
  EXPECT_EQ(sat(0.2, 0.5), 0.2);
  EXPECT_EQ(sat(0.7, 0.5), 0.5);
  EXPECT_EQ(sat(-0.7, 0.5), -0.5);
}

TEST(RobotControlTest, BoundsAreNeverExceeded) {
  // Random poses, references and feed-forwards, far outside what a run sees: every command
  // stays within control_bounds (exact arithmetic bounds; 1e-12 for the rounding of the
  // rotation and J0 products).
  const ControlBounds b = control_bounds(kP, kG);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> pos(-3, 3), ang(-10, 10), vel(-2, 2);
  SlidingModeController c(kP, kG);
  for (int i = 0; i < 20000; ++i) {
    if (i % 100 == 0) c.reset();
    const Vec3 x(pos(rng), pos(rng), ang(rng));
    const Vec3 ref(pos(rng), pos(rng), ang(rng));
    const ControlOutput o = c.update(x, ref, Vec3(vel(rng), vel(rng), vel(rng)), 0.01);
    for (int k = 0; k < 3; ++k) ASSERT_LE(std::abs(o.r[k]), b.r[k] + 1e-12);
    ASSERT_LE(std::abs(o.u[0]), b.u12 + 1e-12);
    ASSERT_LE(std::abs(o.u[1]), b.u12 + 1e-12);
    ASSERT_LE(std::abs(o.u[2]), b.u3 + 1e-12);
    for (int w = 0; w < 4; ++w) ASSERT_LE(std::abs(o.omega_ref[w]), b.wheel[w] + 1e-9);
  }
}

TEST(RobotControlTest, WheelBoundIsReachedByADiagonalCommand) {
  // r = (M13, -M23, -M33) at psi = 0 (large errors and a feed-forward that drive every outer
  // saturation): V_1 = u1 - u2 - (l+L) u3 = M13 + M23 + (l+L) M33, which is sqrt(2) U + (l+L) M33
  // when M13 = M23: the bound is tight.
  SlidingModeController c(kP, kG);
  const ControlOutput o = c.update(Vec3(-5, 5, 0), Vec3(0, 0, -1), Vec3(0.5, -0.5, -2), 0.01);
  const ControlBounds b = control_bounds(kP, kG);
  EXPECT_NEAR(std::abs(o.omega_ref[0]), b.wheel[0], 1e-9);
}

TEST(RobotControlTest, PapersEq18BoundOnWheelOneDoesNotHold) {
  // Eq. 18 gives |omega_1| <= (l+L) M33 / R_w = 12 rad/s; a translation alone gives 20 rad/s.
  const ControlBounds paper = paper_bounds(kP, kG);
  EXPECT_DOUBLE_EQ(paper.wheel[0], 0.3 * 2.0 / 0.05);
  SlidingModeController c(kP, kG);
  // r = (M13, -M23, 0) at psi = 0: V_1 = u1 - u2 = M13 + M23.
  const ControlOutput o = c.update(Vec3(-5, 5, 0), Vec3(0, 0, 0), Vec3(0.5, -0.5, 0), 0.01);
  EXPECT_NEAR(o.omega_ref[0], (0.5 + 0.5) / 0.05, 1e-9);
  EXPECT_GT(std::abs(o.omega_ref[0]), paper.wheel[0]);
  // Eq. 17 equals our bound when M13 = M23; Eq. 18's wheels 2 and 3 hold (looser than ours).
  const ControlBounds ours = control_bounds(kP, kG);
  EXPECT_NEAR(paper.u12, ours.u12, 1e-3 * ours.u12);  // 0.707 vs 1/sqrt(2)
  EXPECT_GE(paper.wheel[1], ours.wheel[1]);
}

TEST(RobotControlTest, OffsetDecaysWithoutCrossingZero) {
  // A plant that follows the velocity command exactly: from a 0.05 m offset (unsaturated) the
  // error decays on the slow mode e^(-a2 t) and never changes sign.
  SlidingModeController c(kP, kG);
  Vec3 x(0.05, -0.03, 0.2);
  double first[3] = {x[0], x[1], x[2]};
  for (int k = 0; k < 500; ++k) {
    const ControlOutput o = c.update(x, Vec3::Zero(), Vec3::Zero(), 0.01);
    x += world_velocity(x[2], o.u) * 0.01;
    for (int i = 0; i < 3; ++i) ASSERT_GE(x[i] * first[i], 0) << "axis " << i << " step " << k;
  }
  // After 5 s at a2 = 2 /s: e^-10 of the offset (forward Euler at 10 ms: (1 - 0.02)^500).
  EXPECT_LT(std::abs(x[0]), 0.05 * 1e-4);
}

TEST(RobotControlTest, IntegralRemovesAConstantDisturbance) {
  SlidingModeController c(kP, kG);
  Vec3 x(0, 0, 0);
  for (int k = 0; k < 2000; ++k) {
    const ControlOutput o = c.update(x, Vec3::Zero(), Vec3::Zero(), 0.01);
    x += (o.r + Vec3(0.05, -0.02, 0.1)) * 0.01;  // a drift the feedback must cancel
  }
  EXPECT_LT(x.norm(), 1e-6);
}

TEST(RobotControlTest, FeedForwardTracksAMovingReferenceExactly) {
  SlidingModeController c(kP, kG);
  Vec3 x(0, 0, 0);
  const Vec3 v(0.2, -0.1, 0.3);
  for (int k = 0; k < 300; ++k) {
    const Vec3 ref = v * (0.01 * k);
    const ControlOutput o = c.update(x, ref, v, 0.01);
    EXPECT_NEAR(o.r[0], 0.2, 1e-12);
    x += o.r * 0.01;
  }
}

TEST(RobotControlTest, WheelPiTracksAndNeverExceedsTheTorqueLimit) {
  WheelPi pi(WheelPiParams(), 1.5);
  // A wheel of inertia 3e-3 kg m^2 asked for 20 rad/s from rest.
  double w = 0;
  double peak = 0;
  for (int k = 0; k < 1000; ++k) {
    const Vec4 tau = pi.update(Vec4::Constant(20), Vec4::Constant(w), 1e-3);
    peak = std::max(peak, std::abs(tau[0]));
    w += tau[0] / 3e-3 * 1e-3;
  }
  EXPECT_LE(peak, 1.5);
  EXPECT_NEAR(w, 20, 0.05);
}
