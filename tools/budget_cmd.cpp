// `hypercube budget SCENARIO.toml`: the accuracy budget of a scenario (sim/budget.hpp): each
// error source's sigma alone, their root-sum-square and the full simulation; a table on stdout
// and, with --json, the same as JSON (docs/accuracy.md).
#include <unistd.h>

#include <cstdio>
#include <memory>

#include "plot/plot.hpp"
#include "sim/budget.hpp"
#include "sim/scenario.hpp"
#include "tools/command.hpp"
#include "tools/numeric_options.hpp"

namespace hc::tools {

namespace {

struct BudgetOpts {
  std::string scenario;
  sim::BudgetOptions budget;
  std::string json;
  bool quiet = false;
};

int run_budget(const BudgetOpts& o) {
  sim::Progress progress;
  if (!o.quiet) {
    progress = [](uint64_t done, uint64_t all) {
      std::fprintf(stderr, "\r  budget: run %llu/%llu", static_cast<unsigned long long>(done),
                   static_cast<unsigned long long>(all));
      if (done == all) std::fprintf(stderr, "\n");
      std::fflush(stderr);
    };
  }
  sim::BudgetReport r;
  try {
    r = sim::error_budget(o.scenario, o.budget, progress);
  } catch (const sim::ScenarioError& e) {
    std::fprintf(stderr, "hypercube budget: %s\n", e.what());
    return 2;
  }
  std::printf("%s, carrier %d, Z = %.3f m, calibration: %s\n", r.scenario.c_str(), r.carrier, r.z_m,
              r.calibration.c_str());
  std::printf("  %-22s %9s %9s %7s  %s\n", "source", "sigmaX mm", "sigmaY mm", "frames",
              "how it was isolated");
  for (const auto& t : r.terms) {
    std::printf("  %-22s %9.3f %9.3f %7zu  %s\n", t.source.c_str(), t.sigma_x_m * 1e3,
                t.sigma_y_m * 1e3, t.frames, t.method.c_str());
  }
  if (!o.json.empty()) plot::write_file_atomic(o.json, sim::budget_json(r).dump(2) + "\n");
  return 0;
}

const CommandRegistrar reg(60, [](CLI::App& app) {
  auto o = std::make_shared<BudgetOpts>();
  CLI::App* c = app.add_subcommand(
      "budget",
      "Accuracy budget of a scenario: each error source's sigma alone, their RSS and "
      "the full simulation");
  c->add_option("scenario", o->scenario, "Scenario file (TOML)")
      ->required()
      ->check(CLI::ExistingFile);
  c->add_option("--carrier", o->budget.carrier, "Carrier whose position is budgeted")
      ->capture_default_str()
      ->check(IntegerIn(0, 1));
  c->add_option("--height-error-m", o->budget.height_error_m,
                "Error of the a-priori height Z for the height term (m)")
      ->capture_default_str()
      ->check(NumberIn(-1.0, 1.0));
  c->add_option("--set", o->budget.overrides,
                "Override a scenario key: --set chain.adc.noise_lsb=1");
  c->add_option("--json", o->json, "Write the budget as JSON");
  c->add_flag("--quiet", o->quiet, "No progress on stderr");
  return std::make_pair(c, Runner([o] { return run_budget(*o); }));
});

}  // namespace

}  // namespace hc::tools
