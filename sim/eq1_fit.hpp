// Linear least-squares fit of the paper's calibration polynomial (Sensors 2017, §5.1, Eq. 1):
//   r = a1 S_phi^2 + a2 S_phi + a3 S_psi^2 + a4 S_psi + b,   r_phi = -X/Z, r_psi = -Y/Z.
// Each axis is linear in its five coefficients, so ordinary least squares on r is closed-form
// (Eigen's column-pivoting QR). It is the scenarios' "geometric" calibration (fitted to the
// exact cosine-sensitivity geometry) and the starting point of `hypercube calibrate`'s
// Levenberg-Marquardt fit of the mean Euclidean position error (sim/calibrate.hpp).
#ifndef HC_SIM_EQ1_FIT_HPP
#define HC_SIM_EQ1_FIT_HPP

#include <array>
#include <stdexcept>
#include <vector>

#include "dsp/estimator_ref.hpp"

namespace hc::sim {

// One observation: the ratios and the offsets Eq. 1 should produce (-X/Z, -Y/Z).
struct Eq1Sample {
  double s_phi = 0, s_psi = 0;
  double r_phi = 0, r_psi = 0;
};

// Both axes of one carrier.
struct Eq1Coeffs {
  est::AxisCoeffsRef phi;  // -X/Z
  est::AxisCoeffsRef psi;  // -Y/Z
};

class Eq1FitError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The five regressors of Eq. 1, in coefficient order a1..a4, b.
std::array<double, 5> eq1_features(double s_phi, double s_psi);

// Least squares of r_phi and r_psi on eq1_features. Throws Eq1FitError for fewer than 5 samples,
// a non-finite value, or regressors of rank < 5 (e.g. every sample on one line).
Eq1Coeffs eq1_least_squares(const std::vector<Eq1Sample>& samples);

// The "geometric" calibration: Eq. 1 fitted to the exact difference over sum of the HyperCube
// geometry with cosine sensitivity (est::ratios_from_direction), on a polar grid of LED
// directions within `half_angle_deg` of the boresight. What a perfect sensor would be calibrated
// to; the calibration-model error of docs/accuracy.md is the quadratic's residual from it.
Eq1Coeffs geometric_calibration(double half_angle_deg);

}  // namespace hc::sim

#endif  // HC_SIM_EQ1_FIT_HPP
