#include "sim/robot_dynamics.hpp"

#include <gtest/gtest.h>

#include <stdexcept>

using namespace hc::sim::robot;

TEST(RobotDynamicsTest, InertiaMatrixIsThePapersEntryByEntry) {
  RobotParams p;                    // m 8, I_z 0.2, I_w 2.5e-4, R_w 0.05, L + l 0.3
  const double a = 8 * 0.0025 / 8;  // 0.0025
  const double b = 0.2 * 0.0025 / (16 * 0.3 * 0.3);  // 3.4722e-4
  const double d = a + b + 2.5e-4;
  const Eigen::Matrix4d m = inertia_matrix(p);
  EXPECT_DOUBLE_EQ(m(0, 0), d);
  EXPECT_DOUBLE_EQ(m(0, 1), -b);
  EXPECT_DOUBLE_EQ(m(0, 2), b);
  EXPECT_DOUBLE_EQ(m(0, 3), a - b);
  EXPECT_DOUBLE_EQ(m(1, 2), a - b);
  EXPECT_DOUBLE_EQ(m(2, 3), -b);
  EXPECT_TRUE(m.isApprox(m.transpose()));
  EXPECT_GT(m.eigenvalues().real().minCoeff(), 0);  // positive definite
}

TEST(RobotDynamicsTest, EqualTorquesAccelerateStraightAhead) {
  RobotParams p;
  p.friction_n_m_s = 0;
  RobotPlant plant(p);
  const double tau = 0.05;
  plant.step(Vec4::Constant(tau), 0.1);
  // M 1 = (2A + I_w) 1: omegadot = tau / (2A + I_w); x = 1/2 R_w omegadot t^2.
  const double wdot = tau / (2 * 0.0025 + 2.5e-4);
  EXPECT_NEAR(plant.state().omega[0], wdot * 0.1, 1e-12);
  EXPECT_NEAR(plant.state().x, 0.5 * 0.05 * wdot * 0.01, 1e-12);
  EXPECT_NEAR(plant.state().y, 0, 1e-15);
  EXPECT_NEAR(plant.state().psi, 0, 1e-15);
}

TEST(RobotDynamicsTest, OppositeSidesRotateInPlace) {
  RobotPlant plant{RobotParams()};
  for (int i = 0; i < 100; ++i) plant.step(Vec4(-0.05, 0.05, -0.05, 0.05), 1e-3);
  EXPECT_GT(plant.state().psi, 0.01);
  EXPECT_NEAR(plant.state().x, 0, 1e-12);
  EXPECT_NEAR(plant.state().y, 0, 1e-12);
}

TEST(RobotDynamicsTest, ViscousFrictionSetsTheTerminalWheelSpeed) {
  RobotParams p;  // D = 0.01 N m s/rad
  RobotPlant plant(p);
  for (int i = 0; i < 20000; ++i) plant.step(Vec4::Constant(0.01), 1e-3);
  // tau = D omega at rest of the transient (time constant (2A + I_w) / D = 0.525 s; 20 s is 38).
  EXPECT_NEAR(plant.state().omega[0], 1.0, 1e-9);
}

TEST(RobotDynamicsTest, TorquesAreClippedToTheMotorLimit) {
  RobotParams p;
  p.friction_n_m_s = 0;
  RobotPlant a(p), b(p);
  a.step(Vec4::Constant(p.torque_limit_n_m), 0.01);
  b.step(Vec4::Constant(100 * p.torque_limit_n_m), 0.01);
  EXPECT_DOUBLE_EQ(a.state().omega[0], b.state().omega[0]);
}

TEST(RobotDynamicsTest, BadParametersAreNamed) {
  RobotParams p;
  p.mass_kg = -1;
  try {
    RobotPlant plant(p);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("robot.mass_kg"), std::string::npos) << e.what();
  }
}
