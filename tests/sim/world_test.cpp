#include "sim/world.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

using hc::kSynthesisMaxPointPa;
using hc::SynthesisPoint;
using hc::sim::AmbientParams;
using hc::sim::kPhL;
using hc::sim::kPhM;
using hc::sim::kPhR;
using hc::sim::led_photocurrents;
using hc::sim::LedParams;
using hc::sim::Pose;
using hc::sim::SensitivityKind;
using hc::sim::SensorParams;
using hc::sim::TrajectoryKind;
using hc::sim::Truth;
using hc::sim::World;
using hc::sim::WorldParams;

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;

// The XY-table setup (paper §5.1): one 17 kHz SFH 4249-class LED (60 mW/sr, 60 deg half-angle)
// 1.5 m ahead of the sensor on its boresight; the 11 kHz LED of the board is not lit.
WorldParams xy_table() {
  WorldParams p;
  p.led[0].frequency_hz = 11000;
  p.led[0].lit = false;
  p.led[1].frequency_hz = 17000;
  p.led[1].position = {0, 0, 1.5};
  p.led[1].axis = {0, 0, -1};
  p.led[1].intensity_w_sr = 0.06;
  p.led[1].half_angle_deg = 60;
  return p;
}

// One LED (carrier 0) at `pos`, the other unlit: photocurrents (A) for a sensor pose.
std::array<double, 3> currents(const Pose& pose, const Eigen::Vector3d& led_pos,
                               const SensorParams& s = SensorParams()) {
  LedParams l;
  l.position = led_pos;
  return led_photocurrents(pose, l, s);
}

// The firmware's ratios (paper §4.2): S_phi = (Sr - Sl) / (Sr + Sl), S_psi = (Sm - Sv) / (Sm + Sv).
double s_phi(const std::array<double, 3>& i) {
  return (i[kPhR] - i[kPhL]) / (i[kPhR] + i[kPhL]);
}
double s_psi(const std::array<double, 3>& i) {
  const double v = (i[kPhL] + i[kPhR]) / 2;
  return (i[kPhM] - v) / (i[kPhM] + v);
}

