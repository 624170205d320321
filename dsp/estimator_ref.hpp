// Reference estimator (double, host only): the firmware core's pipeline
// (firmware/core/frame_pipeline.hpp) in floating point, and the exact inversion of difference over
// sum for the HyperCube's cosine-sensitivity geometry (docs/firmware_core.md derives it).
//
// Pipeline: channel sums S_l, S_r, S_m -> S_phi = (S_r - S_l)/(S_r + S_l),
// S_psi = (S_m - S_virt)/(S_m + S_virt), S_virt = (S_l + S_r)/2 -> Eq. 1 (Sensors 2017, §5.1)
// r = a1 S_phi^2 + a2 S_phi + a3 S_psi^2 + a4 S_psi + b, r_phi = -X/Z, r_psi = -Y/Z ->
// X = -r_phi Z, Y = -r_psi Z -> Eq. 19 (§5.2.7) rotation by the heading.
//
// Geometry: optical axes n_k = (sin t cos a_k, sin t sin a_k, cos t) with t = acos(sqrt(2/3))
// (35.26 deg from the boresight z) at azimuths a = 210 deg (Ph_l), 330 deg (Ph_r), 90 deg (Ph_m);
// any two axes are 60 deg apart. With cosine sensitivity each photodiode's signal is
// s_k = G (n_k . u), u the unit direction from the sensor to the LED in the sensor frame.
#ifndef HC_DSP_ESTIMATOR_REF_HPP
#define HC_DSP_ESTIMATOR_REF_HPP

#include <cstdint>

namespace hc {
namespace est {

struct Ratios {
  double s_phi = 0.0;
  double s_psi = 0.0;
};

// Eq. 1 coefficients of one axis: a1 S_phi^2 + a2 S_phi + a3 S_psi^2 + a4 S_psi + b.
struct AxisCoeffsRef {
  double a1 = 0.0, a2 = 0.0, a3 = 0.0, a4 = 0.0, b = 0.0;
};

struct EstimatorRefConfig {
  AxisCoeffsRef phi;  // gives -X/Z
  AxisCoeffsRef psi;  // gives -Y/Z
  double z_um = 1.5e6;
};

struct EstimateRef {
  double s_phi = 0.0, s_psi = 0.0;  // ratios
  double r_phi = 0.0, r_psi = 0.0;  // Eq. 1: -X/Z, -Y/Z
  double xs_um = 0.0, ys_um = 0.0;  // sensor frame
  double x_um = 0.0, y_um = 0.0;    // after Eq. 19
};

// Difference over sum; a zero denominator gives 0 (as the firmware core does).
Ratios ratios_from_sums(double sl, double sr, double sm);
double eq1(const AxisCoeffsRef& a, const Ratios& s);
// Eq. 19: (x, y) = R(heading) (xs, ys).
void rotate(double xs, double ys, double heading_rad, double* x, double* y);
// Heading in Q0.32 turns (the firmware's convention) to radians.
double heading_rad_from_turns(uint32_t turns);
// The whole pipeline for one carrier from its three channel sums.
EstimateRef estimate(const EstimatorRefConfig& c, double sl, double sr, double sm,
                     double heading_rad);

// Fixed-point coefficient conversions (Q7.24, the firmware's format).
double coeff_from_q24(int32_t q);
// round(c 2^24) in int64 (what fw::check_coefficients / coeff_from_raw_q24 take); NaN or
// |c 2^24| >= 2^62 gives INT64_MAX so the check reports it.
int64_t coeff_raw_q24(double c);

// Geometry.
struct Vec3 {
  double x = 0.0, y = 0.0, z = 0.0;
};
// Unit optical axis of photodiode pd (0 = Ph_l, 1 = Ph_r, 2 = Ph_m).
Vec3 hypercube_axis(int pd);
// Ratios for a unit direction u under cosine sensitivity (the three n_k . u must be > 0).
Ratios ratios_from_direction(const Vec3& u);
// Exact inversion: the unit direction u with ratios_from_direction(u) = s, for |S_phi| < 1 and
// |S_psi| < 1 (every photodiode lit). Closed form (docs/firmware_core.md):
//   u ~ (2 S_phi (1 - S_psi),  4 S_psi / sqrt(3),  (3 - S_psi) / sqrt(6)), normalised.
Vec3 direction_from_ratios(const Ratios& s);
// (-X/Z, -Y/Z) = (u_x / u_z, u_y / u_z): what Eq. 1 approximates, exactly.
Ratios offset_ratios_from_direction(const Vec3& u);

}  // namespace est
}  // namespace hc

#endif  // HC_DSP_ESTIMATOR_REF_HPP
