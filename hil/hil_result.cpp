#include "hil/hil_result.hpp"

#include <algorithm>

namespace hc::hil {

const char* hil_mode_name(HilMode m) {
  switch (m) {
    case HilMode::Lockstep:
      return "lockstep";
    case HilMode::Realtime:
      return "realtime";
    case HilMode::Analog:
      return "analog";
  }
  return "?";
}

const char* verdict_name(Verdict v) {
  switch (v) {
    case Verdict::Pass:
      return "pass";
    case Verdict::Mismatch:
      return "mismatch";
    case Verdict::Timing:
      return "timing";
    case Verdict::Accuracy:
      return "accuracy";
    case Verdict::Link:
      return "link";
  }
  return "?";
}

int exit_code(const std::vector<Verdict>& verdicts) {
  // Severity: a failed link makes every other check untrustworthy, then a wrong bit, then the
  // clock, then the accuracy.
  static const Verdict order[] = {Verdict::Link, Verdict::Mismatch, Verdict::Timing,
                                  Verdict::Accuracy};
  for (Verdict v : order)
    if (std::find(verdicts.begin(), verdicts.end(), v) != verdicts.end())
      return static_cast<int>(v);
  return 0;
}

std::vector<std::string> timing_failures(const TimingResult& t) {
  std::vector<std::string> out;
  if (t.period_checked && !t.period_ok) out.push_back("board clock");
  if (!t.underrun_ok) out.push_back("host starvation");
  if (!t.cycles_ok) out.push_back("processing cycles");
  return out;
}

void add_divergences(SetResult& r, const std::vector<Divergence>& d) {
  for (const Divergence& x : d) {
    if (r.divergences.size() >= kMaxDivergences) return;
    r.divergences.push_back(x);
  }
}

}  // namespace hc::hil
