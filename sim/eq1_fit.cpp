#include "sim/eq1_fit.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <string>

namespace hc::sim {

std::array<double, 5> eq1_features(double s_phi, double s_psi) {
  return {s_phi * s_phi, s_phi, s_psi * s_psi, s_psi, 1.0};
}

namespace {

est::AxisCoeffsRef axis_from(const Eigen::VectorXd& c) {
  est::AxisCoeffsRef a;
  a.a1 = c(0);
  a.a2 = c(1);
  a.a3 = c(2);
  a.a4 = c(3);
  a.b = c(4);
  return a;
}

}  // namespace

Eq1Coeffs eq1_least_squares(const std::vector<Eq1Sample>& samples) {
  if (samples.size() < 5) {
    throw Eq1FitError("Eq. 1 has 5 coefficients per axis: " + std::to_string(samples.size()) +
                      " point(s) cannot determine them (give at least 5, better hundreds)");
  }
  const Eigen::Index n = static_cast<Eigen::Index>(samples.size());
  Eigen::MatrixXd a(n, 5);
  Eigen::MatrixXd rhs(n, 2);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eq1Sample& s = samples[static_cast<size_t>(i)];
    if (!std::isfinite(s.s_phi) || !std::isfinite(s.s_psi) || !std::isfinite(s.r_phi) ||
        !std::isfinite(s.r_psi)) {
      throw Eq1FitError("Eq. 1 fit: point " + std::to_string(i) +
                        " has a non-finite value (NaN or infinity); remove it");
    }
    const auto f = eq1_features(s.s_phi, s.s_psi);
    for (Eigen::Index c = 0; c < 5; ++c) a(i, c) = f[static_cast<size_t>(c)];
    rhs(i, 0) = s.r_phi;
    rhs(i, 1) = s.r_psi;
  }
  // Column pivoting gives the numerical rank: points that all lie on a line (one ratio constant,
  // or proportional to the other) leave some coefficient undetermined.
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(a);
  qr.setThreshold(1e-10);
  if (qr.rank() < 5) {
    throw Eq1FitError("Eq. 1 fit: the points do not determine all 5 coefficients (rank " +
                      std::to_string(qr.rank()) +
                      " of 5): they must spread over both ratios, e.g. cover an area of the "
                      "table rather than one line");
  }
  const Eigen::MatrixXd c = qr.solve(rhs);
  Eq1Coeffs out;
  out.phi = axis_from(c.col(0));
  out.psi = axis_from(c.col(1));
  return out;
}

Eq1Coeffs geometric_calibration(double half_angle_deg) {
  if (!(half_angle_deg > 0.5 && half_angle_deg < 54.0)) {
    // Beyond 54.7 deg off the boresight a photodiode sees the LED from behind (its axis is
    // 35.3 deg off the boresight and 90 deg is the cosine's edge): the ratios stop being defined.
    throw Eq1FitError("geometric calibration: half angle " + std::to_string(half_angle_deg) +
                      " deg is outside (0.5, 54) deg");
  }
  // Polar grid, uniform in the tangent plane (offset / Z), so every part of the area weighs the
  // same as it would on a table raster.
  std::vector<Eq1Sample> pts;
  const double tmax = std::tan(half_angle_deg * M_PI / 180.0);
  const int rings = 24, spokes = 48;
  for (int i = 0; i <= rings; ++i) {
    const double rho = tmax * i / rings;
    const int m = i == 0 ? 1 : spokes;
    for (int j = 0; j < m; ++j) {
      const double az = 2.0 * M_PI * j / m;
      est::Vec3 u;
      u.x = rho * std::cos(az);
      u.y = rho * std::sin(az);
      u.z = 1.0;
      const double n = std::sqrt(u.x * u.x + u.y * u.y + 1.0);
      u.x /= n;
      u.y /= n;
      u.z /= n;
      const est::Ratios s = est::ratios_from_direction(u);
      const est::Ratios r = est::offset_ratios_from_direction(u);
      pts.push_back({s.s_phi, s.s_psi, r.s_phi, r.s_psi});
    }
  }
  return eq1_least_squares(pts);
}

}  // namespace hc::sim
