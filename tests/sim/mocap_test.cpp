#include "sim/mocap.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>

#include "sim/frames.hpp"
#include "sim/vector_set.hpp"

namespace fs = std::filesystem;
using namespace hc::sim;

namespace {

const fs::path kRepo = fs::path(__FILE__).parent_path().parent_path().parent_path();
constexpr double kPi = std::numbers::pi;

template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const MocapError& e) {
    return e.what();
  }
  return "";
}

// A committed set as a recording would hold it (t_s = frame n's end minus frame 0's end, the
// board's outputs) and its truth (frame centres on the set's clock).
struct SetRun {
  std::vector<SensorFrame> frames;
  std::vector<double> tt, tx, ty, th;
  LedPosition led;
  int32_t z_um = 0;
};
SetRun load_set(const std::string& name) {
  const hc::vec::VectorSet set((kRepo / "vectors" / "sets" / name).string());
  const hc::vec::Table fr = set.load("frames"), tr = set.load("truth");
  const FirmwareSetup fw = firmware_setup_from_json(set.manifest().at("firmware"), name);
  SetRun r;
  r.z_um = fw.config.z_um;
  r.led = {1e-6 * static_cast<double>(fw.led_xy_um[0][0]),
           1e-6 * static_cast<double>(fw.led_xy_um[0][1]), 1e-6 * fw.config.z_um};
  for (size_t i = 0; i < fr.rows(); ++i) {
    SensorFrame f;
    f.t_s = 0.01 * static_cast<double>(i);
    f.frame_index = static_cast<uint32_t>(fr.at(i, fr.col("frame")));
    f.heading_turns = static_cast<uint32_t>(fr.at(i, fr.col("heading_turns")));
    for (size_t k = 0; k < 2; ++k) {
      const std::string c = "c" + std::to_string(k) + "_";
      f.flags[k] = static_cast<uint8_t>(fr.at(i, fr.col(c + "flags")));
      f.s_phi_q29[k] = static_cast<int32_t>(fr.at(i, fr.col(c + "s_phi_q29")));
      f.s_psi_q29[k] = static_cast<int32_t>(fr.at(i, fr.col(c + "s_psi_q29")));
      f.x_um[k] = static_cast<int32_t>(fr.at(i, fr.col(c + "x_um")));
      f.y_um[k] = static_cast<int32_t>(fr.at(i, fr.col(c + "y_um")));
    }
    r.frames.push_back(f);
    r.tt.push_back(1e-6 * static_cast<double>(tr.at(i, tr.col("t_us"))));
    r.tx.push_back(1e-6 * static_cast<double>(tr.at(i, tr.col("x_um"))));
    r.ty.push_back(1e-6 * static_cast<double>(tr.at(i, tr.col("y_um"))));
    r.th.push_back(1e-6 * static_cast<double>(tr.at(i, tr.col("heading_urad"))));
  }
  return r;
}

// A smooth path that does not repeat: incommensurate sines.
void wander(double t, double* x, double* y) {
  *x = 0.3 * std::sin(2 * kPi * 0.13 * t) + 0.1 * std::sin(2 * kPi * 0.41 * t + 1.0);
  *y = 0.2 * std::sin(2 * kPi * 0.071 * t + 0.5) + 0.1 * std::sin(2 * kPi * 0.29 * t);
}

}  // namespace

TEST(MocapTest, ProjectCsvDropoutsAreEmptyFieldsAndEveryNumberIsRangeChecked) {
  const MocapTrack m = parse_mocap(
      "# sensor rigid body\nt_s,x_m,y_m,z_m,heading_rad\n0.00,0.1,0.2,0.0,0.0\n0.01,,,,\n"
      "0.02,0.3,0.4,0.0,3.1\n0.03,0.3,0.4,0.0,-3.1\n",
      "m.csv");
  EXPECT_EQ(m.rows, 4u);
  EXPECT_EQ(m.dropped, 1u);
  ASSERT_EQ(m.t_s.size(), 3u);
  EXPECT_NEAR(m.heading_rad[2], 2 * kPi - 3.1, 1e-12);  // unwrapped across +-pi
  EXPECT_NE(error_of([] {
              parse_mocap("t_s,x_m,y_m,z_m,heading_rad\n0,nan,0,0,0\n", "a");
            }).find("a:2: column 'x_m': 'nan' is not a finite number"),
            std::string::npos);
  EXPECT_NE(error_of([] {
              parse_mocap("t_s,x_m,y_m,z_m,heading_rad\n0,5000,0,0,0\n", "a");
            }).find("5000 is outside [-1000, 1000]"),
            std::string::npos);
  EXPECT_NE(error_of([] {
              parse_mocap("t_s,x_m,y_m,z_m,heading_rad\n0,0,0,0,0\n0,1,0,0,0\n", "a");
            }).find("a:3: time 0 s does not increase"),
            std::string::npos);
  EXPECT_NE(error_of([] {
              parse_mocap("t_s,x_m,y_m,heading_rad\n0,0,0,0\n", "a");
            }).find("missing column 'z_m'"),
            std::string::npos);
  EXPECT_NE(error_of([] {
              parse_mocap("t_s,x_m,y_m,z_m,heading_rad\n0,0,,0,0\n", "a");
            }).find("some pose fields are empty"),
            std::string::npos);
}

