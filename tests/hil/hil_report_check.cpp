// The HIL report (hil/report): the outputs of a `hypercube hil` run, from synthetic results of
// four kinds of set: one that passes, one whose frames differ from the golden frames, a real-time
// one whose period is off, and a fault-injection one that lost frames (all accounted for).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "hil/report/report.hpp"

namespace fs = std::filesystem;
using hc::hil::FrameRecord;
using hc::hil::HilMode;
using hc::hil::SetResult;
using hc::hil::Verdict;
using nlohmann::json;

namespace {

std::string read(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

fs::path fresh_dir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("hil_report_check_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

size_t count(const std::string& s, const std::string& what) {
  size_t n = 0;
  for (size_t p = s.find(what); p != std::string::npos; p = s.find(what, p + what.size())) ++n;
  return n;
}

// Fields of a CSV line (RFC 4180 quotes).
std::vector<std::string> csv_fields(const std::string& line) {
  std::vector<std::string> out(1);
  bool quoted = false;
  for (size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        out.back() += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        out.back() += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      out.emplace_back();
    } else {
      out.back() += c;
    }
  }
  return out;
}

// A received frame: board timestamps 10 ms apart (plus `dt_us`), host arrivals with jitter.
FrameRecord frame(uint32_t i, double dt_us = 0) {
  FrameRecord r;
  r.frame_index = i;
  r.received = true;
  r.exact = true;
  r.board.frame_index = i;
  r.board.timestamp_us = static_cast<uint32_t>(1000000 + std::llround(i * (10000.0 + dt_us)));
  r.board.cycles = 15000 + (i % 7) * 100;
  r.board.fifo_level = 60;
  r.board.mode = 3;
  r.board.heading_turns = 0x40000000u;
  r.board.carrier[0] = {0, 268435456, -268435456, 1234, -5678};
  r.board.carrier[1] = {0x01, 1, 2, 3, 4};
  r.host_arrival_s = 0.5 + i * 0.01 + ((i * 37) % 11) * 1e-5;
  return r;
}

void fill_accuracy(SetResult& s, double budget) {
  auto& a = s.accuracy;
  a.available = true;
  a.frames_used = 100;
  a.sigma_x_mm = 0.512;
  a.sigma_y_mm = 0.498;
  a.p95_mm = 1.234;
  a.max_mm = 1.9;
  a.budget_mm = budget;
  a.paper_sigma_x_mm = 0.5;
  a.paper_sigma_y_mm = 0.6;
  for (int i = 0; i < 100; ++i) {
    const double t = i * 0.01;
    a.t_s.push_back(t);
    a.x_ref_m.push_back(0.1 * std::cos(t * 6));
    a.y_ref_m.push_back(0.1 * std::sin(t * 6));
    a.x_m.push_back(a.x_ref_m.back() + ((i * 13) % 7 - 3) * 1e-4);
    a.y_m.push_back(a.y_ref_m.back() + ((i * 17) % 5 - 2) * 1e-4);
  }
}

SetResult passing() {
  SetResult s;
  s.name = "xy_table";
  s.dir = "vectors/sets/xy_table";
  s.mode = HilMode::Lockstep;
  s.port = "virtual board /dev/pts/5";
  s.board.firmware_version = "1.0.0";
  s.board.build_id = "abc1234";
  s.board.eeprom_status = "defaults: EEPROM blank (never saved)";
  for (uint32_t i = 0; i < 100; ++i) s.records.push_back(frame(i));
  s.frames_compared = s.frames_exact = 100;
  s.timing.cycles_max = 15600;
  s.timing.cycles_mean = 15300;
  s.timing.cycles_judged = true;  // lockstep, one block in flight
  s.timing.wall_s = 2.5;
  s.timing.frames_per_wall_s = 40;
  fill_accuracy(s, 2.0);
  s.link.blocks_sent = s.link.frames_received = 100;
  s.link.host.rx.ok = 104;
  s.link.host.retries = 1;
  s.link.board_status = hc::proto::StatusMsg{};
  s.link.board_status->frames_sent = 100;
  s.link.board_status->blocks_received = 100;
  s.link.board_status->max_cycles = 15600;
  s.complete = true;
  return s;
}

SetResult mismatching() {
  SetResult s = passing();
  s.name = "robot";
  s.dir = "vectors/sets/robot";
  s.accuracy = {};
  s.records[123 % 100].exact = false;
  s.records[50].exact = false;
  s.frames_exact = 98;
  s.frames_mismatched = 2;
  s.divergences = {{50, "c1_flags", 0, 1}, {23, "c0_x_um", 1234, 1240}};
  std::swap(s.divergences[0], s.divergences[1]);
  s.verdict = Verdict::Mismatch;
  return s;
}

SetResult realtime() {
  SetResult s = passing();
  s.name = "lighting_dark";
  s.mode = HilMode::Realtime;
  s.timing.cycles_judged = false;  // they include the interrupts in real time
  s.records.clear();
  for (uint32_t i = 0; i < 100; ++i) s.records.push_back(frame(i, 12.0));
  auto& t = s.timing;
  t.period_checked = true;
  t.periods = 99;
  t.period_mean_us = 10012.0;
  t.period_std_us = 0.8;
  t.period_min_us = 10010.0;
  t.period_max_us = 10014.0;
  t.period_error_pct = 0.12;
  t.host_jitter_std_us = 310.0;
  t.host_jitter_max_us = 1900.0;
  t.period_ok = false;
  t.wall_s = 1.0;
  s.accuracy.budget_mm.reset();
  s.verdict = Verdict::Timing;
  return s;
}

SetResult fault_injection() {
  SetResult s = passing();
  s.name = "edge_fov_exit";
  s.accuracy = {};
  const char* reasons[] = {"crc", "timeout", "block lost (board saw a gap)", "crc"};
  for (int k = 0; k < 4; ++k) {
    auto& r = s.records[static_cast<size_t>(10 + 20 * k)];
    r = FrameRecord{};
    r.frame_index = static_cast<uint32_t>(10 + 20 * k);
    r.lost_reason = reasons[k];
  }
  s.frames_compared = s.frames_exact = 96;
  s.link.frames_received = 96;
  s.link.frames_lost = 4;
  s.link.frames_lost_accounted = 4;
  s.link.fault_injection = true;
  s.link.faults_injected = 57;
  s.link.host.rx.crc = 2;
  s.link.timeouts = 1;
  return s;
}

std::vector<SetResult> four_sets() {
  return {passing(), mismatching(), realtime(), fault_injection()};
}

// A minimal XML well-formedness check: balanced tags, quoted attributes, only the five entities
// and character references, no raw '<' or '&' in text. Returns "" or the problem.
std::string xml_problem(const std::string& x) {
  std::vector<std::string> stack;
  size_t i = 0;
  auto entity_ok = [&](size_t p) {
    const size_t e = x.find(';', p);
    if (e == std::string::npos) return false;
    const std::string n = x.substr(p + 1, e - p - 1);
    return n == "amp" || n == "lt" || n == "gt" || n == "quot" || n == "apos" ||
           (n.size() > 1 && n[0] == '#');
  };
  while (i < x.size()) {
    if (x[i] == '&' && !entity_ok(i)) return "bad entity at " + std::to_string(i);
    if (x[i] != '<') {
      if (x[i] == '>') return "raw > outside a tag at " + std::to_string(i);
      ++i;
      continue;
    }
    if (x.compare(i, 2, "<?") == 0) {
      i = x.find("?>", i) + 2;
      continue;
    }
    size_t j = i + 1;
    bool quoted = false;
    char q = 0;
    for (; j < x.size(); ++j) {
      if (quoted) {
        if (x[j] == q)
          quoted = false;
        else if (x[j] == '<')
          return "raw < in an attribute at " + std::to_string(j);
        else if (x[j] == '&' && !entity_ok(j))
          return "bad entity in an attribute";
      } else if (x[j] == '"' || x[j] == '\'') {
        quoted = true;
        q = x[j];
      } else if (x[j] == '>') {
        break;
      } else if (x[j] == '<') {
        return "raw < inside a tag at " + std::to_string(j);
      }
    }
    if (j >= x.size()) return "unterminated tag";
    std::string tag = x.substr(i + 1, j - i - 1);
    const bool closing = tag[0] == '/';
    const bool empty = tag.back() == '/';
    std::string name = tag.substr(closing ? 1 : 0);
    name = name.substr(0, name.find_first_of(" \t\n/"));
    if (closing) {
      if (stack.empty() || stack.back() != name) return "unbalanced </" + name + ">";
      stack.pop_back();
    } else if (!empty) {
      stack.push_back(name);
    }
    i = j + 1;
  }
  return stack.empty() ? "" : "unclosed <" + stack.back() + ">";
}

bool have_gnuplot() {
  return std::system("command -v gnuplot >/dev/null 2>&1") == 0;
}

}  // namespace

TEST(HilReportTest, SetJsonHasEveryFigureButNoPerFrameArrays) {
  const json j = hc::hil::report::set_result_json(realtime());
  EXPECT_EQ(j["name"], "lighting_dark");
  EXPECT_EQ(j["mode"], "realtime");
  EXPECT_EQ(j["verdict"], "timing");
  EXPECT_EQ(j["verdict_code"], 3);
  EXPECT_EQ(j["complete"], true);
  EXPECT_EQ(j["bit_exact"]["frames_compared"], 100);
  EXPECT_EQ(j["bit_exact"]["frames_exact"], 100);
  EXPECT_TRUE(j["bit_exact"]["first_divergence"].is_null());
  EXPECT_EQ(j["timing"]["period_checked"], true);
  EXPECT_EQ(j["timing"]["periods"], 99);
  EXPECT_EQ(j["timing"]["period_mean_us"], 10012.0);
  EXPECT_EQ(j["timing"]["period_error_pct"], 0.12);
  EXPECT_EQ(j["timing"]["host_jitter_std_us"], 310.0);
  EXPECT_EQ(j["timing"]["cycles_max"], 15600);
  EXPECT_EQ(j["timing"]["cycles_budget"], 16000);
  EXPECT_EQ(j["timing"]["period_ok"], false);
  EXPECT_EQ(j["timing"]["failed"], json::array({"board clock"}));
  EXPECT_EQ(j["accuracy"]["sigma_x_mm"], 0.512);
  EXPECT_EQ(j["accuracy"]["paper_sigma_y_mm"], 0.6);
  EXPECT_TRUE(j["accuracy"]["budget_mm"].is_null());
  EXPECT_EQ(j["link"]["blocks_sent"], 100);
  EXPECT_EQ(j["link"]["host"]["rx"]["ok"], 104);
  EXPECT_EQ(j["link"]["host"]["retries"], 1);
  EXPECT_EQ(j["link"]["board_status"]["frames_sent"], 100);
  EXPECT_EQ(j["board"]["firmware_version"], "1.0.0");
  EXPECT_EQ(j["checks"]["timing.period"]["status"], "fail");
  EXPECT_EQ(j["checks"]["accuracy"]["status"], "skipped");
  EXPECT_EQ(j["blocks_recorded"], 100);
  // The per-frame arrays stay in the frame log and the plots.
  const std::string text = j.dump();
  EXPECT_EQ(text.find("\"records\""), std::string::npos);
  EXPECT_EQ(text.find("x_ref_m"), std::string::npos);
}

TEST(HilReportTest, SetJsonNamesDivergencesAndLostFramesByReason) {
  const json m = hc::hil::report::set_result_json(mismatching());
  EXPECT_EQ(m["bit_exact"]["frames_mismatched"], 2);
  EXPECT_EQ(m["bit_exact"]["first_divergence"]["frame"], 23);
  EXPECT_EQ(m["bit_exact"]["first_divergence"]["field"], "c0_x_um");
  EXPECT_EQ(m["bit_exact"]["first_divergence"]["expected"], 1234);
  EXPECT_EQ(m["bit_exact"]["first_divergence"]["got"], 1240);
  EXPECT_EQ(m["bit_exact"]["divergences"].size(), 2u);
  EXPECT_EQ(m["checks"]["bit_exact"]["status"], "fail");

  const json f = hc::hil::report::set_result_json(fault_injection());
  EXPECT_EQ(f["link"]["frames_lost"], 4);
  EXPECT_EQ(f["link"]["frames_lost_accounted"], 4);
  EXPECT_EQ(f["link"]["frames_lost_unaccounted"], 0);
  EXPECT_EQ(f["link"]["fault_injection"], true);
  EXPECT_EQ(f["link"]["faults_injected"], 57);
  EXPECT_EQ(f["link"]["timeouts"], 1);
  EXPECT_EQ(f["link"]["lost_by_reason"]["crc"], 2);
  EXPECT_EQ(f["link"]["lost_by_reason"]["timeout"], 1);
  EXPECT_EQ(f["link"]["lost_by_reason"]["block lost (board saw a gap)"], 1);
  EXPECT_EQ(f["checks"]["link"]["status"], "pass");
}

TEST(HilReportTest, SummaryIsTheWorstVerdictAndMarksAnUnfinishedSet) {
  auto sets = four_sets();
  sets.back().complete = false;
  const json run = {{"command", "hypercube hil --vboard fw.elf xy_table"}, {"host", "ci"}};
  const fs::path d = fresh_dir("summary");
  hc::hil::report::write_summary(d.string(), sets, run);
  const json j = json::parse(read(d / "summary.json"));
  EXPECT_EQ(j["format"], "hypercube-hil-summary");
  EXPECT_EQ(j["run"], run);
  EXPECT_EQ(j["sets"].size(), 4u);
  // The run has not said it finished: a progress record, no verdict or exit code yet.
  EXPECT_EQ(j["verdict"], "incomplete");
  EXPECT_TRUE(j["exit_code"].is_null());
  EXPECT_EQ(j["verdict_so_far"], "mismatch");  // mismatch is worse than timing
  EXPECT_EQ(j["complete"], false);
  EXPECT_EQ(j["sets"][3]["complete"], false);
  EXPECT_EQ(j["verdicts"]["pass"], 1);
  // Finished with every set complete: the worst set's verdict and exit code.
  sets.back().complete = true;
  json fin = run;
  fin["finished"] = "2026-01-01T00:00:00Z";
  const json k = hc::hil::report::run_summary_json(sets, fin);
  EXPECT_EQ(k["verdict"], "mismatch");
  EXPECT_EQ(k["exit_code"], 1);
  EXPECT_EQ(k["complete"], true);
  EXPECT_EQ(k["verdicts"]["pass"], 2);
  // Rewritten in place (as the harness does after every set): no temporary file left behind.
  hc::hil::report::write_summary(d.string(), sets, run);
  size_t files = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(d)) ++files;
  EXPECT_EQ(files, 1u);
  fs::remove_all(d);
}

