// The `verify` command line, shared by `hypercube verify` and hc_verify (the program that links
// only the chain, the vector-set code and the firmware core: the cross build, docs/vectors.md).
// Inline here so that only the two programs' mains parse CLI11.
#ifndef HC_TOOLS_VERIFY_OPTIONS_HPP
#define HC_TOOLS_VERIFY_OPTIONS_HPP

#include <CLI/CLI.hpp>

#include "tools/vectors_cmd.hpp"

namespace hc::tools {

// The sets, --junit, --json, --quiet (clears o.progress) and --jobs, on `cmd`.
inline void add_verify_options(CLI::App& cmd, VerifyOptions& o) {
  cmd.add_option("sets", o.dirs, "Vector set folders")->required();
  cmd.add_option("--junit", o.junit, "Write a JUnit XML report");
  cmd.add_option("--json", o.json, "Write a JSON summary");
  cmd.add_flag_callback(
      "--quiet", [&o] { o.progress = false; }, "No progress on stderr");
  cmd.add_option("-j,--jobs", o.jobs, "Sets verified in parallel")->capture_default_str();
}

}  // namespace hc::tools

#endif  // HC_TOOLS_VERIFY_OPTIONS_HPP
