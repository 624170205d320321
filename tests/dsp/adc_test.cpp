#include "dsp/adc.hpp"

#include <fftw3.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "dsp/adc_ref.hpp"
#include "dsp/digest.hpp"
#include "dsp/prng.hpp"
#include "dsp/units.hpp"

using namespace hc;

namespace {

const double kPi = 3.14159265358979323846;

// The call throws std::invalid_argument whose message names `param`.
void ExpectThrowsNaming(const std::function<void()>& f, const std::string& param) {
  try {
    f();
    ADD_FAILURE() << "no exception, expected one naming " << param;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(param), std::string::npos)
        << "message '" << e.what() << "' does not name " << param;
  }
}

// Codes of a coherently sampled sine: offset c_v, amplitude a_v, j cycles in n samples.
std::vector<double> SineCodes(Adc& adc, double c_v, double a_v, uint32_t j, uint32_t n) {
  std::vector<double> codes(n);
  for (uint32_t i = 0; i < n; ++i) {
    const double ph = 2.0 * kPi * static_cast<double>((uint64_t{j} * i) % n) / n;
    codes[i] = adc.convert(q27_from_volts(c_v + a_v * std::sin(ph)));
  }
  return codes;
}

// IEEE Std 1241 three-parameter sine fit at a known frequency; returns SINAD in dB
// (fitted sine rms over residual rms).
double SinadFromSineFit(const std::vector<double>& y, uint32_t j) {
  const size_t n = y.size();
  Eigen::MatrixXd d(n, 3);
  Eigen::VectorXd v(n);
  for (size_t i = 0; i < n; ++i) {
    const double ph =
        2.0 * kPi * static_cast<double>((uint64_t{j} * i) % n) / static_cast<double>(n);
    d(static_cast<Eigen::Index>(i), 0) = std::cos(ph);
    d(static_cast<Eigen::Index>(i), 1) = std::sin(ph);
    d(static_cast<Eigen::Index>(i), 2) = 1.0;
    v(static_cast<Eigen::Index>(i)) = y[i];
  }
  const Eigen::Vector3d x = (d.transpose() * d).ldlt().solve(d.transpose() * v);
  const double amp = std::hypot(x(0), x(1));
  const double resid_ms = (v - d * x).squaredNorm() / static_cast<double>(n);
  return 10.0 * std::log10(amp * amp / 2.0 / resid_ms);
}

// SNR (all non-signal, non-DC bins, i.e. SINAD) from an FFTW real-to-complex transform.
double SinadFromSpectrum(const std::vector<double>& y, uint32_t j) {
  const int n = static_cast<int>(y.size());
  std::vector<double> in(y);
  fftw_complex* out = fftw_alloc_complex(static_cast<size_t>(n / 2 + 1));
  fftw_plan plan = fftw_plan_dft_r2c_1d(n, in.data(), out, FFTW_ESTIMATE);
  fftw_execute(plan);
  double sig = 0.0, noise = 0.0;
  for (int k = 1; k <= n / 2; ++k) {
    const double p = (out[k][0] * out[k][0] + out[k][1] * out[k][1]) * (k == n / 2 ? 1.0 : 2.0);
    if (k == static_cast<int>(j)) {
      sig = p;
    } else {
      noise += p;
    }
  }
  fftw_destroy_plan(plan);
  fftw_free(out);
  return 10.0 * std::log10(sig / noise);
}

// Endpoint-corrected INL of double transition levels (LSB units).
std::vector<double> InlOf(const std::vector<double>& t) {
  const double avg = (t.back() - t.front()) / static_cast<double>(t.size() - 1);
  std::vector<double> inl(t.size());
  for (size_t k = 0; k < t.size(); ++k) inl[k] = (t[k] - t.front()) / avg - static_cast<double>(k);
  return inl;
}

// Transition levels (LSB) from a sine code histogram, IEEE 1241 arccos method:
// T[k] = c - a * cos(pi * CH[k] / N), CH[k] = number of samples with code < k.
std::vector<double> LevelsFromSineHistogram(const std::vector<uint64_t>& hist, double c_lsb,
                                            double a_lsb) {
  uint64_t total = 0;
  for (uint64_t h : hist) total += h;
  std::vector<double> t(kAdcTransitions);
  uint64_t ch = 0;
  for (uint32_t k = 1; k <= kAdcTransitions; ++k) {
    ch += hist[k - 1];
    t[k - 1] = c_lsb - a_lsb * std::cos(kPi * static_cast<double>(ch) / static_cast<double>(total));
  }
  return t;
}

double Rms(const std::vector<double>& x) {
  double s = 0.0;
  for (double v : x) s += v * v;
  return std::sqrt(s / static_cast<double>(x.size()));
}

}  // namespace

// ------------------------------------------------------------------------------------------
// Quantizer
// ------------------------------------------------------------------------------------------