TEST(HilReportTest, LinkFailureIsTheWorstVerdict) {
  auto sets = four_sets();
  sets[2].verdict = Verdict::Link;
  EXPECT_EQ(hc::hil::report::worst_verdict(sets), Verdict::Link);
  EXPECT_EQ(hc::hil::report::worst_verdict({}), Verdict::Pass);
  EXPECT_EQ(hc::hil::report::worst_verdict({passing(), realtime()}), Verdict::Timing);
}

TEST(HilReportTest, JunitHasOneCasePerSetAndCheckWithFailuresAndSkips) {
  const std::string x = hc::hil::report::junit_xml(four_sets());
  EXPECT_EQ(xml_problem(x), "");
  // 4 sets x 8 checks; failures: robot's bit_exact, lighting_dark's period; skipped: periods and
  // underruns in lockstep, accuracy without truth or budget, analog outside analog mode, cycles in
  // real time (not judged).
  EXPECT_EQ(count(x, "<testcase "), 32u);
  EXPECT_EQ(count(x, "<failure "), 2u);
  EXPECT_EQ(count(x, "<skipped "), 14u);
  EXPECT_NE(
      x.find("<testsuite name=\"hil\" tests=\"32\" failures=\"2\" errors=\"0\" skipped=\"14\""),
      std::string::npos);
  EXPECT_NE(x.find("name=\"hil.xy_table.lockstep.bit_exact\""), std::string::npos);
  EXPECT_NE(x.find("name=\"hil.lighting_dark.realtime.timing.period\""), std::string::npos);
  EXPECT_NE(x.find("first: frame 23 field c0_x_um expected 1234 got 1240"), std::string::npos);
  EXPECT_NE(x.find("mean period 10012.000 us (+0.1200 % off 10 ms"), std::string::npos);

  const fs::path d = fresh_dir("junit");
  const std::string path = (d / "hil.xml").string();
  hc::hil::report::write_junit(path, four_sets());
  EXPECT_EQ(read(path).size(), x.size());
  // Debian's Python XML parser, where it is installed, agrees (the structural check above runs
  // everywhere).
  if (fs::exists("/usr/bin/python3")) {
    const std::string cmd =
        "/usr/bin/python3 -c \"import sys, xml.dom.minidom as m; d = m.parse(sys.argv[1]); "
        "print(len(d.getElementsByTagName('testcase')), "
        "len(d.getElementsByTagName('failure')), "
        "len(d.getElementsByTagName('skipped')))\" '" +
        path + "'";
    FILE* p = ::popen(cmd.c_str(), "r");
    ASSERT_NE(p, nullptr);
    char buf[128] = {};
    const size_t n = std::fread(buf, 1, sizeof buf - 1, p);
    EXPECT_EQ(::pclose(p), 0);
    EXPECT_EQ(std::string(buf, n), "32 2 14\n");
  }
  fs::remove_all(d);
}

