#include "dsp/estimator_ref.hpp"

#include <cmath>
#include <limits>

namespace hc {
namespace est {

Ratios ratios_from_sums(double sl, double sr, double sm) {
  Ratios r;
  const double d_phi = sr + sl;
  const double svirt = 0.5 * (sl + sr);
  const double d_psi = sm + svirt;
  r.s_phi = d_phi == 0.0 ? 0.0 : (sr - sl) / d_phi;
  r.s_psi = d_psi == 0.0 ? 0.0 : (sm - svirt) / d_psi;
  return r;
}

double eq1(const AxisCoeffsRef& a, const Ratios& s) {
  return a.a1 * s.s_phi * s.s_phi + a.a2 * s.s_phi + a.a3 * s.s_psi * s.s_psi + a.a4 * s.s_psi +
         a.b;
}

void rotate(double xs, double ys, double heading_rad, double* x, double* y) {
  const double c = std::cos(heading_rad);
  const double s = std::sin(heading_rad);
  *x = c * xs - s * ys;
  *y = s * xs + c * ys;
}

double heading_rad_from_turns(uint32_t turns) {
  return 2.0 * M_PI * static_cast<double>(turns) / 4294967296.0;
}

EstimateRef estimate(const EstimatorRefConfig& c, double sl, double sr, double sm,
                     double heading_rad) {
  EstimateRef e;
  const Ratios s = ratios_from_sums(sl, sr, sm);
  e.s_phi = s.s_phi;
  e.s_psi = s.s_psi;
  e.r_phi = eq1(c.phi, s);
  e.r_psi = eq1(c.psi, s);
  e.xs_um = -e.r_phi * c.z_um;
  e.ys_um = -e.r_psi * c.z_um;
  rotate(e.xs_um, e.ys_um, heading_rad, &e.x_um, &e.y_um);
  return e;
}

double coeff_from_q24(int32_t q) {
  return static_cast<double>(q) / 16777216.0;
}

int64_t coeff_raw_q24(double c) {
  const double v = std::round(c * 16777216.0);
  if (!(std::fabs(v) < 4611686018427387904.0)) return std::numeric_limits<int64_t>::max();
  return static_cast<int64_t>(v);
}

Vec3 hypercube_axis(int pd) {
  static const double kAzimuthDeg[3] = {210.0, 330.0, 90.0};
  const double az = kAzimuthDeg[pd] * M_PI / 180.0;
  const double sin_t = std::sqrt(1.0 / 3.0);  // t = acos(sqrt(2/3))
  const double cos_t = std::sqrt(2.0 / 3.0);
  Vec3 n;
  n.x = sin_t * std::cos(az);
  n.y = sin_t * std::sin(az);
  n.z = cos_t;
  return n;
}

Ratios ratios_from_direction(const Vec3& u) {
  double s[3];
  for (int k = 0; k < 3; ++k) {
    const Vec3 n = hypercube_axis(k);
    s[k] = n.x * u.x + n.y * u.y + n.z * u.z;
  }
  return ratios_from_sums(s[0], s[1], s[2]);
}

// With S_l + S_r normalised to 2(1 - S_psi): S_l = (1 - S_phi)(1 - S_psi),
// S_r = (1 + S_phi)(1 - S_psi), S_m = 1 + S_psi reproduce both ratios. The axes give
// S_r - S_l = u_x, 2 S_m - S_l - S_r = sqrt(3) u_y, S_l + S_r + S_m = sqrt(6) u_z.
Vec3 direction_from_ratios(const Ratios& s) {
  Vec3 u;
  u.x = 2.0 * s.s_phi * (1.0 - s.s_psi);
  u.y = 4.0 * s.s_psi / std::sqrt(3.0);
  u.z = (3.0 - s.s_psi) / std::sqrt(6.0);
  const double n = std::sqrt(u.x * u.x + u.y * u.y + u.z * u.z);
  u.x /= n;
  u.y /= n;
  u.z /= n;
  return u;
}

Ratios offset_ratios_from_direction(const Vec3& u) {
  Ratios r;
  r.s_phi = u.x / u.z;
  r.s_psi = u.y / u.z;
  return r;
}

}  // namespace est
}  // namespace hc