TEST(AdcTest, IdealQuantizerSqnrWithin0p5dBOfTheory) {
  // Full-scale sine: offset Vref/2, amplitude 0.4999 Vref (511.9 LSB, 0.002 dB below full
  // scale), 127 cycles (prime) in 8192 samples: coherent, every phase distinct, so the
  // quantization error is uniform and white (the q^2/12 model behind 6.02 N + 1.76 dB).
  Adc adc(AdcParams{});
  const uint32_t n = 8192, j = 127;
  const std::vector<double> codes = SineCodes(adc, 2.5, 0.4999 * 5.0, j, n);
  const double theory = 6.02 * 10 + 1.76;  // 61.96 dB
  const double sinad = SinadFromSineFit(codes, j);
  std::printf("[ figure ] sine-fit SINAD %.3f dB (theory %.2f dB)\n", sinad, theory);
  EXPECT_NEAR(sinad, theory, 0.5);
}

TEST(AdcTest, SpectrumSnrAgreesWithSineFitWithin0p5dB) {
  // Coherent sampling: the signal is exactly one FFT bin, no window needed, and by Parseval the
  // non-signal bins hold the same power as the fit residual.
  Adc adc(AdcParams{});
  const uint32_t n = 8192, j = 127;
  const std::vector<double> codes = SineCodes(adc, 2.5, 0.4999 * 5.0, j, n);
  const double fit = SinadFromSineFit(codes, j);
  const double fft = SinadFromSpectrum(codes, j);
  std::printf("[ figure ] FFT SINAD %.3f dB, sine fit %.3f dB\n", fft, fit);
  EXPECT_NEAR(fft, fit, 0.5);
  EXPECT_NEAR(fft, 61.96, 0.5);
}

TEST(AdcTest, ExactCodesAtKnownVoltages) {
  Adc adc(AdcParams{});  // Vref = 5 V: 1 LSB = 5 * 2^17 = 655360 in Q27
  const int32_t lsb = 655360;
  EXPECT_EQ(adc.convert(0), 0);
  EXPECT_EQ(adc.convert(-1), 0);
  EXPECT_EQ(adc.convert(q27_from_volts(-3.0)), 0);
  EXPECT_EQ(adc.convert(lsb - 1), 0);
  EXPECT_EQ(adc.convert(lsb), 1);
  for (int32_t k = 1; k <= 1023; ++k) {
    ASSERT_EQ(adc.convert(k * lsb), k) << k;          // Vref * k / 1024 exactly -> k
    ASSERT_EQ(adc.convert(k * lsb - 1), k - 1) << k;  // one Q27 LSB (7.45 nV) below -> k - 1
  }
  EXPECT_EQ(adc.convert(q27_from_volts(5.0)), 1023);  // V = Vref
  EXPECT_EQ(adc.convert(q27_from_volts(7.5)), 1023);  // above Vref: clipped
  EXPECT_EQ(adc.convert(fx::kInt32Max), 1023);
  EXPECT_EQ(adc.convert(fx::kInt32Min), 0);
  EXPECT_EQ(adc.convert(q27_from_volts(2.0)), 409);  // floor(2 * 1024 / 5) = floor(409.6)
}

TEST(AdcTest, InternalReferencesQuantizeExactly) {
  // 2.56 V: 100 LSB = 0.25 V = 2^25 in the decimal world, but the double 2.56 is 5.3e-17
  // above 2.56, so the exact level is ceil(2^25 + 7e-10) = 2^25 + 1: the block follows the
  // double Vref exactly (at such a tie the twin's double arithmetic may round either way).
  AdcParams p;
  p.vref_v = kAdcVrefInternal2V56;
  Adc a(p);
  EXPECT_EQ(a.coeffs()[100], (int32_t{1} << 25) + 1);
  EXPECT_EQ(a.convert((int32_t{1} << 25) + 1), 100);
  EXPECT_EQ(a.convert(int32_t{1} << 25), 99);
  EXPECT_EQ(a.coeffs()[1], 335545);  // ceil(335544.32)
  EXPECT_EQ(a.convert(335545), 1);
  EXPECT_EQ(a.convert(335544), 0);
  EXPECT_EQ(a.convert(q27_from_volts(2.56)), 1023);
  // 1.1 V: threshold k is ceil(k * 1.1 * 2^17) computed from the double 1.1 (slightly above
  // 11/10), e.g. k = 1: ceil(144179.2) = 144180.
  p.vref_v = kAdcVrefInternal1V1;
  Adc b(p);
  EXPECT_EQ(b.coeffs()[1], 144180);
  EXPECT_EQ(b.convert(144180), 1);
  EXPECT_EQ(b.convert(144179), 0);
  EXPECT_EQ(b.convert(q27_from_volts(0.55)), 511);  // Q27 rounding puts 0.55 V 0.4 units low
  EXPECT_EQ(b.convert(q27_from_volts(0.5501)), 512);
}

