// `hypercube mocap-sim SET -o FILE`: a motion-capture export (the project's CSV, docs/mocap.md)
// simulated from a vector set's truth with a known clock offset, drift, noise and dropouts
// (sim::simulate_mocap_csv): the reference a recording of that set (`hypercube record --drive
// SET`) is aligned and calibrated against, with the answer known.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "plot/plot.hpp"
#include "sim/mocap.hpp"
#include "sim/vector_set.hpp"
#include "tools/command.hpp"
#include "tools/numeric_options.hpp"

namespace hc::tools {

namespace {

struct MocapSimOpts {
  std::string set, out;
  sim::MocapSimOptions sim;
  double drift_ppm = 0, noise_mm = 0.15;
  bool force = false;
};

int run_mocap_sim(MocapSimOpts o) {
  if (std::filesystem::exists(o.out) && !o.force)
    throw std::invalid_argument(o.out + ": exists (--force replaces it)");
  const vec::VectorSet set(o.set);
  const vec::Table tr = set.load("truth");
  std::vector<double> t, x, y, h;
  for (size_t i = 0; i < tr.rows(); ++i) {
    t.push_back(1e-6 * static_cast<double>(tr.at(i, tr.col("t_us"))));
    x.push_back(1e-6 * static_cast<double>(tr.at(i, tr.col("x_um"))));
    y.push_back(1e-6 * static_cast<double>(tr.at(i, tr.col("y_um"))));
    h.push_back(1e-6 * static_cast<double>(tr.at(i, tr.col("heading_urad"))));
  }
  o.sim.drift = 1e-6 * o.drift_ppm;
  o.sim.noise_m = 1e-3 * o.noise_mm;
  plot::write_file_atomic(o.out, sim::simulate_mocap_csv(t, x, y, h, o.sim));
  // A recording of the set (record --drive): frame n's centre is board time 0.01 n - 0.005
  // and set time t_us of frame n = 0.01 n + 0.005 (the 100 Hz grid), 10 ms apart.
  std::printf(
      "wrote %s: %s's truth at %g Hz of a clock %g s ahead and %+g ppm fast, %g mm "
      "noise, %g %% dropouts; a recording of the set aligns at %.6f s + its latency\n",
      o.out.c_str(), o.set.c_str(), o.sim.rate_hz, o.sim.offset_s, o.drift_ppm, o.noise_mm,
      100 * o.sim.dropout_fraction, o.sim.offset_s + (1 + o.sim.drift) * 0.01);
  return 0;
}

const CommandRegistrar reg(57, [](CLI::App& app) {
  auto o = std::make_shared<MocapSimOpts>();
  CLI::App* c = app.add_subcommand(
      "mocap-sim", "a motion-capture export simulated from a vector set's truth (docs/mocap.md)");
  c->add_option("set", o->set, "vector set folder")->required()->check(CLI::ExistingDirectory);
  c->add_option("-o,--out", o->out, "the CSV to write")->required();
  c->add_option("--offset", o->sim.offset_s, "the mocap clock's reading at the set's time 0, s")
      ->check(NumberIn(-1e6, 1e6))
      ->capture_default_str();
  c->add_option("--drift-ppm", o->drift_ppm, "the mocap clock runs this much fast, ppm")
      ->check(NumberIn(-10000, 10000))
      ->capture_default_str();
  c->add_option("--noise-mm", o->noise_mm, "Gaussian noise on x, y, z, mm")
      ->check(NumberIn(0, 100))
      ->capture_default_str();
  c->add_option("--rate", o->sim.rate_hz, "sample rate, Hz")
      ->check(NumberAbove(0, 10000))
      ->capture_default_str();
  c->add_option("--dropouts", o->sim.dropout_fraction, "fraction of samples dropped, in runs of 5")
      ->check(NumberIn(0, 0.49))
      ->capture_default_str();
  c->add_option("--pad", o->sim.pad_s, "static seconds before and after the set")
      ->check(NumberIn(0, 1000))
      ->capture_default_str();
  c->add_option("--seed", o->sim.seed, "noise and dropout seed")->check(CountIn(0, UINT64_MAX));
  c->add_flag("--force", o->force, "replace an existing file");
  return std::make_pair(c, Runner([o] { return run_mocap_sim(*o); }));
});

}  // namespace

}  // namespace hc::tools
