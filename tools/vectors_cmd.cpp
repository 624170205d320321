// `hypercube gen` and `hypercube verify`.
#include "tools/vectors_cmd.hpp"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <map>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "plot/plot.hpp"
#include "sim/generate.hpp"
#include "sim/scenario.hpp"
#include "sim/vector_set.hpp"

namespace hc::tools {

namespace {

namespace fs = std::filesystem;

std::mutex g_io;

// Ctrl-C or SIGTERM during gen: the running generations stop at their next progress report and
// their writers remove the temporary folders (nothing half-written is left). A second signal
// ends the process at once.
std::atomic<int> g_gen_stop{0};  // lock-free: safe in a handler, seen by every thread
extern "C" void on_gen_signal(int sig) {
  if (g_gen_stop) {
    std::signal(sig, SIG_DFL);
    std::raise(sig);
  }
  g_gen_stop = sig;
}

struct GenInterrupted : std::runtime_error {
  GenInterrupted() : std::runtime_error("interrupted") {}
};

// The output folder's identity for collision checks: absolute and normalised.
std::string folder_key(const std::string& dir) {
  std::error_code ec;
  fs::path p = fs::weakly_canonical(fs::absolute(dir), ec);
  if (ec) p = fs::absolute(dir).lexically_normal();
  std::string s = p.string();
  while (s.size() > 1 && s.back() == '/') s.pop_back();
  return s;
}

sim::Progress progress_for(const std::string& name, bool show) {
  return [name, show](uint64_t done, uint64_t all) {
    if (g_gen_stop) throw GenInterrupted();
    if (!show) return;
    std::lock_guard<std::mutex> l(g_io);
    std::fprintf(stderr, "\r  %-28s %6llu/%llu frames", name.c_str(),
                 static_cast<unsigned long long>(done), static_cast<unsigned long long>(all));
    if (done == all) std::fprintf(stderr, "\n");
    std::fflush(stderr);
  };
}

// Runs job(i) for i in [0, n) on up to `threads` threads.
template <typename F>
void parallel_for(size_t n, unsigned threads, F job) {
  std::atomic<size_t> next{0};
  std::vector<std::thread> pool;
  const unsigned t = std::max(1u, std::min<unsigned>(threads, static_cast<unsigned>(n)));
  for (unsigned k = 0; k < t; ++k) {
    pool.emplace_back([&] {
      for (size_t i; (i = next++) < n;) job(i);
    });
  }
  for (auto& th : pool) th.join();
}

}  // namespace

int run_gen(const GenOptions& o) {
  const bool tty = o.progress && ::isatty(2);
  std::vector<std::string> overrides = o.overrides;
  if (o.seed) overrides.push_back("scenario.seed=" + std::to_string(*o.seed));
  if (o.duration_s) overrides.push_back("scenario.duration_s=" + std::to_string(*o.duration_s));
  // Parse every scenario first: a bad file fails the whole command before anything is written.
  std::vector<sim::Scenario> scenarios;
  for (const auto& path : o.scenarios) {
    try {
      scenarios.push_back(sim::load_scenario(path, overrides));
    } catch (const std::exception& e) {
      std::fprintf(stderr, "hypercube gen: %s\n", e.what());
      return 2;
    }
  }
  const bool one = scenarios.size() == 1;
  std::vector<std::string> dirs, errors(scenarios.size());
  for (const auto& s : scenarios) dirs.push_back(one ? o.out : o.out + "/" + s.name);
  // Two scenarios of one name would write one folder: refuse before anything is written.
  std::map<std::string, size_t> by_folder;
  for (size_t i = 0; i < dirs.size(); ++i) {
    const auto [it, fresh] = by_folder.emplace(folder_key(dirs[i]), i);
    if (!fresh) {
      std::fprintf(stderr,
                   "hypercube gen: %s and %s both write %s (scenario.name \"%s\"): give each "
                   "scenario its own name (--set scenario.name=... or edit the file)\n",
                   o.scenarios[it->second].c_str(), o.scenarios[i].c_str(), dirs[i].c_str(),
                   scenarios[i].name.c_str());
      return 2;
    }
  }
  if (!one) std::filesystem::create_directories(o.out);
  std::vector<sim::GenerateSummary> sums(scenarios.size());
  g_gen_stop = 0;
  auto* const old_int = std::signal(SIGINT, on_gen_signal);
  auto* const old_term = std::signal(SIGTERM, on_gen_signal);
  // One scenario per core: each run is sequential inside (the chain is a recursion).
  parallel_for(scenarios.size(), o.jobs, [&](size_t i) {
    try {
      if (g_gen_stop) throw GenInterrupted();
      sums[i] = sim::generate_vector_set(scenarios[i], dirs[i], o.overwrite,
                                         progress_for(scenarios[i].name, tty), o.note);
    } catch (const std::exception& e) {
      errors[i] = e.what();
    }
  });
  std::signal(SIGINT, old_int);
  std::signal(SIGTERM, old_term);
  if (g_gen_stop) {
    if (tty) std::fprintf(stderr, "\n");
    size_t written = 0;
    for (const auto& e : errors) written += e.empty() ? 1 : 0;
    std::fprintf(stderr,
                 "hypercube gen: interrupted (signal %d): %zu of %zu sets written whole, the "
                 "others not at all (their temporary folders removed)\n",
                 g_gen_stop.load(), written, scenarios.size());
    return 1;
  }
  int rc = 0;
  for (size_t i = 0; i < scenarios.size(); ++i) {
    if (!errors[i].empty()) {
      std::fprintf(stderr, "hypercube gen: %s: %s\n", scenarios[i].name.c_str(), errors[i].c_str());
      rc = 1;
      continue;
    }
    const auto& s = sums[i];
    std::printf(
        "%s: %llu frames, %llu conversions, PLL locked %.0f %% / %.0f %% of frames, "
        "%llu codes at full scale, %.2f MB -> %s\n",
        scenarios[i].name.c_str(), static_cast<unsigned long long>(s.frames),
        static_cast<unsigned long long>(s.conversions), 100 * s.locked_fraction[0],
        100 * s.locked_fraction[1], static_cast<unsigned long long>(s.saturated_codes),
        double(s.bytes) / 1e6, s.dir.c_str());
  }
  return rc;
}

int run_verify(const VerifyOptions& o) {
  const bool tty = o.progress && ::isatty(2);
  std::vector<sim::VerifyReport> reports(o.dirs.size());
  parallel_for(o.dirs.size(), o.jobs, [&](size_t i) {
    reports[i] = sim::verify_vector_set(o.dirs[i], progress_for(o.dirs[i], tty));
  });
  bool unreadable = false, mismatch = false;
  for (const auto& r : reports) {
    if (!r.error.empty()) {
      unreadable = true;
      std::printf("FAIL %s: %s\n", r.dir.c_str(), r.error.c_str());
      continue;
    }
    size_t passed = 0;
    for (const auto& c : r.checks) passed += c.passed ? 1 : 0;
    std::printf("%s %s (%s): %zu/%zu streams bit-exact, %.2f s\n", r.ok ? "PASS" : "FAIL",
                r.dir.c_str(), r.name.c_str(), passed, r.checks.size(), r.seconds);
    for (const auto& c : r.checks) {
      if (!c.passed) {
        mismatch = true;
        std::printf("  block %s, stream %s: %s\n", c.block.c_str(), c.stream.c_str(),
                    c.message.c_str());
      }
    }
    if (r.first_divergent_checkpoint >= 0) {
      std::printf("  first differing checkpoint: frame %lld, block %s\n",
                  static_cast<long long>(r.first_divergent_checkpoint),
                  r.first_divergent_block.c_str());
    }
  }
  try {
    if (!o.junit.empty()) plot::write_file_atomic(o.junit, sim::junit_xml(reports));
    if (!o.json.empty()) plot::write_file_atomic(o.json, sim::reports_json(reports).dump(2) + "\n");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hypercube verify: %s\n", e.what());
    return 2;
  }
  size_t ok = 0;
  for (const auto& r : reports) ok += r.ok ? 1 : 0;
  std::printf("verify: %zu passed, %zu failed\n", ok, reports.size() - ok);
  if (unreadable) return 2;
  return mismatch ? 1 : 0;
}

}  // namespace hc::tools