TEST(AdcTest, OffsetAndGainShiftCodesAsPredicted) {
  const int32_t lsb = 655360;
  AdcParams p;
  p.offset_lsb = 1.5;  // code = floor(V / LSB + 1.5)
  Adc off(p);
  EXPECT_EQ(off.convert(0), 1);
  EXPECT_EQ(off.convert(100 * lsb), 101);
  EXPECT_EQ(off.convert(100 * lsb + lsb / 2), 102);  // 100.5 + 1.5 = 102 exactly
  EXPECT_EQ(off.convert(100 * lsb + lsb / 2 - 1), 101);
  EXPECT_EQ(off.convert(1022 * lsb), 1023);  // pushed into the clip
  p.offset_lsb = -2.0;
  Adc neg(p);
  EXPECT_EQ(neg.convert(lsb), 0);
  EXPECT_EQ(neg.convert(3 * lsb), 1);
  EXPECT_EQ(neg.convert(1023 * lsb), 1021);

  AdcParams g;
  g.gain_error = 0.01;  // +1 %: code = floor(V / LSB * 1.01)
  Adc gain(g);
  EXPECT_EQ(gain.convert(500 * lsb), 505);
  EXPECT_EQ(gain.convert(100 * lsb), 101);
  EXPECT_EQ(gain.convert(99 * lsb), 99);      // 99.99
  EXPECT_EQ(gain.convert(1014 * lsb), 1023);  // 1024.14: clipped
  g.gain_error = -0.01;
  Adc low(g);
  EXPECT_EQ(low.convert(1023 * lsb), 1012);           // 1012.77
  EXPECT_EQ(low.convert(q27_from_volts(5.0)), 1013);  // 1013.76: the top codes are lost
}

TEST(AdcTest, SarSearchHandlesAnyMonotonicTableIncludingMissingCodes) {
  // A table with missing codes (DNL = -1), wide codes (DNL = +1) and random DNL: the 10-step
  // binary search must equal a linear count of the levels below V.
  std::vector<double> dnl = adc_random_dnl(0.2, 11);
  dnl[99] = -1.0;   // code 100 missing
  dnl[100] = 1.0;   // code 101 twice as wide
  dnl[511] = -1.0;  // the mid-scale code 512 missing
  dnl[512] = 1.0;
  AdcParams p;
  p.transitions_q27 = adc_transitions_from_dnl(dnl, p.vref_v);
  Adc adc(p);
  const std::vector<int32_t>& t = p.transitions_q27;
  uint32_t checked = 0;
  for (int32_t v = -100000; v < q27_from_volts(5.1); v += 4099, ++checked) {
    const int expect = static_cast<int>(std::upper_bound(t.begin(), t.end(), v) - t.begin());
    ASSERT_EQ(adc.convert(v), expect) << v;
  }
  for (size_t k = 0; k < t.size(); ++k) {  // at and just below every level
    ASSERT_EQ(adc.convert(t[k]), std::upper_bound(t.begin(), t.end(), t[k]) - t.begin());
    ASSERT_EQ(adc.convert(t[k] - 1), std::upper_bound(t.begin(), t.end(), t[k] - 1) - t.begin());
  }
  EXPECT_GT(checked, 100000u);
  EXPECT_EQ(adc.convert(t[99]), 101);  // V at T[100] = T[101]: code 100 never appears
}