TEST(MocapTest, MotiveRigidBodyIsReadInItsYUpFrameAndMillimetres) {
  // A body turned 30 deg about Motive's vertical Y axis, at X = 100 mm, Y (up) = 50, Z = 200.
  const double a = 30 * kPi / 180;
  char row[256];
  std::snprintf(row, sizeof row, "%%d,%%.4f,0,%.9f,0,%.9f,100,50,200,0.0002\n", std::sin(a / 2),
                std::cos(a / 2));
  std::string text =
      "Format Version,1.23,Take Name,t1,Capture Frame Rate,120.000000,Export Frame "
      "Rate,120.000000,Rotation Type,Quaternion,Length Units,Millimeters,Coordinate "
      "Space,Global\n\n"
      ",Type,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid "
      "Body\n"
      ",Name,hypercube,hypercube,hypercube,hypercube,hypercube,hypercube,hypercube,hypercube\n"
      ",ID,1,1,1,1,1,1,1,1\n"
      ",,Rotation,Rotation,Rotation,Rotation,Position,Position,Position,Mean Marker Error\n"
      "Frame,Time (Seconds),X,Y,Z,W,X,Y,Z,\n";
  char line[256];
  for (int i = 0; i < 3; ++i) {
    std::snprintf(line, sizeof line, row, i, i / 120.0);
    text += line;
  }
  text += "3,0.0250,,,,,,,,\n";  // occluded
  const MocapTrack m = parse_mocap(text, "take.csv");
  EXPECT_EQ(m.format, MocapFormat::OptiTrackMotive);
  EXPECT_EQ(m.body, "hypercube");
  ASSERT_EQ(m.t_s.size(), 3u);
  EXPECT_EQ(m.dropped, 1u);
  EXPECT_NEAR(m.x_m[0], 0.1, 1e-12);
  EXPECT_NEAR(m.y_m[0], -0.2, 1e-12);  // world y = -Z
  EXPECT_NEAR(m.z_m[0], 0.05, 1e-12);  // world z = Y (up)
  EXPECT_NEAR(m.heading_rad[0], a, 1e-7);
  EXPECT_NE(error_of([&] {
              std::string t = text;
              t.replace(t.find("Quaternion"), 10, "XYZ");
              parse_mocap(t, "take.csv");
            }).find("only Quaternion is read"),
            std::string::npos);
  EXPECT_NE(error_of([&] {
              parse_mocap(text, "take.csv", "other");
            }).find("no rigid body 'other' (the file has hypercube)"),
            std::string::npos);
}

TEST(MocapTest, ViconSegmentIsAHelicalVectorInDegreesAndMillimetres) {
  const std::string text =
      "Segments\n100\n,,hypercube:sensor,,,,,\nFrame,Sub Frame,RX,RY,RZ,TX,TY,TZ\n"
      ",,deg,deg,deg,mm,mm,mm\n1,0,0,0,45,100,-200,30\n2,0,,,,,,\n3,0,0,0,-170,110,-200,30\n"
      "\nTrajectories\n100\n";
  const MocapTrack m = parse_mocap(text, "trial.csv");
  EXPECT_EQ(m.format, MocapFormat::ViconNexus);
  EXPECT_EQ(m.body, "hypercube:sensor");
  ASSERT_EQ(m.t_s.size(), 2u);
  EXPECT_EQ(m.dropped, 1u);
  EXPECT_NEAR(m.t_s[1] - m.t_s[0], 0.02, 1e-12);
  EXPECT_NEAR(m.x_m[0], 0.1, 1e-12);
  EXPECT_NEAR(m.y_m[0], -0.2, 1e-12);
  EXPECT_NEAR(m.heading_rad[0], kPi / 4, 1e-12);
  EXPECT_NEAR(m.heading_rad[1], kPi / 4 + 2 * kPi * 145 / 360, 1e-12);  // unwrapped
  EXPECT_NE(error_of([] {
              parse_mocap("Trajectories\n100\n,,a:m1,,\nFrame,Sub Frame,X,Y,Z\n", "t");
            }).find("without a Segments section"),
            std::string::npos);
}

