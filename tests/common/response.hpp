// Frequency-response measurement helpers shared by the filter tests (TIA, band-pass): errors
// against an analog prototype, and a least-squares sine fit at a known frequency.
#ifndef HC_TESTS_COMMON_RESPONSE_HPP
#define HC_TESTS_COMMON_RESPONSE_HPP

#include <Eigen/Dense>
#include <cmath>
#include <complex>
#include <vector>

#include "dsp/units.hpp"

namespace hc::test {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kFsHz = static_cast<double>(hc::kFs);
// The acceptance frequencies: every carrier, 100 Hz mains flicker, the 40 kHz ballast.
inline constexpr double kTestHz[] = {100.0, 5000.0, 11000.0, 17000.0, 40000.0};

// Magnitude error in dB and phase error in degrees of h against the prototype ref.
inline double db_err(std::complex<double> h, std::complex<double> ref) {
  return 20.0 * std::log10(std::abs(h) / std::abs(ref));
}
inline double deg_err(std::complex<double> h, std::complex<double> ref) {
  return std::arg(h / ref) * 180.0 / kPi;
}

// Least-squares fit of y[n] ~ c cos(w n) + s sin(w n) + m over n >= n0 at the known frequency f;
// returns c - j s, the complex amplitude relative to a cos(w n) input.
inline std::complex<double> sine_fit(const std::vector<double>& y, size_t n0, double f) {
  const Eigen::Index rows = static_cast<Eigen::Index>(y.size() - n0);
  Eigen::MatrixXd a(rows, 3);
  Eigen::VectorXd b(rows);
  for (Eigen::Index i = 0; i < rows; ++i) {
    const double ph = 2.0 * kPi * f * static_cast<double>(n0 + static_cast<size_t>(i)) / kFsHz;
    a(i, 0) = std::cos(ph);
    a(i, 1) = std::sin(ph);
    a(i, 2) = 1.0;
    b(i) = y[n0 + static_cast<size_t>(i)];
  }
  const Eigen::Vector3d x = a.colPivHouseholderQr().solve(b);
  return {x(0), -x(1)};
}

}  // namespace hc::test

#endif  // HC_TESTS_COMMON_RESPONSE_HPP
