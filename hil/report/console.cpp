#include "hil/report/console.hpp"

#include <algorithm>
#include <map>

#include "hil/report/text.hpp"

namespace hc::hil::report {

void print_summary(std::ostream& os, const std::vector<SetResult>& sets) {
  std::vector<std::vector<std::string>> rows;
  rows.push_back(summary_heads());
  for (const auto& r : sets) rows.push_back(summary_row(r));
  std::vector<size_t> width(rows[0].size(), 0);
  for (const auto& row : rows)
    for (size_t i = 0; i < row.size(); ++i) width[i] = std::max(width[i], row[i].size());
  for (const auto& row : rows) {
    std::string line;
    for (size_t i = 0; i < row.size(); ++i) {
      line += row[i];
      if (i + 1 < row.size()) line += std::string(width[i] - row[i].size() + 2, ' ');
    }
    os << line << "\n";
  }
  bool unfinished = false;
  for (const auto& r : sets) unfinished = unfinished || !r.complete;
  if (unfinished) os << "* unfinished: the set's run was interrupted or is still running\n";

  std::map<std::string, size_t> counts;
  for (const auto& r : sets) {
    ++counts[set_verdict_str(r)];
    for (const auto& c : checks(r)) {
      if (c.status != Status::Fail || c.name == "complete") continue;
      os << r.name << " " << hil_mode_name(r.mode) << ": " << c.name << ": " << c.message << "\n";
    }
  }
  const Verdict w = worst_verdict(sets);
  std::string tally;
  for (const auto& [v, n] : counts)
    tally += (tally.empty() ? "" : ", ") + std::to_string(n) + " " + v;
  os << "hil: " << sets.size() << (sets.size() == 1 ? " set" : " sets")
     << (tally.empty() ? "" : ": " + tally) << "; verdict " << verdict_name(w) << " (exit "
     << static_cast<int>(w) << ")\n";
}

}  // namespace hc::hil::report
