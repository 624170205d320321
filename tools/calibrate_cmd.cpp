// `hypercube calibrate`: fits Eq. 1 (Sensors 2017, §5.1) to ground truth by minimising the mean
// Euclidean error (sim/calibrate.hpp) and writes a calibration file (docs/calibration.md).
// Exit codes: 0 written; 1 the fit failed or the firmware could not use it (too few points,
// rank-deficient data, Q7.24 overflow); 2 bad input (unreadable, malformed, bad option).
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <sstream>

#include "plot/plot.hpp"
#include "sim/calibrate.hpp"
#include "sim/eq1_fit.hpp"
#include "sim/input_file.hpp"
#include "sim/vector_set.hpp"
#include "tools/command.hpp"
#include "tools/mocap_options.hpp"
#include "tools/numeric_options.hpp"

namespace hc::tools {

namespace {

struct CalibrateOpts {
  std::string input;
  std::string out;
  std::optional<int> carrier;
  double holdout = 0.2;
  size_t block = 50;
  std::optional<double> z_m;
  int max_iterations = 1000;
  bool quiet = false;
  MocapOpts mocap;
};

std::string mm(double m) {
  if (!std::isfinite(m)) return "-";
  char b[32];
  std::snprintf(b, sizeof b, "%.3f", 1e3 * m);
  return b;
}

void print_row(const char* name, const sim::ErrorStats& s) {
  std::printf("  %-18s %7zu %9s %9s %9s %9s %9s\n", name, s.points, mm(s.mean_m).c_str(),
              mm(s.sigma_x_m).c_str(), mm(s.sigma_y_m).c_str(), mm(s.rms_m).c_str(),
              mm(s.max_m).c_str());
}

sim::CalInput read_input(const CalibrateOpts& o) {
  if (!o.mocap.file.empty()) {
    if (std::filesystem::is_directory(o.input))
      throw sim::CalibrationError(
          "--mocap applies to a recording of `hypercube record`, not to a "
          "vector set (whose truth is its own)");
    AlignedRun a;
    try {
      a = load_aligned_run(o.input, o.mocap);
    } catch (const sim::MocapAlignError& e) {
      throw sim::CalibrationFitError(std::string("alignment refused: ") + e.what());
    }
    if (!o.quiet) print_alignment(a, o.mocap.file);
    std::array<size_t, 2> no_pose{};
    sim::CalInput in = sim::calibration_input_from_mocap(a.rec.frames, a.mocap, a.align, a.leds,
                                                         sim::AlignOptions().max_gap_s, &no_pose);
    if (o.z_m) in.z_um = static_cast<int32_t>(std::llround(*o.z_m * 1e6));
    for (const auto& d : in.carriers)
      if (no_pose[static_cast<size_t>(d.carrier)] && !o.quiet)
        std::printf("  carrier %d: %zu frames without a mocap pose left out\n", d.carrier,
                    no_pose[static_cast<size_t>(d.carrier)]);
    return in;
  }
  if (std::filesystem::is_directory(o.input)) {
    if (o.z_m) {
      throw sim::CalibrationError(
          "--z-m applies to a recorded CSV; a vector set's Z is its "
          "manifest's firmware z_um");
    }
    const vec::VectorSet set(o.input);
    return sim::calibration_input_from_vector_set(set);
  }
  std::string text;
  try {
    text = sim::read_input_file(o.input, "recorded run");
  } catch (const sim::InputFileError& e) {
    throw sim::CalibrationError(std::string(e.what()) +
                                " (give a vector set folder or a recorded CSV, "
                                "docs/calibration.md)");
  }
  return sim::parse_recorded_csv(text, o.input, o.z_m);
}

int run_calibrate(const CalibrateOpts& o) {
  sim::CalInput in;
  try {
    in = read_input(o);
  } catch (const sim::CalibrationFitError& e) {
    std::fprintf(stderr, "hypercube calibrate: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hypercube calibrate: %s\n", e.what());
    return 2;
  }
  // Which carriers: the one asked for, or each with enough usable points.
  std::vector<const sim::CalData*> chosen;
  std::string counts;
  for (const auto& d : in.carriers) {
    counts += (counts.empty() ? "" : ", ") + std::string("carrier ") + std::to_string(d.carrier) +
              ": " + std::to_string(d.points.size()) + " usable";
    if (d.excluded) counts += " (" + std::to_string(d.excluded) + " flagged frames excluded)";
    if (o.carrier ? d.carrier == *o.carrier : d.points.size() >= sim::kMinCalibrationPoints) {
      chosen.push_back(&d);
    }
  }
  if (counts.empty()) counts = "no data rows";
  if (chosen.empty()) {
    if (o.carrier) {
      std::fprintf(stderr, "hypercube calibrate: %s: carrier %d has no usable points (%s)\n",
                   o.input.c_str(), *o.carrier, counts.c_str());
    } else {
      std::fprintf(stderr,
                   "hypercube calibrate: %s: no carrier has the %zu usable points a fit needs "
                   "(%s)\n",
                   o.input.c_str(), sim::kMinCalibrationPoints, counts.c_str());
    }
    return 1;
  }
  const bool tty = !o.quiet && ::isatty(2);
  sim::CalibrationFile file;
  file.z_um = in.z_um;
  nlohmann::json counts_json = nlohmann::json::array();
  for (const auto* d : chosen) {
    sim::FitOptions fo;
    fo.max_iterations = o.max_iterations;
    if (tty) {
      const int k = d->carrier;
      fo.progress = [k](int it, double j) {
        if (it % 10 == 0) {
          std::fprintf(stderr, "\r  carrier %d: IRLS iteration %d, mean error %s mm   ", k, it,
                       mm(j).c_str());
          std::fflush(stderr);
        }
      };
    }
    try {
      file.carriers.push_back(sim::calibrate_carrier(*d, in.z_um, o.holdout, o.block, fo));
    } catch (const sim::CalibrationFitError& e) {
      if (tty) std::fprintf(stderr, "\n");
      std::fprintf(stderr, "hypercube calibrate: %s: %s\n", o.input.c_str(), e.what());
      return 1;
    } catch (const std::exception& e) {
      if (tty) std::fprintf(stderr, "\n");
      std::fprintf(stderr, "hypercube calibrate: %s\n", e.what());
      return 2;
    }
    if (tty) std::fprintf(stderr, "\r%60s\r", "");
    counts_json.push_back(
        {{"carrier", d->carrier}, {"points", d->points.size()}, {"excluded_frames", d->excluded}});
  }
  file.source = {{"input", o.input},
                 {"kind", in.kind},
                 {"rows", in.rows},
                 {"carriers", counts_json},
                 {"holdout_fraction", o.holdout},
                 {"block_points", o.block},
                 {"tool", std::string("hypercube ") + HC_VERSION}};
  const nlohmann::json j = sim::calibration_to_json(file);
  try {
    // What is written must be what load_calibration_file accepts.
    sim::calibration_from_json(j, o.out);
    plot::write_file_atomic(o.out, j.dump(2) + "\n");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hypercube calibrate: %s\n", e.what());
    return 2;
  }
  if (!o.quiet) {
    for (const auto& c : file.carriers) {
      std::printf("carrier %d: IRLS %d iterations%s, Z = %d um, %zu flagged frames excluded\n",
                  c.carrier, c.iterations, c.converged ? "" : " (not converged)", file.z_um,
                  c.excluded);
      std::printf("  %-18s %7s %9s %9s %9s %9s %9s\n", "(mm)", "points", "mean", "sigma_x",
                  "sigma_y", "rms", "max");
      print_row("least sq. train", c.ls_train);
      print_row("fit train", c.train);
      print_row("least sq. held-out", c.ls_held_out);
      print_row("fit held-out", c.held_out);
      // The calibration in use: the frames' own positions when the input has them (a set's
      // firmware calibration, a recording's board), else the firmware's geometric default.
      for (const auto* d : chosen) {
        if (d->carrier != c.carrier) continue;
        const sim::CalSplit sp = sim::holdout_split(d->points.size(), o.holdout, o.block);
        bool known = !sp.held_out.empty();
        std::vector<double> ex, ey;
        for (size_t i : sp.held_out) {
          const auto& p = d->points[i];
          known = known && std::isfinite(p.use_x_m);
          ex.push_back(p.use_x_m - p.x_m);
          ey.push_back(p.use_y_m - p.y_m);
        }
        const sim::ErrorStats use =
            known ? sim::error_stats_of(ex, ey)
                  : sim::error_stats(sim::geometric_calibration(20.0), d->points, sp.held_out);
        print_row(known ? "in use held-out" : "geometric held-out", use);
        const std::string which = known ? "the calibration in use" : "the geometric calibration";
        if (std::isfinite(use.mean_m) && std::isfinite(c.held_out.mean_m)) {
          if (c.held_out.mean_m > use.mean_m)
            std::printf(
                "  the new fit is WORSE on the held-out data than %s (mean %s mm against "
                "%s mm): keep %s\n",
                which.c_str(), mm(c.held_out.mean_m).c_str(), mm(use.mean_m).c_str(),
                known ? "the one in use" : "the geometric one");
          else
            std::printf(
                "  the new fit is better on the held-out data than %s (mean %s mm against "
                "%s mm)\n",
                which.c_str(), mm(c.held_out.mean_m).c_str(), mm(use.mean_m).c_str());
        }
      }
    }
    std::printf("wrote %s\n", o.out.c_str());
  }
  return 0;
}

const CommandRegistrar reg(55, [](CLI::App& app) {
  auto o = std::make_shared<CalibrateOpts>();
  CLI::App* c = app.add_subcommand(
      "calibrate",
      "Fit Eq. 1's coefficients to ground truth (mean Euclidean error) and write a calibration "
      "file");
  c->add_option("input", o->input,
                "vector set folder (frames.csv + truth.csv) or recorded CSV (s_phi, s_psi, x_m, "
                "y_m; docs/calibration.md)")
      ->required();
  c->add_option("-o,--out", o->out, "calibration file to write (JSON)")->required();
  c->add_option("--carrier", o->carrier,
                "fit only this carrier (default: each with at least 10 usable points)")
      ->check(IntegerIn(0, 1));
  c->add_option("--holdout", o->holdout, "fraction of the points held out for testing, in [0, 1)")
      ->check(NumberIn(0.0, 0.95))
      ->capture_default_str();
  c->add_option("--block", o->block, "held-out block length (consecutive points)")
      ->check(CountIn(1, 100000000))
      ->capture_default_str();
  c->add_option("--z-m", o->z_m,
                "recorded CSV: LED height above the sensor (m), for rows without z_m and as the "
                "file's Z")
      ->check(NumberAbove(0, 2000));
  c->add_option("--max-iterations", o->max_iterations, "IRLS iteration limit")
      ->check(IntegerIn(0, 1000000))
      ->capture_default_str();
  c->add_flag("-q,--quiet", o->quiet, "no progress and no summary");
  add_mocap_options(c, o->mocap);
  return std::make_pair(c, Runner([o] { return run_calibrate(*o); }));
});

}  // namespace

}  // namespace hc::tools