TEST(AdcTest, CodeDensityTestRecoversInjectedDnlAndInl) {
  // IEEE 1241 code-density (histogram) test with a sine slightly overdriven (0.52 Vref around
  // Vref/2, so codes 0 and 1023 are hit and every level is crossed), coherently sampled: 4099
  // cycles (odd) in 2^20 samples visit the 2^20 equally spaced phases once each. Each code's
  // count is then within +-1 of N * (its probability), so the recovered levels are in error by
  // at most pi * a / N = 0.0016 LSB and each DNL by about 1 / H_min = 0.002 LSB: the bounds
  // below (0.005 LSB rms DNL, 0.01 LSB max INL) are 2.5-5x those figures.
  const std::vector<double> dnl_true = adc_random_dnl(0.2, 7);
  AdcParams p;
  p.transitions_q27 = adc_transitions_from_dnl(dnl_true, p.vref_v);
  Adc adc(p);
  const uint32_t n = 1u << 20, j = 4099;
  const double c_lsb = 512.0, a_lsb = 0.52 * 1024.0;
  std::vector<uint64_t> hist(kAdcCodes, 0);
  for (uint32_t i = 0; i < n; ++i) {
    const double ph = 2.0 * kPi * static_cast<double>((uint64_t{j} * i) % n) / n;
    ++hist[adc.convert(q27_from_volts((c_lsb - a_lsb * std::cos(ph)) * 5.0 / 1024.0))];
  }
  const std::vector<double> t_est = LevelsFromSineHistogram(hist, c_lsb, a_lsb);
  std::vector<double> t_true(kAdcTransitions);
  for (uint32_t k = 0; k < kAdcTransitions; ++k) {
    t_true[k] = p.transitions_q27[k] / adc_lsb_q27(5.0);
  }
  std::vector<double> dnl_err(kAdcTransitions - 1);
  const double w_est = (t_est.back() - t_est.front()) / (kAdcTransitions - 1);
  const std::vector<double> dnl_tab = adc_dnl_of(p.transitions_q27);
  for (uint32_t k = 0; k + 1 < kAdcTransitions; ++k) {
    dnl_err[k] = ((t_est[k + 1] - t_est[k]) / w_est - 1.0) - dnl_tab[k];
  }
  const std::vector<double> inl_est = InlOf(t_est), inl_true = InlOf(t_true);
  double inl_err = 0.0;
  for (uint32_t k = 0; k < kAdcTransitions; ++k) {
    inl_err = std::max(inl_err, std::fabs(inl_est[k] - inl_true[k]));
  }
  EXPECT_NEAR(Rms(dnl_true), 0.2, 1e-12);
  EXPECT_NEAR(Rms(dnl_tab), 0.2, 1e-4);  // Q27 rounding of the levels: 1.1e-6 LSB each
  std::printf("[ figure ] coherent histogram: DNL error rms %.5f LSB, INL error max %.5f LSB\n",
              Rms(dnl_err), inl_err);
  EXPECT_LT(Rms(dnl_err), 0.005);
  EXPECT_LT(inl_err, 0.01);
  EXPECT_GT(*std::max_element(inl_true.begin(), inl_true.end()), 0.1);  // there is INL to find
}

TEST(AdcTest, RandomPhaseHistogramDnlWithinStatisticalBound) {
  // The same test with random (uniform, independent) phases, as with an asynchronous signal
  // generator: each code count H_k is binomial, so the DNL estimate has sigma ~ 1/sqrt(H_k).
  // With 2^23 samples, H_k ~ 5000 at mid-scale (more toward the ends) giving 0.0125 LSB rms over
  // the codes; the bound is 0.02 LSB. (The levels themselves random-walk with sigma
  // pi * a / (2 sqrt(N)) = 0.29 LSB, which is why the INL test above samples coherently.)
  const std::vector<double> dnl_true = adc_random_dnl(0.2, 7);
  AdcParams p;
  p.transitions_q27 = adc_transitions_from_dnl(dnl_true, p.vref_v);
  Adc adc(p);
  prng::Xoshiro256ss rng(2024, 3);
  const uint32_t n = 1u << 23;
  const double c_lsb = 512.0, a_lsb = 0.52 * 1024.0;
  std::vector<uint64_t> hist(kAdcCodes, 0);
  for (uint32_t i = 0; i < n; ++i) {
    const double ph = kPi * static_cast<double>(rng.next() >> 11) / 9007199254740992.0 * 2.0;
    ++hist[adc.convert(q27_from_volts((c_lsb - a_lsb * std::cos(ph)) * 5.0 / 1024.0))];
  }
  const std::vector<double> t_est = LevelsFromSineHistogram(hist, c_lsb, a_lsb);
  const std::vector<double> dnl_tab = adc_dnl_of(p.transitions_q27);
  const double w_est = (t_est.back() - t_est.front()) / (kAdcTransitions - 1);
  std::vector<double> dnl_err(kAdcTransitions - 1);
  for (uint32_t k = 0; k + 1 < kAdcTransitions; ++k) {
    dnl_err[k] = ((t_est[k + 1] - t_est[k]) / w_est - 1.0) - dnl_tab[k];
  }
  std::printf("[ figure ] random-phase histogram: DNL error rms %.5f LSB\n", Rms(dnl_err));
  EXPECT_LT(Rms(dnl_err), 0.02);
  EXPECT_GT(Rms(dnl_err), 0.005);  // it is a statistical error, not zero (sanity of the model)
}

TEST(AdcTest, TransitionTableHelpersRoundTrip) {
  // INL bow in, INL out (endpoint-corrected, zero at both ends by construction).
  const std::vector<double> bow = adc_inl_bow(0.5);
  const std::vector<int32_t> t = adc_transitions_from_inl(bow, 5.0);
  const std::vector<double> inl = adc_inl_of(t);
  double err = 0.0;
  for (size_t k = 0; k < inl.size(); ++k) err = std::max(err, std::fabs(inl[k] - bow[k]));
  EXPECT_LT(err, 1e-5);  // Q27 rounding of the levels (1.1e-6 LSB) and the endpoint fit
  EXPECT_NEAR(*std::max_element(inl.begin(), inl.end()), 0.5, 1e-5);
  // A zero DNL profile gives exactly the ideal levels.
  const std::vector<int32_t> ideal = adc_transitions_from_dnl(std::vector<double>(1022, 0.0), 5.0);
  Adc adc(AdcParams{});
  for (uint32_t k = 1; k <= kAdcTransitions; ++k) ASSERT_EQ(ideal[k - 1], adc.coeffs()[k]) << k;
  // The random profile is reproducible for a seed and differs between seeds.
  EXPECT_EQ(adc_random_dnl(0.1, 3), adc_random_dnl(0.1, 3));
  EXPECT_NE(adc_random_dnl(0.1, 3), adc_random_dnl(0.1, 4));
}

