// The `gen` and `verify` command lines, shared by `hypercube gen|verify` and by hc_gen and
// hc_verify (the programs that link only the chain, the vector-set code and the firmware core: the
// cross build, docs/vectors.md, "Portability"). Inline here so that only the programs' mains parse
// CLI11.
#ifndef HC_TOOLS_VECTORS_OPTIONS_HPP
#define HC_TOOLS_VECTORS_OPTIONS_HPP

#include <CLI/CLI.hpp>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <string>

#include "tools/numeric_options.hpp"
#include "tools/vectors_cmd.hpp"

namespace hc::tools {

// The scenarios, --out, --seed, --duration, --set, --overwrite, --note, --quiet (clears
// o.progress) and --jobs, on `cmd`.
inline void add_gen_options(CLI::App& cmd, GenOptions& o) {
  cmd.add_option("scenarios", o.scenarios, "Scenario files (TOML)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd.add_option("-o,--out", o.out,
                 "The set's folder (one scenario), or the parent folder of one set per scenario")
      ->required();
  cmd.add_option_function<uint64_t>(
         "--seed", [&o](const uint64_t& v) { o.seed = v; }, "Override scenario.seed")
      ->check(CountIn(0, INT64_MAX));
  cmd.add_option_function<double>(
         "--duration", [&o](const double& v) { o.duration_s = v; },
         "Override scenario.duration_s (s)")
      ->check(NumberIn(0.01, 600.0));
  cmd.add_option("--set", o.overrides, "Override any scenario key: --set chain.lockin.lpf_hz=80");
  cmd.add_flag("--overwrite", o.overwrite, "Replace an existing set");
  cmd.add_option("--note", o.note,
                 "Why the set is (re)generated; recorded in the manifest (required with "
                 "--overwrite of a committed set by convention)");
  cmd.add_flag_callback(
      "--quiet", [&o] { o.progress = false; }, "No progress on stderr");
  cmd.add_option("-j,--jobs", o.jobs, "Scenarios generated in parallel")
      ->check(CountIn(1, 64))
      ->capture_default_str();
}

// The sets, --junit, --json, --quiet (clears o.progress) and --jobs, on `cmd`.
inline void add_verify_options(CLI::App& cmd, VerifyOptions& o) {
  cmd.add_option("sets", o.dirs, "Vector set folders")->required();
  cmd.add_option("--junit", o.junit, "Write a JUnit XML report");
  cmd.add_option("--json", o.json, "Write a JSON summary");
  cmd.add_flag_callback(
      "--quiet", [&o] { o.progress = false; }, "No progress on stderr");
  cmd.add_option("-j,--jobs", o.jobs, "Sets verified in parallel")
      ->check(CountIn(1, 64))
      ->capture_default_str();
}

// main() of hc_gen and hc_verify: parse with `add`, then `run`. Bad input (a bad option or value,
// an exception) is exit 2, as in `hypercube gen|verify`; --help is 0.
template <typename Options>
int vectors_main(int argc, char** argv, const char* name, const char* description,
                 void (*add)(CLI::App&, Options&), int (*run)(const Options&)) {
  CLI::App app{std::string(name) + ": " + description};
  Options o;
  add(app, o);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  try {
    return run(o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", name, e.what());
    return 2;
  }
}

}  // namespace hc::tools

#endif  // HC_TOOLS_VECTORS_OPTIONS_HPP