// The message of the std::invalid_argument that constructing a World throws ("" if none).
std::string world_error(const WorldParams& p, double duration_s = 1.0) {
  try {
    World w(p, duration_s);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

std::string temp_file(const std::string& name, const std::string& text) {
  const auto path = std::filesystem::temp_directory_path() / ("hc_world_test_" + name);
  std::ofstream(path, std::ios::binary) << text;
  return path.string();
}

std::string runtime_error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Geometry and optics

TEST(OpticsTest, PhotodiodeAxesAre120DegApartAroundTheBoresightTilted35DegAnyTwo60DegApart) {
  const auto a = hc::sim::photodiode_axes();
  const Eigen::Vector3d z(0, 0, 1);
  for (size_t i = 0; i < 3; ++i) {
    // Tilt acos(sqrt(2/3)) = 35.264 deg; tolerance: double rounding of acos.
    EXPECT_NEAR(std::acos(a[i].dot(z)) / kDeg, 35.26438968, 1e-7) << i;
    EXPECT_NEAR(a[i].norm(), 1.0, 1e-15);
    for (size_t j = i + 1; j < 3; ++j) {
      EXPECT_NEAR(std::acos(a[i].dot(a[j])) / kDeg, 60.0, 1e-9) << i << " " << j;
      const Eigen::Vector2d pi(a[i].x(), a[i].y()), pj(a[j].x(), a[j].y());
      EXPECT_NEAR(std::acos(pi.normalized().dot(pj.normalized())) / kDeg, 120.0, 1e-9);
    }
  }
  // Ph_m looks towards sensor +y, Ph_r towards +x (and -y), Ph_l towards -x.
  EXPECT_NEAR(a[kPhM].x(), 0.0, 1e-15);
  EXPECT_GT(a[kPhM].y(), 0.5);
  EXPECT_GT(a[kPhR].x(), 0.4);
  EXPECT_LT(a[kPhL].x(), -0.4);
}

TEST(OpticsTest, LambertianOrderOf60DegHalfAngleIsOne) {
  EXPECT_NEAR(hc::sim::lambertian_order(60), 1.0, 1e-12);
  // 30 deg: m = ln 2 / -ln cos 30 = 4.818, and cos^m(30 deg) = 1/2.
  const double m = hc::sim::lambertian_order(30);
  EXPECT_NEAR(m, 4.818841, 1e-6);
  EXPECT_NEAR(std::pow(std::cos(30 * kDeg), m), 0.5, 1e-12);
}

TEST(OpticsTest, SensorAtTheHalfAngleOffTheLedAxisReceivesHalfTheIrradiance) {
  hc::sim::LedEmitter e;
  e.position = {0, 0, 2};
  e.axis = {0, 0, -1};
  e.half_angle_deg = 60;
  const double on_axis = hc::sim::irradiance({0, 0, 0}, e);
  EXPECT_NEAR(on_axis, 0.06 / 4, 1e-15);
  e.axis = Eigen::Vector3d(std::sin(60 * kDeg), 0, -std::cos(60 * kDeg));
  EXPECT_NEAR(hc::sim::irradiance({0, 0, 0}, e) / on_axis, 0.5, 1e-12);
  e.axis = {0, 0, 1};  // emitting away from the sensor
  EXPECT_EQ(hc::sim::irradiance({0, 0, 0}, e), 0.0);
}

TEST(SensitivityTest, CosineAtKnownAngles) {
  SensorParams s;
  EXPECT_EQ(hc::sim::sensitivity(s, 0), 1.0);
  EXPECT_NEAR(hc::sim::sensitivity(s, 60), 0.5, 1e-15);   // FWHM 120 deg
  EXPECT_NEAR(hc::sim::sensitivity(s, -60), 0.5, 1e-15);  // symmetric
  EXPECT_NEAR(hc::sim::sensitivity(s, 35.26438968), std::sqrt(2.0 / 3.0), 1e-9);
  EXPECT_NEAR(hc::sim::sensitivity(s, 90), 0.0, 1e-15);
  EXPECT_EQ(hc::sim::sensitivity(s, 120), 0.0);  // behind the photodiode
  EXPECT_EQ(hc::sim::sensitivity(s, 180), 0.0);
}

TEST(SensitivityTest, LedOnOnePhotodiodeAxisGivesTheOthersHalf) {
  // Any two axes are 60 deg apart and cos 60 = 1/2.
  const Eigen::Vector3d led = 2.0 * hc::sim::photodiode_axes()[kPhM];
  const auto i = currents(Pose(), led);
  const double full = 0.06 / 4 * 7.5e-6 * 0.6;  // A: 60 mW/sr at 2 m on a BPV22F
  // The LED's axis is (0, 0, -1), so the sensor is 35.26 deg off it: a cos^1 emission factor.
  const double emit = std::sqrt(2.0 / 3.0);
  EXPECT_NEAR(i[kPhM], full * emit, full * 1e-12);
  EXPECT_NEAR(i[kPhL], full * emit / 2, full * 1e-12);
  EXPECT_NEAR(i[kPhR], full * emit / 2, full * 1e-12);
}

TEST(SensitivityTest, TableInterpolatesLinearlyAndIsZeroBeyondItsLastAngle) {
  SensorParams s;
  s.sensitivity = SensitivityKind::Table;
  s.table = {{0, 1.0}, {40, 0.8}, {80, 0.2}};
  EXPECT_EQ(hc::sim::sensitivity(s, 0), 1.0);
  EXPECT_NEAR(hc::sim::sensitivity(s, 20), 0.9, 1e-15);
  EXPECT_EQ(hc::sim::sensitivity(s, 40), 0.8);
  EXPECT_NEAR(hc::sim::sensitivity(s, 70), 0.35, 1e-15);
  EXPECT_EQ(hc::sim::sensitivity(s, 80), 0.2);
  EXPECT_EQ(hc::sim::sensitivity(s, 80.001), 0.0);
  EXPECT_NEAR(hc::sim::sensitivity(s, -20), 0.9, 1e-15);
}

TEST(SensitivityTest, Fig3TableIsANearCosineBellWithFwhm120Deg) {
  SensorParams s;
  s.sensitivity = SensitivityKind::Table;
  s.table = hc::sim::fig3_sensitivity_table();
  EXPECT_EQ(hc::sim::sensitivity(s, 0), 1.0);
  EXPECT_EQ(hc::sim::sensitivity(s, 60), 0.5);
  EXPECT_EQ(hc::sim::sensitivity(s, 90), 0.0);
  double prev = 2;
  for (double a = 0; a <= 90; a += 0.5) {
    const double v = hc::sim::sensitivity(s, a);
    EXPECT_LE(v, prev) << a;  // monotonic
    // Close to the cosine (the paper: the cosine "fits well"): within 0.06 everywhere.
    EXPECT_NEAR(v, std::cos(a * kDeg), 0.06) << a;
    prev = v;
  }
}

TEST(SensitivityTest, TableSensitivityIsWhatThePhotocurrentsUse) {
  SensorParams s;
  s.sensitivity = SensitivityKind::Table;
  s.table = hc::sim::fig3_sensitivity_table();
  const auto cos_i = currents(Pose(), {0, 0, 2});
  const auto tab_i = currents(Pose(), {0, 0, 2}, s);
  // On the boresight every photodiode is 35.26 deg off axis: table 0.89 - 0.10 * 0.5264.
  const double expect = 0.89 - 0.10 * (35.26438968 - 30) / 10;
  for (size_t k = 0; k < 3; ++k)
    EXPECT_NEAR(tab_i[k] / cos_i[k], expect / std::sqrt(2.0 / 3.0), 1e-9) << k;
}

// ---------------------------------------------------------------------------------------------
// Photocurrents

TEST(WorldTest, DoublingTheDistanceQuartersTheCurrent) {
  for (const Eigen::Vector3d& dir : {Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0.3, -0.2, 1)}) {
    const auto near = currents(Pose(), 1.0 * dir);
    const auto far = currents(Pose(), 2.0 * dir);
    for (size_t k = 0; k < 3; ++k) EXPECT_NEAR(far[k] / near[k], 0.25, 1e-12) << k;
  }
}

TEST(WorldTest, ThreePhotodiodesAreEqualWithTheLedOnTheBoresight) {
  WorldParams p = xy_table();
  p.led[1].position = {0, 0, 1.73};
  const SynthesisPoint pt = World(p, 0.1).point(0);
  EXPECT_GT(pt.env[kPhL][1], 0);
  EXPECT_EQ(pt.env[kPhL][1], pt.env[kPhR][1]);
  EXPECT_EQ(pt.env[kPhL][1], pt.env[kPhM][1]);
}

TEST(WorldTest, XyTableDefaultGives98nAPerPhotodiodeOnAxis) {
  // 0.06 W/sr / (1.5 m)^2 * 7.5 mm^2 * 0.6 A/W * cos 35.26 deg = 97.98 nA.
  const World w(xy_table(), 0.1);
  const SynthesisPoint pt = w.point(0);
  for (int pd = 0; pd < 3; ++pd) {
    EXPECT_EQ(pt.env[pd][1], 97980) << pd;
    EXPECT_EQ(pt.env[pd][0], 0) << pd;  // the 11 kHz LED is not lit
    EXPECT_EQ(pt.ambient[pd], 0) << pd;
  }
}

TEST(WorldTest, RobotBarLedTwoMetresAboveGives55nAPerPhotodiode) {
  WorldParams p;  // default LEDs: (0, 0, 2) pointing down
  const SynthesisPoint pt = World(p, 0.1).point(0);
  for (int pd = 0; pd < 3; ++pd) {
    EXPECT_EQ(pt.env[pd][0], 55114) << pd;  // 0.06 / 4 * 7.5e-6 * 0.6 * sqrt(2/3) A
    EXPECT_EQ(pt.env[pd][1], 55114) << pd;
  }
}

TEST(WorldTest, OneDegreeOfTiltAtTwoMetresActsLikeA35mmLateralMove) {
  // 2 m * tan(1 deg) = 34.9 mm. The difference-over-sum ratios depend only on the direction to
  // the LED in the sensor frame, so tilting by 1 deg and moving sideways by 34.9 mm give the same
  // ratios (to rounding); the distance and emission factors cancel.
  const Eigen::Vector3d led(0, 0, 2);
  const double d = 2 * std::tan(1 * kDeg);
  EXPECT_NEAR(d, 0.0349, 1e-4);
  const auto level = currents(Pose(), led);
  EXPECT_NEAR(s_phi(level), 0.0, 1e-15);

  Pose pitched;
  pitched.pitch = 1 * kDeg;  // boresight tilts towards +x: the LED appears towards -x
  Pose moved_x;
  moved_x.position = {d, 0, 0};
  const double sp = s_phi(currents(pitched, led));
  EXPECT_NEAR(sp, s_phi(currents(moved_x, led)), 1e-12);
  EXPECT_NEAR(s_psi(currents(pitched, led)), s_psi(currents(moved_x, led)), 1e-12);
  // A clear change: S_phi = -tan(1 deg) * 0.5 / sqrt(2/3) = -0.01069 (Ph_r and Ph_l have axis
  // components +-0.5 along x and sqrt(2/3) along the boresight).
  EXPECT_NEAR(sp, -std::tan(1 * kDeg) * 0.5 / std::sqrt(2.0 / 3.0), 1e-6);

  Pose rolled;
  rolled.roll = 1 * kDeg;  // boresight tilts towards -y: the LED appears towards +y
  Pose moved_y;
  moved_y.position = {0, -d, 0};
  const double ss = s_psi(currents(rolled, led));
  EXPECT_NEAR(ss, s_psi(currents(moved_y, led)), 1e-12);
  EXPECT_NEAR(s_phi(currents(rolled, led)), s_phi(currents(moved_y, led)), 1e-12);
  EXPECT_NEAR(ss, 0.00923, 1e-5);  // S_psi for 1 deg of roll
}

TEST(WorldTest, HeadingOf120DegPermutesThePhotodiodes) {
  // Turning the sensor by 120 deg about its boresight brings Ph_l where Ph_r was, Ph_r where
  // Ph_m was, Ph_m where Ph_l was.
  const Eigen::Vector3d led(0.3, 0.2, 2);
  const auto a = currents(Pose(), led);
  Pose turned;
  turned.yaw = 120 * kDeg;
  const auto b = currents(turned, led);
  EXPECT_NEAR(b[kPhL], a[kPhR], a[kPhR] * 1e-12);
  EXPECT_NEAR(b[kPhR], a[kPhM], a[kPhM] * 1e-12);
  EXPECT_NEAR(b[kPhM], a[kPhL], a[kPhL] * 1e-12);
}

TEST(WorldTest, AmbientDcIsTheSameOnEveryPhotodiode) {
  WorldParams p = xy_table();
  p.ambient = hc::sim::ambient_preset("daylight");
  const SynthesisPoint pt = World(p, 0.1).point(3);
  for (int pd = 0; pd < 3; ++pd) EXPECT_EQ(pt.ambient[pd], 5000000) << pd;  // 5 uA in pA
}

TEST(WorldTest, CurrentsClampAtTheSynthesisLimit) {
  WorldParams p = xy_table();
  p.led[1].position = {0, 0, 0.01};  // 1 cm: 2.2 mA, above the 500 uA envelope limit
  const SynthesisPoint pt = World(p, 0.1).point(0);
  for (int pd = 0; pd < 3; ++pd) EXPECT_EQ(pt.env[pd][1], kSynthesisMaxPointPa) << pd;
}

TEST(WorldTest, LedOutsideTheFieldOfViewGivesZero) {
  // Below the horizon of an up-looking sensor, more than 125 deg off the boresight.
  const auto i = currents(Pose(), {0, 0, -1});
  for (size_t k = 0; k < 3; ++k) EXPECT_EQ(i[k], 0.0) << k;
  LedParams l;
  l.lit = false;
  const auto off = led_photocurrents(Pose(), l, SensorParams());
  for (size_t k = 0; k < 3; ++k) EXPECT_EQ(off[k], 0.0) << k;
}

// ---------------------------------------------------------------------------------------------
// Trajectories

TEST(TrajectoryTest, RasterPositionsAtKnownTimes) {
  WorldParams p = xy_table();
  p.trajectory.kind = TrajectoryKind::Raster;
  p.trajectory.center = {0.1, -0.2, 0.05};
  p.trajectory.width_x_m = 0.6;
  p.trajectory.width_y_m = 0.4;
  p.trajectory.rows = 3;  // y = -0.4, -0.2, 0.0
  p.trajectory.speed_m_s = 0.2;
  const World w(p, 30);
  // One pass: 3 rows of 0.6 m + 2 steps of 0.2 m = 2.2 m = 11 s; then retraced: period 22 s.
  const struct {
    double t, x, y;
  } cases[] = {
      {0, -0.2, -0.4}, {1.5, 0.1, -0.4},   {3, 0.4, -0.4},    {3.5, 0.4, -0.3},  {4, 0.4, -0.2},
      {5, 0.2, -0.2},  {7, -0.2, -0.2},    {7.5, -0.2, -0.1}, {8, -0.2, 0.0},    {11, 0.4, 0.0},
      {12, 0.2, 0.0},  {14.5, -0.2, -0.1}, {22, -0.2, -0.4},  {25.5, 0.4, -0.3},
  };
  for (const auto& c : cases) {
    const Pose pose = w.pose_at(c.t);
    EXPECT_NEAR(pose.position.x(), c.x, 1e-9) << "t = " << c.t;
    EXPECT_NEAR(pose.position.y(), c.y, 1e-9) << "t = " << c.t;
    EXPECT_NEAR(pose.position.z(), 0.05, 1e-12) << "t = " << c.t;
    EXPECT_EQ(pose.yaw, 0.0);
  }
}

TEST(TrajectoryTest, RasterWithOneRowRunsAlongTheCentreLine) {
  WorldParams p = xy_table();
  p.trajectory.kind = TrajectoryKind::Raster;
  p.trajectory.center = {0, 0.3, 0};
  p.trajectory.width_x_m = 1.0;
  p.trajectory.width_y_m = 0.0;
  p.trajectory.rows = 1;
  p.trajectory.speed_m_s = 0.5;
  const World w(p, 10);
  EXPECT_NEAR(w.pose_at(0).position.x(), -0.5, 1e-9);
  EXPECT_NEAR(w.pose_at(1).position.x(), 0.0, 1e-9);
  EXPECT_NEAR(w.pose_at(2).position.x(), 0.5, 1e-9);
  EXPECT_NEAR(w.pose_at(3).position.x(), 0.0, 1e-9);  // coming back
  EXPECT_NEAR(w.pose_at(4).position.x(), -0.5, 1e-9);
  EXPECT_NEAR(w.pose_at(3).position.y(), 0.3, 1e-12);
}

TEST(TrajectoryTest, CirclePositionsAtKnownTimes) {
  WorldParams p;
  p.trajectory.kind = TrajectoryKind::Circle;
  p.trajectory.center = {0.2, 0.1, 0};
  p.trajectory.radius_m = 1.0;
  p.trajectory.period_s = 20;
  const World w(p, 25);
  const double h = std::sqrt(0.5);
  const struct {
    double t, x, y;
  } cases[] = {{0, 1.2, 0.1},   {2.5, 0.2 + h, 0.1 + h}, {5, 0.2, 1.1},
               {10, -0.8, 0.1}, {15, 0.2, -0.9},         {20, 1.2, 0.1}};
  for (const auto& c : cases) {
    const Pose pose = w.pose_at(c.t);
    EXPECT_NEAR(pose.position.x(), c.x, 1e-9) << "t = " << c.t;
    EXPECT_NEAR(pose.position.y(), c.y, 1e-9) << "t = " << c.t;
    EXPECT_EQ(pose.position.z(), 0.0);
  }
}

TEST(TrajectoryTest, CircleHeadingIsASinusoidAroundTheConstantHeading) {
  WorldParams p;
  p.trajectory.kind = TrajectoryKind::Circle;
  p.trajectory.heading_deg = 10;
  p.trajectory.heading_amp_deg = 30;
  p.trajectory.heading_period_s = 10;
  const World w(p, 20);
  EXPECT_NEAR(w.pose_at(0).yaw, 10 * kDeg, 1e-12);
  EXPECT_NEAR(w.pose_at(2.5).yaw, 40 * kDeg, 1e-12);
  EXPECT_NEAR(w.pose_at(5).yaw, 10 * kDeg, 1e-12);
  EXPECT_NEAR(w.pose_at(7.5).yaw, -20 * kDeg, 1e-12);
  EXPECT_NEAR(w.pose_at(1).yaw, (10 + 30 * std::sin(2 * kPi / 10)) * kDeg, 1e-12);
  EXPECT_EQ(w.truth_at(2.5).heading_urad, 698132);  // 40 deg
}

TEST(TrajectoryTest, WaypointsInterpolateLinearlyAndHoldTheEnds) {
  const std::string csv = temp_file("wp_ok.csv",
                                    "t_s,x_m,y_m,z_m,heading_deg\n"
                                    "1.0,0.0,0.0,0.0,0\n"
                                    "3.0,1.0,-0.5,0.25,90\n"
                                    "4.0,1.0,0.5,0.25,-90\n");
  WorldParams p;
  p.trajectory.kind = TrajectoryKind::Waypoints;
  p.trajectory.waypoints_csv = csv;
  const World w(p, 6);
  ASSERT_EQ(w.params().trajectory.waypoints.size(), 3u);
  const struct {
    double t, x, y, z, heading_deg;
  } cases[] = {{0, 0, 0, 0, 0},
               {1, 0, 0, 0, 0},
               {2, 0.5, -0.25, 0.125, 45},
               {3, 1, -0.5, 0.25, 90},
               {3.25, 1, -0.25, 0.25, 45},
               {4, 1, 0.5, 0.25, -90},
               {5.5, 1, 0.5, 0.25, -90}};
  for (const auto& c : cases) {
    const Pose pose = w.pose_at(c.t);
    EXPECT_NEAR(pose.position.x(), c.x, 1e-9) << "t = " << c.t;
    EXPECT_NEAR(pose.position.y(), c.y, 1e-9) << "t = " << c.t;
    EXPECT_NEAR(pose.position.z(), c.z, 1e-9) << "t = " << c.t;
    EXPECT_NEAR(pose.yaw, c.heading_deg * kDeg, 1e-12) << "t = " << c.t;
  }
  std::filesystem::remove(csv);
}

// ---------------------------------------------------------------------------------------------
// Waypoint CSV errors

TEST(WaypointsTest, CommentsBlankLinesAndCrlfAreAccepted) {
  const auto w = hc::sim::parse_waypoints(
      "# robot path\r\n t_s, x_m ,y_m,z_m,heading_deg\r\n\r\n0,1,2,3,4\r\n# "
      "pause\n2.5,+1e-1,0,0,-4\n",
      "path.csv");
  ASSERT_EQ(w.size(), 2u);
  EXPECT_EQ(w[0][3], 3.0);
  EXPECT_EQ(w[1][0], 2.5);
  EXPECT_EQ(w[1][1], 0.1);
  EXPECT_EQ(w[1][4], -4.0);
}

TEST(WaypointsTest, MissingFileThrowsNamingIt) {
  hc::sim::TrajectoryParams t;
  t.waypoints_csv = "/nonexistent/dir/path.csv";
  const std::string m = runtime_error_of([&] { hc::sim::load_waypoints(t); });
  EXPECT_NE(m.find("/nonexistent/dir/path.csv: cannot open"), std::string::npos) << m;
}

TEST(WaypointsTest, BadRowThrowsWithFileLineAndColumn) {
  const std::string m = runtime_error_of([] {
    hc::sim::parse_waypoints("t_s,x_m,y_m,z_m,heading_deg\n0,0,0,0,0\n1,0,abc,0,0\n", "p.csv");
  });
  EXPECT_NE(m.find("p.csv:3:5: column y_m: 'abc' is not a number"), std::string::npos) << m;
}

TEST(WaypointsTest, NonFiniteValueThrowsWithFileAndLine) {
  const std::string m = runtime_error_of(
      [] { hc::sim::parse_waypoints("t_s,x_m,y_m,z_m,heading_deg\n0,0,0,nan,0\n", "p.csv"); });
  EXPECT_NE(m.find("p.csv:2:7: column z_m: 'nan' is not finite"), std::string::npos) << m;
}

TEST(WaypointsTest, TruncatedRowThrowsWithFileAndLine) {
  const std::string m = runtime_error_of(
      [] { hc::sim::parse_waypoints("t_s,x_m,y_m,z_m,heading_deg\n0,0,0,0,0\n1,0,0\n", "p.csv"); });
  EXPECT_NE(m.find("p.csv:3: expected 5 fields"), std::string::npos) << m;
  EXPECT_NE(m.find("got 3"), std::string::npos) << m;
}

TEST(WaypointsTest, NonIncreasingTimeThrowsWithFileAndLine) {
  const std::string m = runtime_error_of([] {
    hc::sim::parse_waypoints("t_s,x_m,y_m,z_m,heading_deg\n0,0,0,0,0\n2,0,0,0,0\n2,1,0,0,0\n",
                             "p.csv");
  });
  EXPECT_NE(m.find("p.csv:4: t_s = 2 is not greater than the previous row's t_s = 2"),
            std::string::npos)
      << m;
}

TEST(WaypointsTest, WrongHeaderOrNoRowsThrows) {
  std::string m =
      runtime_error_of([] { hc::sim::parse_waypoints("t,x,y,z,heading\n0,0,0,0,0\n", "p.csv"); });
  EXPECT_NE(m.find("p.csv:1: the header must be 't_s,x_m,y_m,z_m,heading_deg'"), std::string::npos)
      << m;
  m = runtime_error_of([] { hc::sim::parse_waypoints("t_s,x_m,y_m,z_m,heading_deg\n", "p.csv"); });
  EXPECT_NE(m.find("no waypoints after the header"), std::string::npos) << m;
  m = runtime_error_of([] { hc::sim::parse_waypoints("", "p.csv"); });
  EXPECT_NE(m.find("p.csv: no header"), std::string::npos) << m;
}

TEST(WaypointsTest, WorldWithABadCsvThrowsTheParseError) {
  const std::string csv = temp_file("wp_bad.csv", "t_s,x_m,y_m,z_m,heading_deg\n0,0,0,0\n");
  WorldParams p;
  p.trajectory.kind = TrajectoryKind::Waypoints;
  p.trajectory.waypoints_csv = csv;
  const std::string m = runtime_error_of([&] { World w(p, 1); });
  EXPECT_NE(m.find(csv + ":2: expected 5 fields"), std::string::npos) << m;
  std::filesystem::remove(csv);
}

// ---------------------------------------------------------------------------------------------
// Vibration, truth, determinism

TEST(VibrationTest, RollAndPitchSinusoidsAtKnownTimes) {
  WorldParams p;
  p.vibration.roll_amp_deg = 2;
  p.vibration.pitch_amp_deg = 1;
  p.vibration.freq_hz = 8;
  const World w(p, 1);
  EXPECT_NEAR(w.pose_at(0).roll, 0.0, 1e-15);
  EXPECT_NEAR(w.pose_at(0).pitch, 1 * kDeg, 1e-15);
  EXPECT_NEAR(w.pose_at(1.0 / 32).roll, 2 * kDeg, 1e-15);  // a quarter period
  EXPECT_NEAR(w.pose_at(1.0 / 32).pitch, 0.0, 1e-15);
  EXPECT_NEAR(w.pose_at(3.0 / 32).roll, -2 * kDeg, 1e-15);
  EXPECT_NEAR(w.pose_at(0.01).roll, 2 * kDeg * std::sin(2 * kPi * 0.08), 1e-15);
  EXPECT_EQ(w.truth_at(1.0 / 32).roll_urad, 34907);  // 2 deg
  EXPECT_EQ(w.truth_at(0).pitch_urad, 17453);        // 1 deg
}

TEST(VibrationTest, JitterIsHeldForOneMillisecondAndHasTheRequestedRms) {
  WorldParams p;
  p.vibration.jitter_deg = 0.5;
  const World w(p, 20);
  EXPECT_EQ(w.pose_at(0.0101).roll, w.pose_at(0.0109).roll);
  EXPECT_EQ(w.pose_at(0.010).pitch, w.pose_at(0.0109).pitch);
  EXPECT_NE(w.pose_at(0.0109).roll, w.pose_at(0.0111).roll);
  double sr = 0, srr = 0, spp = 0, srp = 0;
  const int n = 20000;
  for (int j = 0; j < n; ++j) {
    const Pose pose = w.pose_at(j / 1000.0);
    sr += pose.roll;
    srr += pose.roll * pose.roll;
    spp += pose.pitch * pose.pitch;
    srp += pose.roll * pose.pitch;
  }
  const double sigma = 0.5 * kDeg;
  // Statistical bounds for 20000 independent samples: the rms estimate has a relative standard
  // error of 1/sqrt(2n) = 0.5 %, the mean sigma/sqrt(n) = 0.7 % sigma, the correlation
  // 1/sqrt(n) = 0.007; the bounds are about 6 standard errors.
  EXPECT_NEAR(std::sqrt(srr / n) / sigma, 1.0, 0.03);
  EXPECT_NEAR(std::sqrt(spp / n) / sigma, 1.0, 0.03);
  EXPECT_NEAR(sr / n / sigma, 0.0, 0.04);
  EXPECT_NEAR(srp / std::sqrt(srr * spp), 0.0, 0.04);
}

TEST(TruthTest, IntegersInMicrometresAndMicroradians) {
  WorldParams p;
  p.trajectory.center = {0.1234567, -0.5, 1.25};
  p.trajectory.heading_deg = 10;
  p.led[0].position = {0, 0, 3};
  p.led[1].position = {0, 0, 3};
  const Truth t = World(p, 1).truth_at(0.01);
  EXPECT_EQ(t.t_us, 10000);
  EXPECT_EQ(t.x_um, 123457);
  EXPECT_EQ(t.y_um, -500000);
  EXPECT_EQ(t.z_um, 1250000);
  EXPECT_EQ(t.heading_urad, 174533);
  EXPECT_EQ(t.roll_urad, 0);
  EXPECT_EQ(t.pitch_urad, 0);
}

namespace {
WorldParams robot_with_vibration(uint64_t seed) {
  WorldParams p;
  p.led[0].frequency_hz = 5000;
  p.led[0].position = {-0.25, 0, 2};
  p.led[1].frequency_hz = 11000;
  p.led[1].position = {0.25, 0, 2};
  p.trajectory.kind = TrajectoryKind::Circle;
  p.trajectory.radius_m = 1.0;
  p.trajectory.heading_amp_deg = 20;
  p.vibration.roll_amp_deg = 0.5;
  p.vibration.pitch_amp_deg = 0.3;
  p.vibration.jitter_deg = 0.2;
  p.ambient = hc::sim::ambient_preset("half_light");
  p.seed = seed;
  return p;
}
}  // namespace

TEST(DeterminismTest, SameSeedGivesTheSamePointsAndTruth) {
  const World a(robot_with_vibration(7), 3), b(robot_with_vibration(7), 3);
  const World c(robot_with_vibration(8), 3);
  int differ = 0;
  for (uint64_t j = 0; j <= 3001; ++j) {
    const SynthesisPoint pa = a.point(j), pb = b.point(j), pc = c.point(j);
    for (int pd = 0; pd < 3; ++pd) {
      for (int k = 0; k < 2; ++k) {
        EXPECT_EQ(pa.env[pd][k], pb.env[pd][k]) << j;
        differ += pa.env[pd][k] != pc.env[pd][k];
      }
      EXPECT_EQ(pa.ambient[pd], pb.ambient[pd]);
    }
  }
  for (int f = 0; f <= 300; ++f) {
    const Truth ta = a.truth_at(f * 0.01), tb = b.truth_at(f * 0.01);
    EXPECT_EQ(ta.x_um, tb.x_um);
    EXPECT_EQ(ta.y_um, tb.y_um);
    EXPECT_EQ(ta.heading_urad, tb.heading_urad);
    EXPECT_EQ(ta.roll_urad, tb.roll_urad);
    EXPECT_EQ(ta.pitch_urad, tb.pitch_urad);
  }
  EXPECT_GT(differ, 1000);  // another seed, another jitter
}

TEST(DeterminismTest, PinnedPointsOfTheRobotScenario) {
  // Guards the world model's output against unintended change. The jitter comes from integer
  // Xoshiro256** draws; the geometry is double arithmetic with libm (glibc, x86-64 here), whose
  // last-bit differences elsewhere could move a value by 1 pA.
  const World w(robot_with_vibration(7), 3);
  const SynthesisPoint p0 = w.point(0), p1 = w.point(1234);
  const int32_t want0[3][2] = {{39378, 52079}, {17452, 32460}, {28500, 42395}};
  const int32_t want1[3][2] = {{40284, 52846}, {18355, 33585}, {27775, 38314}};
  for (int pd = 0; pd < 3; ++pd) {
    for (int k = 0; k < 2; ++k) {
      EXPECT_EQ(p0.env[pd][k], want0[pd][k]) << pd << " " << k;
      EXPECT_EQ(p1.env[pd][k], want1[pd][k]) << pd << " " << k;
    }
    EXPECT_EQ(p0.ambient[pd], 500000);  // half_light: 0.5 uA
  }
}

// ---------------------------------------------------------------------------------------------
// Ambient presets

TEST(AmbientTest, PresetsHaveTheDocumentedValues) {
  const AmbientParams dark = hc::sim::ambient_preset("dark");
  EXPECT_EQ(dark.dc_a, 0.0);
  EXPECT_EQ(dark.flicker.depth_q15, 0);
  EXPECT_EQ(dark.ballast.depth_q15, 0);
  EXPECT_EQ(dark.pwm.depth_q15, 0);

  const AmbientParams half = hc::sim::ambient_preset("half_light");
  EXPECT_EQ(half.dc_a, 0.5e-6);
  EXPECT_EQ(half.flicker.depth_q15, 3277);  // 10 % incandescent
  EXPECT_EQ(half.flicker.mains_mhz, 50000u);

  const AmbientParams day = hc::sim::ambient_preset("daylight");
  EXPECT_EQ(day.dc_a, 5e-6);
  EXPECT_EQ(day.flicker.depth_q15, 0);

  const AmbientParams mains = hc::sim::ambient_preset("mains_flicker");
  EXPECT_EQ(mains.dc_a, 1e-6);
  EXPECT_EQ(mains.flicker.depth_q15, 9830);  // 30 %
  EXPECT_EQ(mains.flicker.harmonics_q15, (std::vector<int32_t>{32768, 6554, 2809, 1560}));

  const AmbientParams fl = hc::sim::ambient_preset("fluorescent");
  EXPECT_EQ(fl.dc_a, 1e-6);
  EXPECT_EQ(fl.ballast.freq_mhz, 40000000u);
  EXPECT_EQ(fl.ballast.depth_q15, 3277);  // 10 %
  EXPECT_EQ(fl.flicker.depth_q15, 1638);  // 5 %

  const AmbientParams led = hc::sim::ambient_preset("led_lamp");
  EXPECT_EQ(led.dc_a, 1e-6);
  EXPECT_EQ(led.pwm.freq_mhz, 1000000u);
  EXPECT_EQ(led.pwm.depth_q15, 16384);  // 50 %
  EXPECT_EQ(led.flicker.depth_q15, 0);

  for (const auto& n : hc::sim::ambient_preset_names()) {
    EXPECT_EQ(hc::sim::ambient_preset(n).preset, n);
    hc::SynthesisParams sp;
    const AmbientParams a = hc::sim::ambient_preset(n);
    sp.flicker = a.flicker;
    sp.ballast = a.ballast;
    sp.pwm = a.pwm;
    EXPECT_NO_THROW(hc::validate(sp)) << n;
  }
}

TEST(AmbientTest, UnknownPresetThrowsListingTheValidOnes) {
  try {
    hc::sim::ambient_preset("disco");
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("'disco'"), std::string::npos) << m;
    for (const auto& n : hc::sim::ambient_preset_names())
      EXPECT_NE(m.find(n), std::string::npos) << n;
  }
}