TEST(AdcTest, DatasheetPresetStaysWithin2LsbOfIdealLevels) {
  // Absolute accuracy +-2 LSB (datasheet §26 Features): every level of the preset, after its
  // offset and gain error, lies within 2 LSB of the ideal k * LSB; INL 0.5 LSB bow; DNL small.
  const AdcParams p = adc_datasheet_typical(5);
  Adc adc(p);
  double worst = 0.0;
  for (uint32_t k = 1; k <= kAdcTransitions; ++k) {
    worst = std::max(worst, std::fabs(adc.coeffs()[k] / adc_lsb_q27(5.0) - k));
  }
  std::printf("[ figure ] preset: worst level error %.3f LSB\n", worst);
  EXPECT_LT(worst, 2.0);
  EXPECT_GT(worst, 1.0);  // the errors are really there
  const std::vector<double> dnl = adc_dnl_of(p.transitions_q27);
  double dmax = 0.0;
  for (double d : dnl) dmax = std::max(dmax, std::fabs(d));
  EXPECT_LT(dmax, 0.4);
  EXPECT_GT(dmax, 0.15);
  EXPECT_DOUBLE_EQ(p.noise_lsb, 0.5);
}

// ------------------------------------------------------------------------------------------
// Integer block vs double twin
// ------------------------------------------------------------------------------------------

TEST(AdcTest, IdealCodesIdenticalToDoubleTwinOnDenseGrid) {
  // Every Q27 voltage on a 997-unit grid from -0.1 V to Vref + 0.1 V, plus every ideal level
  // and its neighbour: identical codes except where the twin's V * 1024 / Vref (after offset and
  // gain) lies within 1e-9 of an integer, where double rounding may fall on either side (the
  // integer block's levels are exact ceilings). Those points are counted and must be rare.
  struct Case {
    double vref, offset, gain;
  };
  const Case cases[] = {{5.0, 0, 0},         {1.1, 0, 0},          {2.56, 0, 0}, {3.3, 0, 0},
                        {5.0, 0.37, 0.0023}, {5.0, -1.25, -0.004}, {1.1, 0.5, 0}};
  uint64_t compared = 0, excluded = 0;
  for (const Case& c : cases) {
    AdcParams p;
    p.vref_v = c.vref;
    p.offset_lsb = c.offset;
    p.gain_error = c.gain;
    Adc adc(p);
    AdcRef ref(p);
    std::vector<int32_t> grid;
    for (int32_t v = q27_from_volts(-0.1); v < q27_from_volts(c.vref + 0.1); v += 997) {
      grid.push_back(v);
    }
    for (uint32_t k = 1; k < kAdcCodes; ++k) {
      grid.push_back(adc.coeffs()[k]);
      grid.push_back(adc.coeffs()[k] - 1);
    }
    for (int32_t v : grid) {
      const double x = ref.code_real(volts_from_q27(v));
      if (std::fabs(x - std::round(x)) < 1e-9) {
        ++excluded;
        continue;
      }
      ++compared;
      ASSERT_EQ(adc.convert(v), ref.convert_q27(v))
          << "vref " << c.vref << " offset " << c.offset << " gain " << c.gain << " v " << v;
    }
  }
  std::printf("[ figure ] twin grid: %llu compared, all identical; %llu excluded (ties)\n",
              static_cast<unsigned long long>(compared), static_cast<unsigned long long>(excluded));
  EXPECT_GT(compared, 3000000u);
  EXPECT_LT(excluded, compared / 100);
}