TEST(HilReportTest, JunitEscapesMarkupInNamesAndMessages) {
  SetResult s = mismatching();
  s.name = "a<b>&\"c'";
  s.divergences[0].field = "c0_<x>&";
  s.link.ok = false;
  s.link.failure = "board said \"<NAK>\" & left\n(port closed)\x01";
  const std::string x = hc::hil::report::junit_xml({s});
  EXPECT_EQ(xml_problem(x), "");
  EXPECT_NE(x.find("hil.a&lt;b&gt;&amp;&quot;c&apos;.lockstep.link"), std::string::npos);
  EXPECT_NE(x.find("board said &quot;&lt;NAK&gt;&quot; &amp; left&#10;(port closed)?"),
            std::string::npos);
  EXPECT_EQ(count(x, "<failure "), 2u);  // bit_exact and link
}

TEST(HilReportTest, CyclesOverTheBudgetThatTheHarnessDidNotJudgeAreSkippedNotPassed) {
  SetResult s = realtime();
  s.timing.cycles_max = 18231;  // cycles_ok stays true: the harness did not judge them
  s.timing.cycles_judged = false;
  std::string x = hc::hil::report::junit_xml({s});
  EXPECT_NE(x.find("<skipped message=\"not judged in this run (they include interrupts; see the "
                   "notes): max 18231 cycles"),
            std::string::npos);
  std::ostringstream o;
  hc::hil::report::print_summary(o, {s});
  EXPECT_NE(o.str().find("18231/16000 (not judged)"), std::string::npos);
  s.timing.cycles_ok = false;
  x = hc::hil::report::junit_xml({s});
  EXPECT_NE(x.find("message=\"processing over the budget: max 18231 cycles per frame (mean "
                   "15300.0), budget 16000\""),
            std::string::npos);
}