// ---------------------------------------------------------------------------------------------
// Validation

TEST(ValidationTest, LedBehindTheSensorForTheWholeRunIsRejected) {
  WorldParams p = xy_table();
  p.led[1].position = {0, 0, -2};  // below an up-looking sensor, pointing up at it
  p.led[1].axis = {0, 0, 1};
  const std::string m = world_error(p, 5);
  EXPECT_NE(m.find("world.led[1] is behind the sensor for the whole run"), std::string::npos) << m;
  EXPECT_NE(m.find("the LED is 180 deg off the boresight"), std::string::npos) << m;
  EXPECT_NE(m.find("501 instants sampled every 10 ms"), std::string::npos) << m;
}

TEST(ValidationTest, LedEmittingAwayFromTheSensorForTheWholeRunIsRejected) {
  WorldParams p = xy_table();
  p.led[1].axis = {0, 0, 1};  // above the sensor, but pointing at the ceiling
  const std::string m = world_error(p, 5);
  EXPECT_NE(m.find("world.led[1] is behind the sensor for the whole run"), std::string::npos) << m;
}

TEST(ValidationTest, LedLeavingTheFieldOfViewForPartOfTheRunIsAllowed) {
  // The sensor rises from 1 m below the LED to 1 m above it: seen at first, then not.
  WorldParams p = xy_table();
  p.led[1].position = {0, 0, 1};
  p.trajectory.kind = TrajectoryKind::Waypoints;
  p.trajectory.waypoints = {{0, 0.5, 0, 0, 0}, {1, 0.5, 0, 2, 0}};
  EXPECT_EQ(world_error(p, 1), "");
  const World w(p, 1);
  const SynthesisPoint start = w.point(0), end = w.point(1000);
  for (int pd = 0; pd < 3; ++pd) EXPECT_EQ(end.env[pd][1], 0) << pd;
  EXPECT_GT(start.env[kPhL][1], 0);  // the LED is towards sensor -x: Ph_l sees it
}

