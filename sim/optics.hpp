// HyperCube optics: three photodiodes on a tetrahedron, cosine angular sensitivity, LEDs with a
// Lambertian emission pattern and inverse-square range (paper §2, Figs. 1 and 3).
//
// Frames: the sensor's boresight is its +z axis. Photodiode axes are tilted from the boresight by
// acos(sqrt(2/3)) = 35.26 deg at azimuths 90 deg (Ph_m), 210 deg (Ph_l) and 330 deg (Ph_r), so any
// two are 60 deg apart (the inter-receptor angle, Delta phi). Floating point: this is stimulus
// generation, whose integer output is what the bit-exact chain consumes.
#ifndef HC_SIM_OPTICS_HPP
#define HC_SIM_OPTICS_HPP

#include <Eigen/Core>
#include <array>

namespace hc::sim {

enum Photodiode { kPhL = 0, kPhR = 1, kPhM = 2 };

struct PhotodiodeParams {
  double area_m2 = 7.5e-6;        // BPV22F radiant sensitive area
  double responsivity_a_w = 0.6;  // at 950 nm
};

struct LedEmitter {
  Eigen::Vector3d position{0, 0, 0};  // world frame, m
  Eigen::Vector3d axis{0, 0, -1};     // emission axis, unit vector
  double intensity_w_sr = 0.06;       // radiant intensity on axis (SFH 4249-class at 100 mA)
  double half_angle_deg = 60.0;       // half-intensity angle; Lambertian order from it
};

struct Pose {
  Eigen::Vector3d position{0, 0, 0};         // world frame, m
  double yaw = 0, pitch = 0, roll = 0;       // rad, Z-Y-X; sensor boresight = R * (0, 0, 1)
  Eigen::Vector3d boresight_world{0, 0, 1};  // boresight direction before yaw/pitch/roll
};

// The three optical axes in the sensor frame (unit vectors), indexed by Photodiode.
std::array<Eigen::Vector3d, 3> photodiode_axes();

// Rotation sensor -> world for a pose (boresight_world is where the sensor's +z points at zero
// yaw/pitch/roll; the sensor's +x is kept horizontal when possible).
Eigen::Matrix3d sensor_to_world(const Pose& pose);

// Peak photocurrent (A) of each photodiode while the LED is on.
std::array<double, 3> photocurrents(const Pose& pose, const LedEmitter& led,
                                    const PhotodiodeParams& pd = PhotodiodeParams());

// Lambertian order m from the half-intensity angle: cos^m(theta_half) = 1/2.
double lambertian_order(double half_angle_deg);

// Irradiance (W/m^2) the LED produces at point `at`: I cos^m(theta_emit) / r^2, 0 behind the
// LED's emission axis (theta_emit >= 90 deg).
double irradiance(const Eigen::Vector3d& at, const LedEmitter& led);

// Cosine of the angle between each photodiode's optical axis (world frame, for the pose) and the
// direction from the sensor to `led_position`; negative when the LED is behind that photodiode.
std::array<double, 3> incidence_cosines(const Pose& pose, const Eigen::Vector3d& led_position);

}  // namespace hc::sim

#endif  // HC_SIM_OPTICS_HPP