TEST(HilReportTest, IncompleteSetOrUnexplainedVerdictIsNeverAPass) {
  SetResult s = passing();
  s.complete = false;
  std::string x = hc::hil::report::junit_xml({s});
  EXPECT_EQ(count(x, "<failure "), 1u);
  EXPECT_NE(x.find("did not finish (interrupted or still running after 100 blocks)"),
            std::string::npos);
  s = passing();
  s.verdict = Verdict::Accuracy;  // but accuracy.ok says fine: the report still fails it
  x = hc::hil::report::junit_xml({s});
  EXPECT_EQ(count(x, "<failure "), 1u);
  EXPECT_NE(x.find("hil.xy_table.lockstep.verdict"), std::string::npos);
}

TEST(HilReportTest, FrameLogLineIsCompleteOnDiskAfterEveryAdd) {
  const fs::path d = fresh_dir("framelog");
  const std::string path = (d / "frames.csv").string();
  const auto cols = hc::hil::report::frame_log_columns();
  ASSERT_EQ(cols.size(), 27u);  // 17 frame columns + 5 per carrier
  EXPECT_EQ(cols[3], "lost_reason");
  EXPECT_EQ(cols[17], "c0_flags");
  EXPECT_EQ(cols[26], "c1_y_um");
  {
    hc::hil::report::FrameLog log(path);
    const SetResult s = fault_injection();
    for (size_t i = 0; i < 25; ++i) {
      log.add(s.records[i]);
      // Read back while the log is still open: every line so far is there, whole.
      const std::string text = read(path);
      ASSERT_EQ(text.back(), '\n');
      std::istringstream in(text);
      std::string line;
      std::vector<std::string> lines;
      while (std::getline(in, line)) lines.push_back(line);
      ASSERT_EQ(lines.size(), i + 2);
      EXPECT_EQ(csv_fields(lines.back()).size(), cols.size()) << lines.back();
      EXPECT_EQ(lines.back(), hc::hil::report::frame_log_line(s.records[i]));
    }
    EXPECT_EQ(log.lines(), 25u);
  }
  std::istringstream in(read(path));
  std::string head, line;
  std::getline(in, head);
  EXPECT_EQ(head.substr(0, 60), "frame_index,received,exact,lost_reason,host_arrival_s,timest");
  std::getline(in, line);
  const auto f0 = csv_fields(line);
  EXPECT_EQ(f0[0], "0");
  EXPECT_EQ(f0[1], "1");
  EXPECT_EQ(f0[2], "1");
  EXPECT_EQ(f0[3], "");
  EXPECT_EQ(f0[5], "1000000");      // timestamp_us
  EXPECT_EQ(f0[6], "15000");        // cycles
  EXPECT_EQ(f0[10], "1073741824");  // heading_turns
  EXPECT_EQ(f0[18], "268435456");   // c0_s_phi_q29
  EXPECT_EQ(f0[19], "-268435456");  // c0_s_psi_q29
  EXPECT_EQ(f0[20], "1234");
  EXPECT_EQ(f0[21], "-5678");
  EXPECT_EQ(f0[22], "1");  // c1_flags
  for (int i = 1; i <= 10; ++i) std::getline(in, line);
  const auto lost = csv_fields(line);  // frame 10: lost to a CRC error
  EXPECT_EQ(lost[0], "10");
  EXPECT_EQ(lost[1], "0");
  EXPECT_EQ(lost[3], "crc");
  EXPECT_EQ(lost[4], "");
  EXPECT_EQ(lost[26], "");
  fs::remove_all(d);
}

