#include "hil/report/text.hpp"

#include <algorithm>
#include <cstdarg>
#include <cstdio>
#include <ctime>

#include "sim/xml_text.hpp"

namespace hc::hil::report {

// A set that did not finish never reads as a pass: still running, or the process was killed
// while it ran (an interrupted set has its link failure as its verdict).
const char* set_verdict_str(const SetResult& r) {
  return !r.complete && r.verdict == Verdict::Pass ? "incomplete" : verdict_name(r.verdict);
}

std::string fmt(const char* f, ...) {
  char buf[512];
  va_list ap;
  va_start(ap, f);
  std::vsnprintf(buf, sizeof buf, f, ap);
  va_end(ap);
  return buf;
}

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::string h(const std::string& s) {
  return sim::xml_escape(s, true);
}

const char* status_str(Status s) {
  return s == Status::Pass ? "pass" : s == Status::Fail ? "fail" : "skipped";
}

namespace {

std::string lost_reasons_text(const SetResult& r) {
  std::string s;
  for (const auto& [reason, n] : lost_by_reason(r)) {
    if (!s.empty()) s += ", ";
    s += reason + " " + std::to_string(n);
  }
  return s;
}

Check bit_exact_check(const SetResult& r) {
  Check c{"bit_exact", Status::Pass, "", ""};
  if (r.frames_mismatched > 0 || !r.divergences.empty()) {
    c.status = Status::Fail;
    c.message = fmt("%u of %u frames differ from the golden frames", r.frames_mismatched,
                    r.frames_compared);
    if (!r.divergences.empty()) c.message += "; first: " + divergence_text(r.divergences.front());
    for (const auto& d : r.divergences) c.details += divergence_text(d) + "\n";
  } else if (r.frames_compared == 0) {
    c.status = Status::Skip;
    c.message = "no frame received to compare (see the link check)";
  } else {
    c.message = fmt("%u of %u frames bit-exact", r.frames_exact, r.frames_compared);
  }
  return c;
}

std::vector<Check> timing_checks(const SetResult& r) {
  const auto& t = r.timing;
  std::vector<Check> out;
  Check p{"timing.period", Status::Pass, "", ""};
  if (!t.period_checked) {
    p.status = Status::Skip;
    p.message = std::string("frame period not checked in ") + hil_mode_name(r.mode) +
                " mode (frames come as fast as the link allows)";
  } else {
    p.message = fmt(
        "mean period %.3f us (%+.4f %% off 10 ms, tolerance %.3f %%), std %.3f us, min %.3f us, "
        "max %.3f us over %zu periods of the board's timestamps (%zu with an underrun between "
        "left out); host arrival jitter std %.1f us, max %.1f us",
        t.period_mean_us, t.period_error_pct, t.period_tolerance_pct, t.period_std_us,
        t.period_min_us, t.period_max_us, t.periods, t.periods_excluded, t.host_jitter_std_us,
        t.host_jitter_max_us);
    if (!t.period_ok) {
      p.status = Status::Fail;
      p.message =
          (t.periods == 0 ? std::string("board clock: no consecutive frame pair to measure; ")
                          : std::string("board clock: period off 10 ms: ")) +
          p.message;
    }
  }
  out.push_back(p);

  Check c{"timing.cycles", Status::Pass, "", ""};
  c.message = fmt("max %u cycles per frame (mean %.1f), budget %u", t.cycles_max, t.cycles_mean,
                  t.cycles_budget);
  if (!t.cycles_ok) {
    c.status = Status::Fail;
    c.message = "processing over the budget: " + c.message;
  } else if (r.link.frames_received == 0 && t.cycles_max == 0) {
    c.status = Status::Skip;
    c.message = "no frame received";
  } else if (!t.cycles_judged) {
    // Real time, analog, or two blocks in flight: the cycles include the interrupts that hit
    // each frame's processing, so the harness reports them without judging them.
    c.status = Status::Skip;
    c.message = "not judged in this run (they include interrupts; see the notes): " + c.message;
  }
  out.push_back(c);

  Check u{"timing.underruns", Status::Pass, "", ""};
  u.message =
      fmt("%u frames flagged FIFO underrun, board counter %u", t.underruns, t.underrun_counter);
  if (!t.underrun_ok) {
    u.status = Status::Fail;
    u.message =
        "host starvation: the host did not keep the board's FIFO fed (the board's clock is "
        "judged apart, timing.period): " +
        u.message;
  } else if (r.mode != HilMode::Realtime) {
    u.status = Status::Skip;
    u.message = std::string("no real-time FIFO in ") + hil_mode_name(r.mode) + " mode";
  }
  out.push_back(u);
  return out;
}

Check accuracy_check(const SetResult& r) {
  const auto& a = r.accuracy;
  Check c{"accuracy", Status::Pass, "", ""};
  const std::string figures = fmt(
      "carrier %d, %zu frames: p95 %.3f mm, sigma X %.3f mm, sigma Y %.3f mm, bias %.3f / %.3f mm, "
      "max %.3f mm",
      a.carrier, a.frames_used, a.p95_mm, a.sigma_x_mm, a.sigma_y_mm, a.bias_x_mm, a.bias_y_mm,
      a.max_mm);
  if (!a.ok) {
    c.status = Status::Fail;
    c.message = a.budget_mm ? fmt("p95 position error %.3f mm over the budget %.3f mm (", a.p95_mm,
                                  *a.budget_mm) +
                                  figures + ")"
                            : "accuracy failed: " + figures;
  } else if (!a.available) {
    c.status = Status::Skip;
    c.message = "no accuracy: the set has no ground truth or the carrier had no valid frame";
  } else if (!a.budget_mm) {
    c.status = Status::Skip;
    c.message = "the set states no accuracy budget; " + figures;
  } else {
    c.message = fmt("p95 %.3f mm within the budget %.3f mm; ", a.p95_mm, *a.budget_mm) + figures;
  }
  return c;
}

Check link_check(const SetResult& r) {
  const auto& l = r.link;
  Check c{"link", Status::Pass, "", ""};
  const std::string counts =
      fmt("%u blocks sent, %u frames received, %u lost (%u accounted for by the link counters)",
          l.blocks_sent, l.frames_received, l.frames_lost, l.frames_lost_accounted);
  const std::string reasons = lost_reasons_text(r);
  const bool failed = !l.ok || r.verdict == Verdict::Link || l.disconnected;
  if (failed) {
    c.status = Status::Fail;
    std::string why = l.failure;
    if (why.empty() && l.disconnected) why = "the link was disconnected";
    if (why.empty() && l.frames_lost > l.frames_lost_accounted)
      why = fmt("%u lost frames the link counters do not explain",
                l.frames_lost - l.frames_lost_accounted);
    if (why.empty() && l.frames_lost > 0 && !l.fault_injection)
      why = fmt("%u frames lost without fault injection", l.frames_lost);
    if (why.empty() && l.frames_damaged_past_crc > 0 && !l.fault_injection)
      why = fmt("%u FRAMEs damaged past the CRC-16 without fault injection",
                l.frames_damaged_past_crc);
    if (why.empty()) why = "link fault";
    c.message = why + "; " + counts;
  } else {
    c.message = counts;
  }
  if (!reasons.empty()) c.message += "; lost: " + reasons;
  if (l.frames_damaged_past_crc > 0)
    c.message +=
        fmt("; %u FRAMEs damaged past the CRC-16 (the re-run of the block gave the golden "
            "frame)",
            l.frames_damaged_past_crc);
  if (l.fault_injection)
    c.message += fmt("; %llu faults injected", static_cast<unsigned long long>(l.faults_injected));
  return c;
}

Check analog_check(const SetResult& r) {
  const auto& a = r.analog;
  Check c{"analog", Status::Pass, "", ""};
  if (r.mode != HilMode::Analog && !a.ran) {
    c.status = Status::Skip;
    c.message = std::string("analog mode only (this run: ") + hil_mode_name(r.mode) + ")";
    return c;
  }
  c.message = fmt(
      "%llu conversions: %llu equal simavr's transfer of the injected mV, %llu the device model "
      "(max diff %d LSB); %llu of %llu frames equal the golden core on the traced codes",
      static_cast<unsigned long long>(a.conversions),
      static_cast<unsigned long long>(a.codes_equal_simavr_model),
      static_cast<unsigned long long>(a.codes_equal_device_model), a.max_abs_diff_device_lsb,
      static_cast<unsigned long long>(a.frames_exact_vs_traced_codes),
      static_cast<unsigned long long>(a.frames_compared));
  if (!a.ran) {
    c.status = Status::Fail;
    c.message = "analog run did not run" + (a.note.empty() ? std::string() : ": " + a.note);
  } else if (a.codes_equal_simavr_model != a.conversions ||
             a.frames_exact_vs_traced_codes != a.frames_compared) {
    c.status = Status::Fail;
  }
  if (a.ran && !a.note.empty()) c.message += "; " + a.note;
  return c;
}

}  // namespace

std::vector<Check> checks(const SetResult& r) {
  std::vector<Check> out;
  out.push_back(bit_exact_check(r));
  for (auto& c : timing_checks(r)) out.push_back(c);
  out.push_back(accuracy_check(r));
  out.push_back(link_check(r));
  out.push_back(analog_check(r));
  Check done{"complete", Status::Pass, "the set's run finished", ""};
  if (!r.complete) {
    done.status = Status::Fail;
    done.message =
        fmt("the set's run did not finish (interrupted or still running after %zu blocks)",
            r.records.size());
  }
  out.push_back(done);
  // A failing verdict always shows as a failure, even if no check above names it.
  const bool any_failed =
      std::any_of(out.begin(), out.end(), [](const Check& c) { return c.status == Status::Fail; });
  if (r.verdict != Verdict::Pass && !any_failed) {
    out.push_back({"verdict", Status::Fail,
                   std::string("verdict ") + verdict_name(r.verdict) +
                       " but no check names the failure (see the notes)",
                   ""});
  }
  return out;
}

namespace {

struct Cells {
  std::string set, mode, verdict, bit_exact, period, jitter, cycles, sigma, p95, lost;
};

Cells cells(const SetResult& r) {
  Cells c;
  c.set = r.name;
  c.mode = hil_mode_name(r.mode);
  c.verdict = std::string(set_verdict_str(r)) + (r.complete ? "" : "*");
  c.bit_exact = fmt("%u/%u", r.frames_exact, r.frames_compared);
  const auto& t = r.timing;
  if (t.period_checked && t.periods > 0) {
    c.period = fmt("%.2f us (%+.3f %%)", t.period_mean_us, t.period_error_pct);
    c.jitter = fmt("%.2f / %.0f us", t.period_std_us, t.host_jitter_std_us);
  } else if (t.period_checked) {
    c.period = "no periods";
    c.jitter = "-";
  } else {
    c.period = t.frames_per_wall_s > 0 ? fmt("- (%.0f frames/s)", t.frames_per_wall_s) : "-";
    c.jitter = "-";
  }
  c.cycles = fmt("%u/%u", t.cycles_max, t.cycles_budget) + (t.cycles_judged ? "" : " (not judged)");
  const auto& a = r.accuracy;
  if (a.available) {
    c.sigma = fmt("%.3f/%.3f", a.sigma_x_mm, a.sigma_y_mm);
    if (a.paper_sigma_x_mm || a.paper_sigma_y_mm) {
      c.sigma += " (paper " +
                 (a.paper_sigma_x_mm ? fmt("%.3f", *a.paper_sigma_x_mm) : std::string("-")) + "/" +
                 (a.paper_sigma_y_mm ? fmt("%.3f", *a.paper_sigma_y_mm) : std::string("-")) + ")";
    }
    c.p95 = fmt("%.3f", a.p95_mm) + "/" + (a.budget_mm ? fmt("%.3f", *a.budget_mm) : "-");
  } else {
    c.sigma = "-";
    c.p95 = "-";
  }
  c.lost = fmt("%u (%u)", r.link.frames_lost, r.link.frames_lost_accounted);
  return c;
}

}  // namespace

const std::vector<std::string>& summary_heads() {
  static const std::vector<std::string> heads = {"set",
                                                 "mode",
                                                 "verdict",
                                                 "bit-exact",
                                                 "period (error)",
                                                 "jitter board/host",
                                                 "cycles max/budget",
                                                 "sigma X/Y mm",
                                                 "p95/budget mm",
                                                 "lost (accounted)"};
  return heads;
}

std::vector<std::string> summary_row(const SetResult& r) {
  const Cells c = cells(r);
  return {c.set,    c.mode,   c.verdict, c.bit_exact, c.period,
          c.jitter, c.cycles, c.sigma,   c.p95,       c.lost};
}

std::string divergence_text(const Divergence& d) {
  return "frame " + std::to_string(d.frame) + " field " + d.field + " expected " +
         std::to_string(d.expected) + " got " + std::to_string(d.got);
}

std::map<std::string, size_t> lost_by_reason(const SetResult& r) {
  std::map<std::string, size_t> m;
  for (const auto& rec : r.records)
    if (!rec.received) ++m[rec.lost_reason.empty() ? "unknown" : rec.lost_reason];
  return m;
}

Verdict worst_verdict(const std::vector<SetResult>& sets) {
  std::vector<Verdict> v;
  for (const auto& s : sets)
    v.push_back(!s.complete && s.verdict == Verdict::Pass ? Verdict::Link : s.verdict);
  return static_cast<Verdict>(exit_code(v));
}

std::string set_folder_name(const SetResult& r) {
  std::string n = r.name.empty() ? std::string("set") : r.name;
  n += std::string("_") + hil_mode_name(r.mode);
  for (char& ch : n) {
    const bool ok = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') ||
                    (ch >= '0' && ch <= '9') || ch == '.' || ch == '_' || ch == '-';
    if (!ok) ch = '_';
  }
  if (n[0] == '.') n[0] = '_';
  return n;
}

}  // namespace hc::hil::report
