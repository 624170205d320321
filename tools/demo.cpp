// `hypercube demo`: the bit-exact chain and its reference twin on the paper's two setups, with a
// printed summary, CSV streams and plots.
#include "tools/demo.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <stdexcept>

#include "dsp/chain.hpp"
#include "dsp/chain_ref.hpp"
#include "plot/plot.hpp"
#include "sim/optics.hpp"

namespace hc::tools {

namespace {

struct Setup {
  std::string name;
  std::string title;
  ChainParams chain;
  sim::LedEmitter led[kNumCarriers];
  bool lit[kNumCarriers];
  double ambient_a;
  sim::Pose (*pose)(double t);
};

// XY table (paper §4, Fig. 6): LED 1.5 m ahead of the sensor; the sensor rasters over +-0.3 m in
// X while Y sweeps -0.2..0.2 m.
sim::Pose xy_pose(double t) {
  sim::Pose p;
  const double ph = std::fmod(t, 1.0);
  p.position = {0.3 * (ph < 0.5 ? 4 * ph - 1 : 3 - 4 * ph), -0.2 + 0.2 * t, 0.0};
  p.boresight_world = {0, 0, 1};
  return p;
}

// Robot (paper §5, Fig. 7): sensor looking up at the LED bar 2 m above, on a 1 m circle.
sim::Pose robot_pose(double t) {
  sim::Pose p;
  const double w = 2 * M_PI / 8.0;  // one turn in 8 s
  p.position = {0.5 * std::cos(w * t), 0.5 * std::sin(w * t), 0.0};
  p.boresight_world = {0, 0, 1};
  return p;
}

std::vector<Setup> setups() {
  std::vector<Setup> s(2);
  s[0].name = "xy_table";
  s[0].title = "XY table: one 17 kHz LED, 1.5 m ahead";
  s[0].chain = ChainParams::xy_table();
  s[0].led[0].position = {0.1, 0, 1.5};
  s[0].led[1].position = {0, 0, 1.5};
  s[0].led[0].axis = s[0].led[1].axis = {0, 0, -1};
  s[0].lit[0] = false;  // the 11 kHz LED of the board is dark in this experiment
  s[0].lit[1] = true;
  s[0].ambient_a = 0.5e-6;
  s[0].pose = xy_pose;

  s[1].name = "robot";
  s[1].title = "Robot: 5 and 11 kHz LEDs on a bar 2 m above";
  s[1].chain = ChainParams::robot();
  s[1].led[0].position = {-0.15, 0, 2.0};
  s[1].led[1].position = {0.15, 0, 2.0};
  s[1].led[0].axis = s[1].led[1].axis = {0, 0, -1};
  s[1].lit[0] = s[1].lit[1] = true;
  s[1].ambient_a = 0.5e-6;
  s[1].pose = robot_pose;
  for (auto& x : s) {
    // LED oscillators are not exactly at nominal: +0.4 % and -0.3 %.
    x.chain.synth.led[0].freq_mhz = static_cast<uint64_t>(x.chain.nominal_hz[0] * 1004.0);
    x.chain.synth.led[1].freq_mhz = static_cast<uint64_t>(x.chain.nominal_hz[1] * 997.0);
    x.chain.synth.noise.seed = 2017;
    x.chain.trace_decimation = 40;  // 10 kHz PLL trace
  }
  return s;
}

int32_t to_pa(double a) {
  return static_cast<int32_t>(std::lround(a * 1e12));
}

SynthesisPoint point_at(const Setup& s, uint64_t j) {
  const double t = static_cast<double>(j) * kSamplesPerEnvelope / kFs;
  const sim::Pose pose = s.pose(t);
  SynthesisPoint pt{};
  for (int c = 0; c < kNumCarriers; ++c) {
    const auto i = sim::photocurrents(pose, s.led[c]);
    for (int pd = 0; pd < kNumPhotodiodes; ++pd)
      pt.env[pd][c] = s.lit[c] ? to_pa(i[static_cast<size_t>(pd)]) : 0;
  }
  for (int pd = 0; pd < kNumPhotodiodes; ++pd) pt.ambient[pd] = to_pa(s.ambient_a);
  return pt;
}

// Difference over sum (paper Fig. 4): S_phi = (Sr - Sl)/(Sr + Sl), S_psi = (Sm - Sv)/(Sm + Sv).
void ratios(double l, double r, double m, double& s_phi, double& s_psi) {
  const double v = 0.5 * (l + r);
  s_phi = (r + l) > 0 ? (r - l) / (r + l) : 0.0;
  s_psi = (m + v) > 0 ? (m - v) / (m + v) : 0.0;
}

struct Summary {
  double lock_ms[kNumCarriers];
  size_t conversions = 0, identical = 0;
  int max_diff = 0;
  double rms_phi = 0, rms_psi = 0;
  double mean_code[kNumChannels] = {};
  size_t frames_compared = 0;
  double seconds = 0, run_s = 0;
};

std::string fmt(const char* f, double a) {
  char b[64];
  std::snprintf(b, sizeof b, f, a);
  return b;
}

}  // namespace

int run_demo(const DemoOptions& o) {
  std::filesystem::create_directories(o.out_dir);
  int failures = 0;
  for (const Setup& s : setups()) {
    const uint64_t frames = static_cast<uint64_t>(std::lround(o.duration_s * 100.0));
    Chain chain(s.chain);
    // The double twin synthesises no noise: compare it with a noise-free bit-exact chain.
    ChainParams nf = s.chain;
    nf.synth.noise.enabled = false;
    nf.trace_decimation = 0;
    Chain chain_nf(nf);
    ChainRef twin(nf);
    ChainFrame fnf;
    const PointSource src = [&s](uint64_t j) { return point_at(s, j); };
    ChainFrame f;
    ChainRefFrame rf;
    Summary sum;
    for (double& x : sum.lock_ms) x = -1;
    std::ostringstream conv_csv, frame_csv, trace_csv;
    conv_csv << "sample,channel,code,v_uv,code_noise_free,twin_code_noise_free\n";
    frame_csv << "frame,t_s,locked0,locked1,f0_hz,f1_hz,s_phi_codes,s_psi_codes,s_phi_true,"
                 "s_psi_true\n";
    trace_csv << "t_ms,df0_hz,df1_hz,lock0,lock1,locked0,locked1\n";
    const int c_ratio = s.lit[0] ? 0 : 1;  // the carrier whose ratios are shown
    const auto t0 = std::chrono::steady_clock::now();
    double run_s = 0;
    for (uint64_t k = 0; k < frames; ++k) {
      const auto a = std::chrono::steady_clock::now();
      chain.run_frame(src, f);
      run_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count();
      chain_nf.run_frame(src, fnf);
      twin.run_frame(src, rf);
      double acc[kNumChannels] = {};
      int cnt[kNumChannels] = {};
      for (size_t i = 0; i < f.conversions.size(); ++i) {
        const ChainConversion& c = f.conversions[i];
        const int tc = rf.conversions[i].code;
        conv_csv << (k * kSamplesPerFrame + c.sample) << ',' << c.channel << ',' << c.code << ','
                 << std::lround(volts_from_q27(c.v_q27) * 1e6) << ',' << fnf.conversions[i].code
                 << ',' << tc << '\n';
        acc[c.channel] += c.code;
        ++cnt[c.channel];
        if (fnf.locked[0] || fnf.locked[1]) {
          const int nc = fnf.conversions[i].code;
          ++sum.conversions;
          sum.identical += (nc == tc);
          sum.max_diff = std::max(sum.max_diff, std::abs(nc - tc));
        }
      }
      for (const PllTracePoint& t : f.trace) {
        double df[kNumCarriers];
        for (int c = 0; c < kNumCarriers; ++c) {
          df[c] = double(t.freq_word[c]) * kFs / 4294967296.0 - s.chain.nominal_hz[c];
          if (t.locked[c] && sum.lock_ms[c] < 0) sum.lock_ms[c] = double(t.sample) * 1e3 / kFs;
        }
        trace_csv << double(t.sample) * 1e3 / kFs << ',' << df[0] << ',' << df[1] << ','
                  << double(t.lock_metric[0]) / (1 << 30) << ','
                  << double(t.lock_metric[1]) / (1 << 30) << ',' << t.locked[0] << ','
                  << t.locked[1] << '\n';
      }
      const int b = channel_of(c_ratio, 0);
      double m[3];
      for (int pd = 0; pd < 3; ++pd) m[pd] = cnt[b + pd] ? acc[b + pd] / cnt[b + pd] : 0;
      double sp, ss, tp, ts;
      ratios(m[0], m[1], m[2], sp, ss);
      // Truth at the frame's centre, delayed by the lock-in low-pass group delay (~2.25 ms).
      const SynthesisPoint truth = point_at(s, k * 10 + 3);
      ratios(truth.env[0][c_ratio], truth.env[1][c_ratio], truth.env[2][c_ratio], tp, ts);
      frame_csv << k << ',' << double(k) / 100.0 << ',' << f.locked[0] << ',' << f.locked[1] << ','
                << double(f.freq_word[0]) * kFs / 4294967296.0 << ','
                << double(f.freq_word[1]) * kFs / 4294967296.0 << ',' << sp << ',' << ss << ','
                << tp << ',' << ts << '\n';
      if (f.locked[c_ratio] && k >= 5) {
        sum.rms_phi += (sp - tp) * (sp - tp);
        sum.rms_psi += (ss - ts) * (ss - ts);
        ++sum.frames_compared;
        for (int ch = 0; ch < kNumChannels; ++ch)
          sum.mean_code[ch] += cnt[ch] ? acc[ch] / cnt[ch] : 0;
      }
      if (o.progress && (k + 1) % 50 == 0) {
        std::fprintf(stderr, "\r  %s: %llu/%llu frames", s.name.c_str(),
                     static_cast<unsigned long long>(k + 1),
                     static_cast<unsigned long long>(frames));
      }
    }
    if (o.progress) std::fprintf(stderr, "\r%60s\r", "");
    sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    sum.run_s = run_s;
    const std::string base = o.out_dir + "/" + s.name;
    plot::write_file_atomic(base + "_conversions.csv", conv_csv.str());
    plot::write_file_atomic(base + "_frames.csv", frame_csv.str());
    plot::write_file_atomic(base + "_pll_trace.csv", trace_csv.str());

    const double n = double(std::max<size_t>(sum.frames_compared, 1));
    std::printf("%s\n", s.title.c_str());
    for (int c = 0; c < kNumCarriers; ++c) {
      std::printf("  PLL %5.0f Hz: %s\n", s.chain.nominal_hz[c],
                  !s.lit[c]
                      ? (sum.lock_ms[c] < 0 ? "LED dark, never locked (correct)"
                                            : "LED dark but LOCKED (wrong)")
                      : (sum.lock_ms[c] < 0
                             ? "NOT locked (wrong)"
                             : ("locked after " + fmt("%.1f", sum.lock_ms[c]) + " ms").c_str()));
      if (s.lit[c] == (sum.lock_ms[c] < 0)) ++failures;
    }
    std::printf("  ADC codes, mean per channel after lock (l r m):");
    for (int c = 0; c < kNumCarriers; ++c) {
      std::printf("  %.0f kHz:", s.chain.nominal_hz[c] / 1000);
      for (int pd = 0; pd < 3; ++pd) std::printf(" %.1f", sum.mean_code[channel_of(c, pd)] / n);
    }
    std::printf(
        "\n  bit-exact vs double twin (both noise-free): %zu of %zu codes identical (%.2f %%), max "
        "|diff| %d LSB\n",
        sum.identical, sum.conversions,
        100.0 * double(sum.identical) / double(std::max<size_t>(sum.conversions, 1)), sum.max_diff);
    std::printf(
        "  difference over sum at %.0f kHz, codes vs true photocurrents: rms error S_phi %.4f, "
        "S_psi %.4f over %zu frames\n",
        s.chain.nominal_hz[c_ratio] / 1000, std::sqrt(sum.rms_phi / n), std::sqrt(sum.rms_psi / n),
        sum.frames_compared);
    std::printf(
        "  %.2f s of signal: bit-exact chain %.1fx real time (with the twin: %.2f s wall)\n",
        o.duration_s, o.duration_s / std::max(run_s, 1e-9), sum.seconds);

    const std::string lock_png = base + "_pll_lock.png";
    std::string err = plot::gnuplot_png(
        lock_png,
        "set datafile separator ','\nset multiplot layout 2,1 title '" + s.title +
            ": PLL lock transient'\nset xrange [0:60]\nset grid\nset ylabel 'NCO - nominal (Hz)'\n"
            "plot '" +
            base + "_pll_trace.csv' every ::1 u 1:2 w l t '" +
            fmt("%.0f Hz", s.chain.nominal_hz[0]) + "', '' every ::1 u 1:3 w l t '" +
            fmt("%.0f Hz", s.chain.nominal_hz[1]) +
            "'\nset ylabel 'lock metric'\nset xlabel 'time (ms)'\nset yrange [-0.2:1.1]\n"
            "plot '' every ::1 u 1:4 w l t 'carrier 0', '' every ::1 u 1:5 w l t 'carrier 1', "
            "0.6 w l dt 2 t 'assert', 0.3 w l dt 3 t 'deassert'\nunset multiplot");
    if (!err.empty()) std::fprintf(stderr, "warning: %s\n", err.c_str());
    const std::string ratio_png = base + "_ratios.png";
    err = plot::gnuplot_png(
        ratio_png,
        "set datafile separator ','\nset grid\nset xlabel 'time (s)'\nset ylabel 'ratio'\n"
        "set title '" +
            s.title +
            ": difference over sum, ADC codes vs true photocurrents'\n"
            "plot '" +
            base +
            "_frames.csv' every ::1 u 2:7 w l lw 2 t 'S_{phi} codes', '' every ::1 u "
            "2:9 w l dt 2 t 'S_{phi} true', '' every ::1 u 2:8 w l lw 2 t 'S_{psi} codes', '' "
            "every ::1 "
            "u 2:10 w l dt 2 t 'S_{psi} true'");
    if (!err.empty()) std::fprintf(stderr, "warning: %s\n", err.c_str());
    std::printf("  wrote %s_{conversions,frames,pll_trace}.csv, %s, %s\n\n", base.c_str(),
                lock_png.c_str(), ratio_png.c_str());
  }
  return failures == 0 ? 0 : 1;
}

}  // namespace hc::tools