TEST(HilReportTest, FrameLogQuotesAReasonWithCommasOrQuotes) {
  FrameRecord r;
  r.frame_index = 7;
  r.lost_reason = "truncated, then \"timeout\"";
  const std::string line = hc::hil::report::frame_log_line(r);
  EXPECT_EQ(line, "7,0,0,\"truncated, then \"\"timeout\"\"\"" + std::string(23, ','));
  const auto f = csv_fields(line);
  EXPECT_EQ(f.size(), 27u);
  EXPECT_EQ(f[3], r.lost_reason);
}

TEST(HilReportTest, FrameLogInAMissingFolderIsAClearError) {
  try {
    hc::hil::report::FrameLog log("/nonexistent/dir/frames.csv");
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dir/frames.csv"), std::string::npos);
  }
}

TEST(HilReportTest, HtmlReportReferencesEveryPlotAndEachExists) {
  if (!have_gnuplot())
    GTEST_SKIP() << "gnuplot not installed (tools/setup.sh installs gnuplot-nox)";
  const fs::path d = fresh_dir("html");
  const auto sets = four_sets();
  {
    hc::hil::report::FrameLog log(hc::hil::report::frame_log_path(d.string(), sets[3]));
    for (const auto& r : sets[3].records) log.add(r);
  }
  const std::string problems =
      hc::hil::report::write_html_report(d.string(), sets, {{"command", "hypercube hil <&>"}});
  EXPECT_EQ(problems, "");
  const std::string html = read(d / "report.html");
  EXPECT_EQ(xml_problem(html.substr(html.find("<html"))), "");
  EXPECT_NE(html.find("hypercube hil &lt;&amp;&gt;"), std::string::npos);
  EXPECT_EQ(html.find("http://"), std::string::npos);  // nothing from the network
  EXPECT_EQ(html.find("https://"), std::string::npos);
  EXPECT_EQ(html.find("Plot missing"), std::string::npos);
  const std::vector<std::pair<std::string, std::vector<std::string>>> expected = {
      {"xy_table_lockstep", {"period", "cycles", "trajectory", "position_error"}},
      {"robot_lockstep", {"period", "cycles"}},
      {"lighting_dark_realtime", {"period", "cycles", "trajectory", "position_error"}},
      {"edge_fov_exit_lockstep", {"period", "cycles", "lost"}},
  };
  size_t plots = 0;
  for (const auto& [folder, names] : expected) {
    for (const auto& n : names) {
      const std::string rel = folder + "/" + n + ".svg";
      EXPECT_NE(html.find("src=\"" + rel + "\""), std::string::npos) << rel;
      EXPECT_TRUE(fs::exists(d / rel)) << rel;
      EXPECT_NE(read(d / rel).find("<svg"), std::string::npos) << rel;
      ++plots;
    }
  }
  EXPECT_EQ(count(html, "<img src="), plots);
  // The frame log, where the harness wrote one, is linked.
  EXPECT_NE(html.find("<a href=\"edge_fov_exit_lockstep/frames.csv\">"), std::string::npos);
  EXPECT_EQ(count(html, "/frames.csv\">"), 1u);
  // Where there is nothing to draw the report says so.
  EXPECT_NE(html.find("Trajectory: not drawn, no accuracy data."), std::string::npos);
  // The summary table: one row per set, with the figures.
  EXPECT_NE(html.find("<td>98/100</td>"), std::string::npos);
  EXPECT_NE(html.find("10012.00 us (+0.120 %)"), std::string::npos);
  EXPECT_NE(html.find("0.512/0.498 (paper 0.500/0.600)"), std::string::npos);
  EXPECT_NE(html.find("<td>block lost (board saw a gap)</td><td>1</td><td>50</td>"),
            std::string::npos);
  fs::remove_all(d);
}

