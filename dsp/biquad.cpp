#include "dsp/biquad.hpp"

#include <cmath>
#include <cstdlib>
#include <stdexcept>
#include <string>

namespace hc {

namespace {
int64_t abs64(int32_t v) {
  return v < 0 ? -static_cast<int64_t>(v) : static_cast<int64_t>(v);
}
}  // namespace

Biquad::Biquad(const BiquadCoeffs& c, const char* what) : c_(c) {
  const std::string w(what);
  if (c.shift < 1 || c.shift > 29) {
    throw std::invalid_argument(w + ": coefficient shift must be in 1..29, got " +
                                std::to_string(c.shift));
  }
  const int64_t sum =
      abs64(c.b0) + abs64(c.b1) + abs64(c.b2) + abs64(c.b3) + abs64(c.a1) + abs64(c.a2);
  if (sum > (int64_t{1} << 31)) {
    throw std::invalid_argument(w + ": sum of |coefficients| exceeds 2^31 (accumulator bound)");
  }
  if (c.lo > c.hi) throw std::invalid_argument(w + ": rails lo > hi");
}

namespace afe_design {

namespace {
const double kPi = 3.14159265358979323846;
}

cplx response(const std::vector<double>& b, const std::vector<double>& a, double f_hz,
              double fs_hz) {
  const cplx z1 = std::exp(cplx(0.0, -2.0 * kPi * f_hz / fs_hz));
  cplx num = 0.0, den = 0.0, zk = 1.0;
  for (double bk : b) {
    num += bk * zk;
    zk *= z1;
  }
  zk = 1.0;
  for (double ak : a) {
    den += ak * zk;
    zk *= z1;
  }
  return num / den;
}

cplx response(const BiquadCoeffs& c, double f_hz, double fs_hz) {
  const double s = std::ldexp(1.0, -static_cast<int>(c.shift));
  return response({c.b0 * s, c.b1 * s, c.b2 * s, c.b3 * s}, {1.0, c.a1 * s, c.a2 * s}, f_hz, fs_hz);
}

std::vector<double> matched_pole_pair(double f0_hz, double q, double fs_hz) {
  const double w = 2.0 * kPi * f0_hz / fs_hz;
  const double zeta = 1.0 / (2.0 * q);
  const double r = std::exp(-zeta * w);
  return {1.0, -2.0 * r * std::cos(w * std::sqrt(1.0 - zeta * zeta)), r * r};
}

std::vector<double> fit_numerator(const std::vector<double>& a,
                                  const std::function<cplx(double)>& target, unsigned taps,
                                  double dc, double f_hi_hz, double fs_hz) {
  const unsigned n = taps - 1;  // unknowns c_0..c_{n-1} of C(z)
  std::vector<double> m(n * n, 0.0), v(n, 0.0);
  std::vector<double> grid;
  for (int i = 0; i < 200; ++i) grid.push_back(20.0 * std::pow(f_hi_hz / 20.0, i / 199.0));
  for (int i = 1; i <= 200; ++i) grid.push_back(f_hi_hz * i / 200.0);
  std::vector<cplx> c(n);
  for (double f : grid) {
    const cplx z1 = std::exp(cplx(0.0, -2.0 * kPi * f / fs_hz));
    cplx aw = 0.0, zk = 1.0;
    for (double ak : a) {
      aw += ak * zk;
      zk *= z1;
    }
    const cplx t = target(f);
    zk = 1.0;
    for (unsigned k = 0; k < n; ++k) {
      c[k] = (1.0 - z1) * zk / (aw * t);
      zk *= z1;
    }
    const cplx r0 = 1.0 - dc / (aw * t);  // what C(z) must supply, relative to the target
    for (unsigned k = 0; k < n; ++k) {
      for (unsigned l = 0; l < n; ++l) m[k * n + l] += std::real(c[k] * std::conj(c[l]));
      v[k] += std::real(c[k] * std::conj(r0));
    }
  }
  // Gaussian elimination with partial pivoting on the (small, SPD) normal equations.
  for (unsigned i = 0; i < n; ++i) {
    unsigned p = i;
    for (unsigned j = i + 1; j < n; ++j) {
      if (std::fabs(m[j * n + i]) > std::fabs(m[p * n + i])) p = j;
    }
    for (unsigned k = 0; k < n; ++k) std::swap(m[i * n + k], m[p * n + k]);
    std::swap(v[i], v[p]);
    for (unsigned j = i + 1; j < n; ++j) {
      const double f = m[j * n + i] / m[i * n + i];
      for (unsigned k = 0; k < n; ++k) m[j * n + k] -= f * m[i * n + k];
      v[j] -= f * v[i];
    }
  }
  std::vector<double> x(n, 0.0);
  for (unsigned i = n; i-- > 0;) {
    double s = v[i];
    for (unsigned k = i + 1; k < n; ++k) s -= m[i * n + k] * x[k];
    x[i] = s / m[i * n + i];
  }
  std::vector<double> b(taps, 0.0);
  b[0] = dc;
  for (unsigned k = 0; k < n; ++k) {
    b[k] += x[k];
    b[k + 1] -= x[k];
  }
  return b;
}

BiquadCoeffs quantise(const std::vector<double>& b, const std::vector<double>& a, double dc_sum,
                      unsigned max_shift, int32_t lo, int32_t hi) {
  if (b.empty() || b.size() > 4 || a.empty() || a.size() > 3) {
    throw std::invalid_argument("biquad: at most 4 numerator and 2 denominator coefficients");
  }
  double mag = 0.0;
  for (double x : b) mag += std::fabs(x);
  for (size_t k = 1; k < a.size(); ++k) mag += std::fabs(a[k]);
  // Largest S with mag * 2^S <= 2^31 minus a margin for rounding each of the six terms.
  int s = static_cast<int>(max_shift);
  while (s > 1 && mag * std::ldexp(1.0, s) + 6.0 > std::ldexp(1.0, 31)) --s;
  const double sc = std::ldexp(1.0, s);
  auto q = [&](double x) { return static_cast<int32_t>(std::llround(x * sc)); };
  int32_t bq[4] = {0, 0, 0, 0};
  for (size_t k = 0; k < b.size(); ++k) bq[k] = q(b[k]);
  // Force the DC sum onto the last tap: exact DC zero (band-pass) or exact DC gain (TIA).
  const size_t last = b.size() - 1;
  int64_t others = 0;
  for (size_t k = 0; k < last; ++k) others += bq[k];
  bq[last] = static_cast<int32_t>(std::llround(dc_sum * sc) - others);
  BiquadCoeffs c;
  c.b0 = bq[0];
  c.b1 = bq[1];
  c.b2 = bq[2];
  c.b3 = bq[3];
  c.a1 = a.size() > 1 ? q(a[1]) : 0;
  c.a2 = a.size() > 2 ? q(a[2]) : 0;
  c.shift = static_cast<unsigned>(s);
  c.lo = lo;
  c.hi = hi;
  return c;
}

}  // namespace afe_design
}  // namespace hc