namespace {

// Eq. 1 of a calibration at a point: (X_s, Y_s).
void eq1_xy(const Eq1Coeffs& c, const CalPoint& p, double* x, double* y) {
  auto r = [&](const auto& a) {
    return a.a1 * p.s_phi * p.s_phi + a.a2 * p.s_phi + a.a3 * p.s_psi * p.s_psi + a.a4 * p.s_psi +
           a.b;
  };
  *x = -p.z_m * r(c.phi);
  *y = -p.z_m * r(c.psi);
}

// The sensor's latency on a set, measured as a lab would once on a known scenario: the offset
// the alignment finds against a perfect mocap (no noise, drift or dropouts, clocks equal) made
// from the set's truth is the latency (plus the 10 ms between the two clocks' frame centres).
double set_latency_s(const SetRun& r) {
  MocapSimOptions o;
  o.noise_m = 0;
  o.dropout_fraction = 0;
  const MocapTrack m = parse_mocap(simulate_mocap_csv(r.tt, r.tx, r.ty, r.th, o), "perfect");
  return 0.01 - align_mocap(sensor_motion(r.frames, 0, r.led), m).offset_s;
}

}  // namespace

// The acceptance test of the alignment: the committed XY-table set's frames as a recording,
// against a mocap file simulated from its truth with a known offset, 150 ppm of drift, 3 %
// dropouts and 0.15 mm of noise.
TEST(MocapTest, XyTableOffsetIsRecoveredWithinOneFrameAndTheCalibrationEqualsTheSets) {
  const SetRun run = load_set("xy_table");
  MocapSimOptions so;
  so.offset_s = 3.2173;
  so.drift = 150e-6;
  so.seed = 7;
  const MocapTrack m =
      parse_mocap(simulate_mocap_csv(run.tt, run.tx, run.ty, run.th, so), "sim.csv");
  EXPECT_GT(m.dropped, 0u);
  // Frame n's centre is board time 0.01 n - 0.005 and set time 0.01 n + 0.005.
  const double truth = so.offset_s + (1 + so.drift) * 0.01;
  // Without the latency the offset includes it: still within one frame.
  const Alignment a0 = align_mocap(sensor_motion(run.frames, 0, run.led), m);
  EXPECT_LT(std::abs(a0.offset_s - truth), 0.010);
  EXPECT_FALSE(a0.drift_estimated);
  // With the sensor's latency (a property of the chain, measured once on the set's truth),
  // the clocks' offset.
  const double lat = set_latency_s(run);
  const Alignment a = align_mocap(sensor_motion(run.frames, 0, run.led, lat), m);
  std::printf(
      "latency %.2f ms; offset without it %.6f s (error %.3f ms), with it %.6f s +- "
      "%.3f ms (error %.3f ms); correlation %.4f, runner-up %.4f; %s\n",
      1e3 * lat, a0.offset_s, 1e3 * (a0.offset_s - truth), a.offset_s, 1e3 * a.offset_sigma_s,
      1e3 * (a.offset_s - truth), a.correlation, a.second_correlation, a.drift_note.c_str());
  EXPECT_LT(std::abs(a.offset_s - truth), 0.001);

  LedPositions leds;
  leds[0] = run.led;
  const CalInput mi = calibration_input_from_mocap(run.frames, m, a, leds, 0.1);
  const hc::vec::VectorSet set((kRepo / "vectors" / "sets" / "xy_table").string());
  const CalInput si = calibration_input_from_vector_set(set);
  ASSERT_EQ(mi.carriers.size(), 1u);
  // Every usable frame has a mocap pose (the dropouts are bridged): the same points in the same
  // order, so the same held-out split.
  ASSERT_EQ(mi.carriers[0].points.size(), si.carriers[0].points.size());
  EXPECT_EQ(mi.carriers[0].excluded, si.carriers[0].excluded);
  const CarrierCalibrationFit fm = calibrate_carrier(mi.carriers[0], run.z_um, 0.2, 50);
  const CarrierCalibrationFit fs = calibrate_carrier(si.carriers[0], run.z_um, 0.2, 50);
  // "Equals": the two calibrations give the same positions to within 0.5 mm at every usable
  // frame of the set, and the same held-out mean error to 0.1 mm. Not the Q7.24 integers: the
  // 0.15 mm noise of the mocap moves the ill-conditioned quadratic terms by millions of LSB
  // (phi a3: 2^24 is 1) while moving no position by more than 0.21 mm (with the offset exact);
  // the margin is for the offset's error (0.34 ms here) times the table's 0.5 m/s.
  double dmax = 0;
  for (const auto& p : si.carriers[0].points) {
    double x[2], y[2];
    eq1_xy(fm.coeffs, p, &x[0], &y[0]);
    eq1_xy(fs.coeffs, p, &x[1], &y[1]);
    dmax = std::max(dmax, std::hypot(x[0] - x[1], y[0] - y[1]));
  }
  const CalSplit sp = holdout_split(si.carriers[0].points.size(), 0.2, 50);
  const ErrorStats hm = error_stats(fm.coeffs, si.carriers[0].points, sp.held_out);
  const ErrorStats hs = error_stats(fs.coeffs, si.carriers[0].points, sp.held_out);
  std::printf(
      "calibrations: positions at most %.3f mm apart; held-out mean error on the set's "
      "truth %.3f mm (through the mocap) and %.3f mm (on the set)\n",
      1e3 * dmax, 1e3 * hm.mean_m, 1e3 * hs.mean_m);
  EXPECT_LT(dmax, 0.5e-3);
  EXPECT_LT(std::abs(hm.mean_m - hs.mean_m), 0.1e-3);
}