TEST(HilReportTest, HtmlReportIsWrittenAndSaysWhichPlotIsMissingWhenGnuplotFails) {
  // A gnuplot that always fails, first on the PATH.
  const fs::path d = fresh_dir("html_fail");
  const fs::path bin = d / "bin";
  fs::create_directories(bin);
  {
    std::ofstream g(bin / "gnuplot");
    g << "#!/bin/sh\nexit 1\n";
  }
  fs::permissions(bin / "gnuplot", fs::perms::owner_all);
  const std::string old_path = std::getenv("PATH") ? std::getenv("PATH") : "";
  ::setenv("PATH", (bin.string() + ":" + old_path).c_str(), 1);
  SetResult s = passing();
  s.accuracy = {};
  const std::string problems = hc::hil::report::write_html_report((d / "out").string(), {s}, {});
  ::setenv("PATH", old_path.c_str(), 1);
  EXPECT_NE(problems.find("plot xy_table_lockstep/period.svg missing: gnuplot failed"),
            std::string::npos)
      << problems;
  EXPECT_NE(problems.find("plot xy_table_lockstep/cycles.svg missing"), std::string::npos);
  const std::string html = read(d / "out" / "report.html");
  EXPECT_NE(html.find("Plot missing: Frame period (xy_table_lockstep/period.svg): gnuplot failed"),
            std::string::npos);
  EXPECT_EQ(count(html, "<img src="), 0u);
  fs::remove_all(d);
}