TEST(AdcTest, TableCodesIdenticalToDoubleTwin) {
  // With a DNL table and no offset/gain the twin compares V with the same levels (as doubles):
  // identical everywhere, no exclusion.
  AdcParams p;
  p.transitions_q27 = adc_transitions_from_dnl(adc_random_dnl(0.15, 9), 5.0);
  Adc adc(p);
  AdcRef ref(p);
  for (int32_t v = q27_from_volts(-0.1); v < q27_from_volts(5.1); v += 1009) {
    ASSERT_EQ(adc.convert(v), ref.convert_q27(v)) << v;
  }
  for (int32_t t : p.transitions_q27) {
    ASSERT_EQ(adc.convert(t), ref.convert_q27(t));
    ASSERT_EQ(adc.convert(t - 1), ref.convert_q27(t - 1));
  }
  // With offset and gain on top, the block's levels are ceilings of (T / (1 + g) - o) and the twin
  // computes (V + o)(1 + g): identical except where (V + o)(1 + g) lies within 1e-6 Q27 units of a
  // level (double rounding of the product, about 1e-16 relative, may fall either side).
  p.offset_lsb = 0.61;
  p.gain_error = -0.0037;
  Adc adc2(p);
  AdcRef ref2(p);
  const double lsb_v = 5.0 / 1024.0;
  uint64_t compared = 0, excluded = 0;
  for (int32_t v = q27_from_volts(-0.1); v < q27_from_volts(5.1); v += 1009) {
    const double x = (volts_from_q27(v) + 0.61 * lsb_v) * (1.0 - 0.0037) * kOneVolt;
    const auto it = std::lower_bound(p.transitions_q27.begin(), p.transitions_q27.end(),
                                     static_cast<int32_t>(std::floor(x)));
    const bool near = (it != p.transitions_q27.end() && std::fabs(*it - x) < 1e-6) ||
                      (it != p.transitions_q27.begin() && std::fabs(*(it - 1) - x) < 1e-6);
    if (near) {
      ++excluded;
      continue;
    }
    ++compared;
    ASSERT_EQ(adc2.convert(v), ref2.convert_q27(v)) << v;
  }
  EXPECT_GT(compared, 600000u);
  EXPECT_LT(excluded, 10u);
}

TEST(AdcTest, NoiseStatisticsMatchTwinAndTheory) {
  // V = 500.3 LSB, sigma = 0.7 LSB: E[floor(V/LSB + n)] = 500.3 - 0.5 = 499.8 (exact to 1e-4
  // for sigma > 0.5 LSB), std = sqrt(0.7^2 + 1/12) = 0.757 LSB. 2^18 conversions: standard error
  // of the mean 0.0015 LSB, so 0.01 is > 6 sigma; std within 2 % (its standard error is 0.14 %,
  // and the Irwin-Hall(4) noise of the block is close to Gaussian in variance by construction).
  AdcParams p;
  p.noise_lsb = 0.7;
  p.seed = 42;
  Adc adc(p);
  AdcRef ref(p);
  const int32_t v = static_cast<int32_t>(std::llround(500.3 * 655360.0));
  const uint32_t n = 1u << 18;
  double s1 = 0, s2 = 0, r1 = 0, r2 = 0;
  for (uint32_t i = 0; i < n; ++i) {
    const double a = adc.convert(v), b = ref.convert_q27(v);
    s1 += a;
    s2 += a * a;
    r1 += b;
    r2 += b * b;
  }
  const double ma = s1 / n, mb = r1 / n;
  const double sa = std::sqrt(s2 / n - ma * ma), sb = std::sqrt(r2 / n - mb * mb);
  const double sd = std::sqrt(0.49 + 1.0 / 12.0);
  std::printf(
      "[ figure ] noise: mean %.4f / %.4f, std %.4f / %.4f (block / twin, theory 499.8 / %.4f)\n",
      ma, mb, sa, sb, sd);
  EXPECT_NEAR(ma, 499.8, 0.01);
  EXPECT_NEAR(mb, 499.8, 0.01);
  EXPECT_NEAR(sa / sd, 1.0, 0.02);
  EXPECT_NEAR(sb / sd, 1.0, 0.02);
  EXPECT_NEAR(ma, mb, 0.01);
}

// ------------------------------------------------------------------------------------------
// Determinism and parameters
// ------------------------------------------------------------------------------------------

TEST(AdcTest, NoisyConversionsAreDeterministicAndResettable) {
  // Offset, gain and noise without a libm-built table (the preset's INL bow uses std::sin), so
  // the pinned value depends on integer and IEEE +-*/ arithmetic only.
  AdcParams p;
  p.offset_lsb = 0.3;
  p.gain_error = 0.001;
  p.noise_lsb = 0.5;
  p.seed = 3;
  Adc a(p), b(p);
  Digest da, db;
  for (int32_t i = 0; i < 20000; ++i) {
    const int32_t v = i * 33554;  // 0 .. 5 V ramp
    da.u32(a.convert(v));
    db.u32(b.convert(v));
  }
  a.digest(da);
  b.digest(db);
  EXPECT_EQ(da.value(), db.value());
  EXPECT_EQ(da.value(),
            0x1502B58966D3E82Full);  // pinned: any change of the arithmetic changes this value
  a.reset();
  Digest dr;
  for (int32_t i = 0; i < 20000; ++i) dr.u32(a.convert(i * 33554));
  a.digest(dr);
  EXPECT_EQ(dr.value(), da.value());
  AdcParams q = p;
  q.seed = 4;
  Adc c(q);
  Digest dc;
  for (int32_t i = 0; i < 20000; ++i) dc.u32(c.convert(i * 33554));
  c.digest(dc);
  EXPECT_NE(dc.value(), da.value());
}