TEST(MocapTest, APathThatRepeatsItselfIsRefusedAsAmbiguous) {
  SensorMotion s;
  for (int i = 0; i < 2000; ++i) {  // 20 s on a 2 s circle
    const double t = 0.01 * i;
    s.t_s.push_back(t);
    s.x_m.push_back(0.3 * std::cos(kPi * t));
    s.y_m.push_back(0.3 * std::sin(kPi * t));
  }
  MocapTrack m;
  for (int i = 0; i < 3600; ++i) {  // 30 s at 120 Hz, offset 5 s
    const double tm = i / 120.0, t = tm - 5;
    m.t_s.push_back(tm);
    m.x_m.push_back(0.3 * std::cos(kPi * t));
    m.y_m.push_back(0.3 * std::sin(kPi * t));
    m.z_m.push_back(0);
    m.heading_rad.push_back(0);
  }
  EXPECT_NE(error_of([&] { align_mocap(s, m); }).find("ambiguous: offsets"), std::string::npos);
}

TEST(MocapTest, AStaticRunIsRefusedForLackOfMotion) {
  SensorMotion s;
  MocapTrack m;
  for (int i = 0; i < 500; ++i) {
    s.t_s.push_back(0.01 * i);
    s.x_m.push_back(0.1);
    s.y_m.push_back(0.2);
    m.t_s.push_back(0.01 * i);
    m.x_m.push_back(0.1 + 1e-4 * std::sin(i));
    m.y_m.push_back(0.2);
    m.z_m.push_back(0);
    m.heading_rad.push_back(0);
  }
  EXPECT_NE(error_of([&] { align_mocap(s, m); }).find("too little motion"), std::string::npos);
}

TEST(MocapTest, DriftOfALongRunIsEstimatedWithinItsUncertainty) {
  // 300 s of sensor frames at 100 Hz with 5 mm of noise; the mocap at 120 Hz, 10 s longer at
  // each end, its clock 42.5 s ahead and 200 ppm fast.
  const double off = 42.5, drift = 200e-6;
  SensorMotion s;
  uint64_t st = 99;
  auto noise = [&] {  // uniform +-8.66 mm: sigma 5 mm
    st = st * 6364136223846793005ull + 1442695040888963407ull;
    return 0.01732 * (static_cast<double>(st >> 11) / 9007199254740992.0 - 0.5);
  };
  for (int i = 0; i < 30000; ++i) {
    const double t = 0.01 * i;
    double x, y;
    wander(t, &x, &y);
    s.t_s.push_back(t);
    s.x_m.push_back(x + noise());
    s.y_m.push_back(y + noise());
  }
  MocapTrack m;
  for (double tm = off - 10; tm < off + (1 + drift) * 310; tm += 1 / 120.0) {
    const double t = (tm - off) / (1 + drift);
    double x, y;
    wander(t, &x, &y);
    m.t_s.push_back(tm);
    m.x_m.push_back(x);
    m.y_m.push_back(y);
    m.z_m.push_back(0);
    m.heading_rad.push_back(0);
  }
  const Alignment a = align_mocap(s, m);
  std::printf("offset %.6f +- %.6f s, drift %.2f +- %.2f ppm (%s)\n", a.offset_s, a.offset_sigma_s,
              1e6 * a.drift, 1e6 * a.drift_sigma, a.drift_note.c_str());
  ASSERT_TRUE(a.drift_estimated);
  EXPECT_LT(std::abs(a.drift - drift), std::max(3 * a.drift_sigma, 1e-6));
  EXPECT_LT(std::abs(a.drift - drift), 5e-6);
  EXPECT_LT(std::abs(a.offset_s - off), 1e-3);
}