TEST(HilReportTest, ConsoleSummaryHasOneLinePerSetThenWhatFailed) {
  std::ostringstream o;
  hc::hil::report::print_summary(o, four_sets());
  const std::string s = o.str();
  std::istringstream in(s);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  ASSERT_EQ(lines.size(), 1u + 4u + 2u + 1u) << s;  // header, sets, two failures, verdict
  EXPECT_EQ(lines[0].substr(0, 3), "set");
  EXPECT_EQ(lines[1].substr(0, 8), "xy_table");
  EXPECT_NE(lines[1].find("pass"), std::string::npos);
  EXPECT_NE(lines[1].find("100/100"), std::string::npos);
  EXPECT_NE(lines[1].find("15600/16000"), std::string::npos);
  EXPECT_NE(lines[1].find("0.512/0.498 (paper 0.500/0.600)"), std::string::npos);
  EXPECT_NE(lines[1].find("1.234/2.000"), std::string::npos);
  EXPECT_NE(lines[3].find("10012.00 us (+0.120 %)"), std::string::npos);
  EXPECT_NE(lines[3].find("0.80 / 310 us"), std::string::npos);
  EXPECT_NE(lines[4].find("4 (4)"), std::string::npos);
  EXPECT_NE(s.find("robot lockstep: bit_exact: 2 of 100 frames differ from the golden frames; "
                   "first: frame 23 field c0_x_um expected 1234 got 1240"),
            std::string::npos)
      << s;
  EXPECT_NE(
      s.find("lighting_dark realtime: timing.period: board clock: period off 10 ms: mean period "
             "10012.000"),
      std::string::npos);
  EXPECT_EQ(lines.back(), "hil: 4 sets: 1 mismatch, 2 pass, 1 timing; verdict mismatch (exit 1)");
}