TEST(AdcTest, BadParametersThrowNamingTheParameter) {
  auto with = [](const std::function<void(AdcParams&)>& f) {
    return [f] {
      AdcParams p;
      f(p);
      Adc adc(p);
    };
  };
  ExpectThrowsNaming(with([](AdcParams& p) { p.vref_v = 0.0; }), "adc.vref_v");
  ExpectThrowsNaming(with([](AdcParams& p) { p.vref_v = -5.0; }), "adc.vref_v");
  ExpectThrowsNaming(with([](AdcParams& p) { p.vref_v = std::nan(""); }), "adc.vref_v");
  ExpectThrowsNaming(with([](AdcParams& p) { p.noise_lsb = -0.1; }), "adc.noise_lsb");
  ExpectThrowsNaming(with([](AdcParams& p) { p.noise_lsb = 9.0; }), "adc.noise_lsb");
  ExpectThrowsNaming(with([](AdcParams& p) { p.offset_lsb = 100; }), "adc.offset_lsb");
  ExpectThrowsNaming(with([](AdcParams& p) { p.gain_error = 0.6; }), "adc.gain_error");
  ExpectThrowsNaming(with([](AdcParams& p) { p.transitions_q27.assign(10, 0); }),
                     "adc.transitions_q27.size()");
  ExpectThrowsNaming(with([](AdcParams& p) {
                       p.transitions_q27 =
                           adc_transitions_from_dnl(std::vector<double>(1022, 0.0), 5.0);
                       p.transitions_q27[300] = p.transitions_q27[298];  // goes backwards
                     }),
                     "adc.transitions_q27[300]");
  ExpectThrowsNaming(
      [] {
        std::vector<double> d(1022, 0.0);
        d[5] = -1.5;
        adc_transitions_from_dnl(d, 5.0);
      },
      "adc.dnl_lsb[5]");
  ExpectThrowsNaming(
      [] {
        std::vector<double> inl(1023, 0.0);
        inl[40] = -1.5;
        adc_transitions_from_inl(inl, 5.0);
      },
      "adc.inl_lsb[40]");
  ExpectThrowsNaming([] { adc_random_dnl(0.3, 1); }, "adc.dnl_rms_lsb");
  ExpectThrowsNaming(
      [] {
        AdcParams p;
        p.vref_v = 0.0;
        AdcRef r(p);
      },
      "adc.vref_v");
}

// ------------------------------------------------------------------------------------------
// Multiplexer schedule
// ------------------------------------------------------------------------------------------

TEST(AdcScheduleTest, TenSamplesPerChannelPerFrameAtPredictedInstants) {
  AdcSchedule s(AdcScheduleParams{});
  // S/H 2 ADC clocks = 16 us after the trigger: round(6.4) = 6 samples (15 us, 1 us early).
  EXPECT_EQ(s.sh_offset_samples(), 6u);
  EXPECT_EQ(s.frame().size(), 60u);
  for (int c = 0; c < 6; ++c) EXPECT_EQ(s.samples_per_channel(c), 10u) << c;
  // Slot q = 8 r + c (round r, position c) samples at 50 q + 6.
  size_t i = 0;
  for (uint32_t r = 0; r < 10; ++r) {
    for (uint32_t c = 0; c < 6; ++c, ++i) {
      ASSERT_EQ(s.frame()[i].sample, 50 * (8 * r + c) + 6);
      ASSERT_EQ(s.frame()[i].channel, static_cast<int>(c));
    }
  }
  // channel_at agrees with the list at every sample of two frames, and nowhere else samples.
  uint32_t hits = 0;
  for (uint64_t n = 0; n < 2 * kSamplesPerFrame; ++n) {
    const int ch = s.channel_at(n);
    const uint32_t in = static_cast<uint32_t>(n % kSamplesPerFrame);
    const bool listed = std::any_of(s.frame().begin(), s.frame().end(),
                                    [&](const AdcSampleInstant& x) { return x.sample == in; });
    ASSERT_EQ(ch != kAdcIdle, listed) << n;
    hits += (ch != kAdcIdle);
  }
  EXPECT_EQ(hits, 120u);
  EXPECT_EQ(s.channel_at(6), 0);
  EXPECT_EQ(s.channel_at(56), 1);
  EXPECT_EQ(s.channel_at(256), 5);
  EXPECT_EQ(s.channel_at(406), 0);                         // next round
  EXPECT_EQ(s.channel_at(kSamplesPerFrame * 7 + 106), 2);  // periodic in the frame
  EXPECT_EQ(s.channel_at(5), kAdcIdle);
  EXPECT_EQ(s.channel_at(7), kAdcIdle);
}