TEST(ValidationTest, LedCoincidingWithTheSensorIsRejected) {
  WorldParams p = xy_table();
  p.led[1].position = {0, 0, 0};
  const std::string m = world_error(p);
  EXPECT_NE(m.find("world.led[1].position must be at least 1 mm from the sensor"),
            std::string::npos)
      << m;
  // An LED that is not lit is absent: anywhere is fine.
  p.led[1].lit = false;
  EXPECT_EQ(world_error(p), "");
}

TEST(ValidationTest, NonPositiveDurationIsRejected) {
  for (const double d : {0.0, -1.0, std::nan(""), 1e9}) {
    const std::string m = world_error(xy_table(), d);
    EXPECT_NE(m.find("duration_s must be in (0, 3600] s"), std::string::npos) << d << ": " << m;
  }
}

TEST(ValidationTest, RasterWithNoRowsIsRejected) {
  WorldParams p = xy_table();
  p.trajectory.kind = TrajectoryKind::Raster;
  p.trajectory.rows = 0;
  EXPECT_NE(world_error(p).find("world.trajectory.rows must be >= 1, got 0"), std::string::npos);
}

TEST(ValidationTest, EveryBadParameterIsNamed) {
  const double nan = std::nan("");
  const double inf = std::numeric_limits<double>::infinity();
  const struct {
    std::function<void(WorldParams&)> set;
    std::string name;
  } cases[] = {
      {[](WorldParams& p) { p.sensor.photodiode.area_m2 = 0; }, "world.sensor.photodiode.area_m2"},
      {[](WorldParams& p) { p.sensor.photodiode.responsivity_a_w = -0.6; },
       "world.sensor.photodiode.responsivity_a_w"},
      {[](WorldParams& p) { p.sensor.dark_current_a = -2e-9; }, "world.sensor.dark_current_a"},
      {[](WorldParams& p) { p.sensor.sensitivity = SensitivityKind::Table; },
       "world.sensor.table must be at least two"},
      {[](WorldParams& p) {
         p.sensor.sensitivity = SensitivityKind::Table;
         p.sensor.table = {{5, 1}, {90, 0}};
       },
       "world.sensor.table[0].angle_deg"},
      {[](WorldParams& p) {
         p.sensor.sensitivity = SensitivityKind::Table;
         p.sensor.table = {{0, 1}, {90, 1.5}};
       },
       "world.sensor.table[1].response"},
      {[](WorldParams& p) {
         p.sensor.sensitivity = SensitivityKind::Table;
         p.sensor.table = {{0, 1}, {60, 0.5}, {60, 0.4}};
       },
       "world.sensor.table[2].angle_deg must be greater than the previous angle"},
      {[](WorldParams& p) { p.sensor.table = hc::sim::fig3_sensitivity_table(); },
       "world.sensor.table must be empty for sensitivity = cosine"},
      {[](WorldParams& p) { p.led[0].intensity_w_sr = -0.06; }, "world.led[0].intensity_w_sr"},
      {[](WorldParams& p) { p.led[1].half_angle_deg = 0; }, "world.led[1].half_angle_deg"},
      {[](WorldParams& p) { p.led[1].half_angle_deg = 90; }, "world.led[1].half_angle_deg"},
      {[nan](WorldParams& p) { p.led[0].position.x() = nan; }, "world.led[0].position"},
      {[](WorldParams& p) {
         p.led[0].axis = {0, 0, 0};
       },
       "world.led[0].axis"},
      {[](WorldParams& p) { p.led[0].frequency_hz = 0; }, "world.led[0].frequency_hz"},
      {[](WorldParams& p) { p.led[1].frequency_hz = 250000; }, "world.led[1].frequency_hz"},
      {[nan](WorldParams& p) { p.led[1].offset_ppm = nan; }, "world.led[1].offset_ppm"},
      {[](WorldParams& p) { p.ambient.dc_a = -1e-6; }, "world.ambient.dc_a"},
      {[](WorldParams& p) { p.ambient.preset = "disco"; }, "world.ambient.preset"},
      {[](WorldParams& p) { p.ambient.flicker.depth_q15 = 40000; },
       "world.ambient: synthesis.flicker.depth_q15"},
      {[inf](WorldParams& p) { p.trajectory.center.y() = inf; }, "world.trajectory.center"},
      {[](WorldParams& p) {
         p.trajectory.boresight = {0, 0, 0};
       },
       "world.trajectory.boresight"},
      {[nan](WorldParams& p) { p.trajectory.heading_deg = nan; }, "world.trajectory.heading_deg"},
      {[](WorldParams& p) {
         p.trajectory.kind = TrajectoryKind::Raster;
         p.trajectory.width_x_m = 0;
       },
       "world.trajectory.width_x_m"},
      {[](WorldParams& p) {
         p.trajectory.kind = TrajectoryKind::Raster;
         p.trajectory.width_y_m = -0.4;
       },
       "world.trajectory.width_y_m"},
      {[](WorldParams& p) {
         p.trajectory.kind = TrajectoryKind::Raster;
         p.trajectory.speed_m_s = 0;
       },
       "world.trajectory.speed_m_s"},
      {[](WorldParams& p) {
         p.trajectory.kind = TrajectoryKind::Circle;
         p.trajectory.radius_m = -0.5;
       },
       "world.trajectory.radius_m"},
      {[](WorldParams& p) {
         p.trajectory.kind = TrajectoryKind::Circle;
         p.trajectory.period_s = 0;
       },
       "world.trajectory.period_s"},
      {[](WorldParams& p) {
         p.trajectory.kind = TrajectoryKind::Circle;
         p.trajectory.heading_period_s = -10;
       },
       "world.trajectory.heading_period_s"},
      {[](WorldParams& p) { p.trajectory.kind = TrajectoryKind::Waypoints; },
       "world.trajectory.waypoints_csv"},
      {[](WorldParams& p) {
         p.trajectory.kind = TrajectoryKind::Waypoints;
         p.trajectory.waypoints = {{0, 0, 0, 0, 0}, {0, 1, 0, 0, 0}};
       },
       "world.trajectory.waypoints[1].t_s"},
      {[](WorldParams& p) { p.vibration.roll_amp_deg = -1; }, "world.vibration.roll_amp_deg"},
      {[](WorldParams& p) { p.vibration.pitch_amp_deg = 60; }, "world.vibration.pitch_amp_deg"},
      {[](WorldParams& p) { p.vibration.freq_hz = 0; }, "world.vibration.freq_hz"},
      {[](WorldParams& p) { p.vibration.jitter_deg = 20; }, "world.vibration.jitter_deg"},
  };
  for (const auto& c : cases) {
    WorldParams p = xy_table();
    c.set(p);
    const std::string m = world_error(p);
    EXPECT_NE(m.find(c.name), std::string::npos)
        << "expected '" << c.name << "', got '" << m << "'";
  }
}
