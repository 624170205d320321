// The motion-capture options of `hypercube calibrate` and `hypercube analyze` (docs/mocap.md):
// a recording of `hypercube record` (RUN) aligned in time with a mocap export, and the LED
// positions in the mocap's world. Reading and aligning are sim/mocap's and hil/recording's; this
// is their one use by the commands.
#ifndef HC_TOOLS_MOCAP_OPTIONS_HPP
#define HC_TOOLS_MOCAP_OPTIONS_HPP

#include <CLI/CLI.hpp>
#include <cstdio>
#include <string>
#include <vector>

#include "hil/recording.hpp"
#include "sim/input_file.hpp"
#include "sim/mocap.hpp"
#include "tools/numeric_options.hpp"

namespace hc::tools {

struct MocapOpts {
  std::string file, body;
  std::vector<double> led0, led1;  // x, y, z (m) of the LED of carrier 0 and 1
  double latency_ms = 0;
};

inline void add_mocap_options(CLI::App* c, MocapOpts& o) {
  c->add_option("--mocap", o.file,
                "input is a recording of `hypercube record`: the motion-capture export (project "
                "CSV, Vicon Nexus Segments or OptiTrack Motive rigid body) to align it with "
                "(docs/mocap.md)");
  c->add_option("--mocap-body", o.body,
                "--mocap: the rigid body or segment (when there are several)");
  c->add_option("--led", o.led0, "--mocap: LED of carrier 0 at X,Y,Z (m, the mocap's world)")
      ->delimiter(',')
      ->expected(3)
      ->check(NumberIn(-1000, 1000));
  c->add_option("--led1", o.led1, "--mocap: LED of carrier 1 at X,Y,Z (m)")
      ->delimiter(',')
      ->expected(3)
      ->check(NumberIn(-1000, 1000));
  c->add_option("--latency-ms", o.latency_ms,
                "--mocap: the sensor's latency (its frames trail the motion by it), ms; 0: the "
                "offset found includes it")
      ->check(NumberIn(0, 1000));
}

struct AlignedRun {
  hil::RecordingRead rec;
  sim::MocapTrack mocap;
  sim::Alignment align;
  sim::LedPositions leds;
  int carrier = -1;  // aligned on
};

// Throws std::invalid_argument / hil::RecordingError / sim::MocapError for bad input and
// sim::MocapAlignError when the alignment is refused.
inline AlignedRun load_aligned_run(const std::string& run, const MocapOpts& o) {
  if (o.led0.empty() && o.led1.empty())
    throw std::invalid_argument(
        "--mocap needs the LED position(s) in the mocap's world: --led X,Y,Z "
        "(carrier 0) and/or --led1 X,Y,Z");
  AlignedRun a;
  a.rec = hil::parse_recording(sim::read_input_file(run, "recording"), run);
  a.mocap = sim::parse_mocap(sim::read_input_file(o.file, "motion-capture export"), o.file, o.body);
  if (!o.led0.empty()) a.leds[0] = sim::LedPosition{o.led0[0], o.led0[1], o.led0[2]};
  if (!o.led1.empty()) a.leds[1] = sim::LedPosition{o.led1[0], o.led1[1], o.led1[2]};
  a.carrier = sim::alignment_carrier(a.rec.frames, a.leds);
  if (a.carrier < 0)
    throw sim::MocapAlignError(run +
                               ": no carrier with an LED given has 10 usable frames to align");
  a.align = sim::align_mocap(
      sim::sensor_motion(a.rec.frames, a.carrier, *a.leds[static_cast<size_t>(a.carrier)],
                         1e-3 * o.latency_ms),
      a.mocap);
  return a;
}

inline void print_alignment(const AlignedRun& a, const std::string& file) {
  std::printf("mocap %s: %s%s%s, %zu samples at %.1f Hz, %zu dropped\n", file.c_str(),
              sim::mocap_format_name(a.mocap.format), a.mocap.body.empty() ? "" : " body ",
              a.mocap.body.c_str(), a.mocap.t_s.size(), a.mocap.rate_hz, a.mocap.dropped);
  // 0.1 ms: the board clock's microsecond phase moves the last digits from run to run.
  std::printf("aligned on carrier %d: mocap time = %.4f s (+- %.1f ms) + board time", a.carrier,
              a.align.offset_s, 1e3 * a.align.offset_sigma_s);
  if (a.align.drift_estimated)
    std::printf(" x (1 %+.2f ppm +- %.2f ppm)", 1e6 * a.align.drift, 1e6 * a.align.drift_sigma);
  std::printf("; correlation %.4f (runner-up %.4f), %zu frames, residual %.3f mm RMS\n",
              a.align.correlation, a.align.second_correlation, a.align.points,
              1e3 * a.align.residual_rms_m);
  std::printf("  %s\n", a.align.drift_note.c_str());
}

}  // namespace hc::tools

#endif  // HC_TOOLS_MOCAP_OPTIONS_HPP