TEST(AdcScheduleTest, IdleSlotsProduceNoConversion) {
  AdcSchedule s(AdcScheduleParams{});
  for (uint32_t r = 0; r < 10; ++r) {
    for (uint32_t slot : {6u, 7u}) {
      for (uint32_t k = 0; k < 50; ++k) {
        ASSERT_EQ(s.channel_at(400 * r + 50 * slot + k), kAdcIdle);
      }
    }
  }
  // Through the sampler: 60 conversions per frame, none in idle slots.
  AdcSampler sampler(AdcParams{}, AdcScheduleParams{});
  int32_t v[6];
  for (int c = 0; c < 6; ++c) v[c] = q27_from_volts(0.5 + 0.7 * c);
  uint32_t conversions = 0;
  for (uint64_t n = 0; n < kSamplesPerFrame; ++n) {
    const int ch = sampler.process(n, v);
    if (ch != kAdcIdle) {
      ++conversions;
      EXPECT_EQ(n % 50, 6u);
      EXPECT_LT(n % 400, 300u);
    }
  }
  EXPECT_EQ(conversions, 60u);
  EXPECT_EQ(sampler.adc().conversions(), 60u);
  EXPECT_EQ(sampler.code(0), 102);  // floor(0.5 * 1024 / 5) = 102
  EXPECT_EQ(sampler.code(5), 819);  // floor(4.0 * 1024 / 5) = 819.2
}

TEST(AdcScheduleTest, BadSchedulesThrowNamingTheParameter) {
  auto with = [](const std::function<void(AdcScheduleParams&)>& f) {
    return [f] {
      AdcScheduleParams p;
      f(p);
      AdcSchedule s(p);
    };
  };
  // 40 samples = 100 us < 13.5 ADC clocks = 108 us: a Timer1 faster than the conversion.
  ExpectThrowsNaming(with([](AdcScheduleParams& p) {
                       p.slot_samples = 40;
                       p.rounds_per_frame = 10;
                       p.frame_samples = 3200;
                     }),
                     "adc_schedule.slot_samples");
  ExpectThrowsNaming(with([](AdcScheduleParams& p) {
                       p.slot_samples = 43;  // 107.5 us: still too fast
                       p.frame_samples = 43 * 80;
                     }),
                     "adc_schedule.slot_samples");
  EXPECT_NO_THROW(with([](AdcScheduleParams& p) {
    p.slot_samples = 44;  // 110 us: fits
    p.frame_samples = 44 * 80;
  })());
  ExpectThrowsNaming(with([](AdcScheduleParams& p) { p.rounds_per_frame = 9; }),
                     "adc_schedule.rounds_per_frame");
  ExpectThrowsNaming(with([](AdcScheduleParams& p) { p.round.push_back(0); }),
                     "adc_schedule.rounds_per_frame");
  ExpectThrowsNaming(with([](AdcScheduleParams& p) { p.round[3] = 6; }), "adc_schedule.round[3]");
  ExpectThrowsNaming(with([](AdcScheduleParams& p) { p.round[0] = -2; }), "adc_schedule.round[0]");
  ExpectThrowsNaming(with([](AdcScheduleParams& p) { p.round.clear(); }), "adc_schedule.round");
  ExpectThrowsNaming(with([](AdcScheduleParams& p) { p.prescaler = 64; }),  // 250 kHz
                     "adc_schedule.prescaler");
  ExpectThrowsNaming(with([](AdcScheduleParams& p) { p.prescaler = 100; }),
                     "adc_schedule.prescaler");
  ExpectThrowsNaming(with([](AdcScheduleParams& p) { p.num_channels = 0; }),
                     "adc_schedule.num_channels");
  ExpectThrowsNaming(with([](AdcScheduleParams& p) { p.sh_delay_adc_clocks = 20; }),
                     "adc_schedule.sh_delay_adc_clocks");
}

TEST(AdcScheduleTest, SamplerDigestIsDeterministic) {
  const AdcParams ap = adc_datasheet_typical(8);
  AdcSampler a(ap, AdcScheduleParams{}), b(ap, AdcScheduleParams{});
  int32_t v[6];
  Digest da, db;
  for (uint64_t n = 0; n < 3 * kSamplesPerFrame; ++n) {
    for (int c = 0; c < 6; ++c) v[c] = static_cast<int32_t>((n * 97 + 1000003u * static_cast<uint32_t>(c)) % 671088640u);
    if (a.process(n, v) != kAdcIdle) da.u32(a.code(a.schedule().channel_at(n)));
    if (b.process(n, v) != kAdcIdle) db.u32(b.code(b.schedule().channel_at(n)));
  }
  a.digest(da);
  b.digest(db);
  EXPECT_EQ(da.value(), db.value());
  EXPECT_EQ(a.adc().conversions(), 180u);
}