TEST(HilReportTest, HostStarvationIsNamedApartFromTheBoardClockInEveryOutput) {
  SetResult s = realtime();
  s.timing.period_mean_us = 10000.0;
  s.timing.period_error_pct = 0.0;
  s.timing.period_ok = true;
  s.timing.periods_excluded = 3;
  s.timing.underruns = 3;
  s.timing.underrun_ok = false;
  const json j = hc::hil::report::set_result_json(s);
  EXPECT_EQ(j["timing"]["failed"], json::array({"host starvation"}));
  EXPECT_EQ(j["timing"]["periods_excluded"], 3);
  const std::string underruns = j["checks"]["timing.underruns"]["message"];
  EXPECT_EQ(underruns.rfind("host starvation: the host did not keep the board's FIFO fed", 0), 0u)
      << underruns;
  std::ostringstream console;
  hc::hil::report::print_summary(console, {s});
  EXPECT_NE(console.str().find("lighting_dark realtime: timing.underruns: host starvation"),
            std::string::npos)
      << console.str();
  EXPECT_EQ(console.str().find("board clock"), std::string::npos) << console.str();
  const std::string x = hc::hil::report::junit_xml({s});
  EXPECT_NE(x.find("message=\"host starvation: the host did not keep"), std::string::npos) << x;
}

TEST(HilReportTest, ASummaryWrittenWhileASetRunsNeverReadsAsAPass) {
  // What `hypercube hil` writes before each set: the finished sets and the running one
  // (complete = false, no verdict of its own yet), the run not finished.
  SetResult running = passing();
  running.complete = false;
  running.records.clear();
  const json run = {{"sets", {"xy_table", "robot"}}, {"started", "2026-01-01T00:00:00Z"}};
  SetResult first = passing();
  const json j = hc::hil::report::run_summary_json({first, running}, run);
  EXPECT_EQ(j["verdict"], "incomplete");
  EXPECT_TRUE(j["exit_code"].is_null());
  EXPECT_EQ(j["complete"], false);
  EXPECT_EQ(j["verdict_so_far"], "pass");
  EXPECT_EQ(j["sets"][1]["verdict"], "incomplete");
  EXPECT_TRUE(j["sets"][1]["verdict_code"].is_null());
  EXPECT_EQ(j["verdicts"]["incomplete"], 1);
  // The run ended (e.g. the link died) with the set still incomplete and a set never run.
  json fin = run;
  fin["finished"] = "2026-01-01T00:01:00Z";
  const json k = hc::hil::report::run_summary_json({running}, fin);
  EXPECT_EQ(k["verdict"], "link");
  EXPECT_EQ(k["exit_code"], 5);
  EXPECT_EQ(k["complete"], false);
  // Every set finished and passed, but the run was interrupted before the next: not a pass.
  fin["interrupted"] = true;
  const json m = hc::hil::report::run_summary_json({first, first}, fin);
  EXPECT_EQ(m["verdict"], "link");
  EXPECT_EQ(m["exit_code"], 5);
  std::ostringstream console;
  hc::hil::report::print_summary(console, {first, running});
  EXPECT_NE(console.str().find("incomplete*"), std::string::npos) << console.str();
}

TEST(HilReportTest, AFrameDamagedPastTheCrcIsNamedInTheLinkCheck) {
  SetResult s = passing();
  s.link.frames_damaged_past_crc = 1;
  s.link.ok = false;
  s.verdict = Verdict::Link;
  const json j = hc::hil::report::set_result_json(s);
  EXPECT_EQ(j["link"]["frames_damaged_past_crc"], 1);
  const std::string m = j["checks"]["link"]["message"];
  EXPECT_EQ(m.rfind("1 FRAMEs damaged past the CRC-16 without fault injection", 0), 0u) << m;
  EXPECT_TRUE(j["bit_exact"]["recheck"].is_object());
}
