#include "hil/report/junit.hpp"

#include <sstream>

#include "hil/report/text.hpp"
#include "plot/plot.hpp"
#include "sim/xml_text.hpp"

namespace hc::hil::report {

namespace {

std::string case_prefix(const SetResult& r) {
  return "hil." + r.name + "." + hil_mode_name(r.mode);
}

}  // namespace

std::string junit_xml(const std::vector<SetResult>& sets) {
  size_t tests = 0, failures = 0, skipped = 0;
  double time = 0;
  std::ostringstream body;
  for (const auto& r : sets) {
    time += r.timing.wall_s;
    bool first = true;
    for (const auto& c : checks(r)) {
      ++tests;
      const std::string prefix = case_prefix(r);
      body << "    <testcase classname=\"" << h(prefix) << "\" name=\"" << h(prefix + "." + c.name)
           << "\" time=\"" << (first ? r.timing.wall_s : 0.0) << "\"";
      first = false;
      if (c.status == Status::Pass) {
        body << "/>\n";
        continue;
      }
      body << ">\n";
      if (c.status == Status::Fail) {
        ++failures;
        body << "      <failure type=\"" << h(c.name) << "\" message=\"" << h(c.message) << "\">"
             << sim::xml_escape(c.details.empty() ? c.message : c.details, false) << "</failure>\n";
      } else {
        ++skipped;
        body << "      <skipped message=\"" << h(c.message) << "\"/>\n";
      }
      body << "    </testcase>\n";
    }
  }
  std::ostringstream o;
  o << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
    << "<testsuites name=\"hypercube hil\" tests=\"" << tests << "\" failures=\"" << failures
    << "\" errors=\"0\" skipped=\"" << skipped << "\" time=\"" << time << "\">\n"
    << "  <testsuite name=\"hil\" tests=\"" << tests << "\" failures=\"" << failures
    << "\" errors=\"0\" skipped=\"" << skipped << "\" time=\"" << time << "\" timestamp=\""
    << utc_now() << "\">\n"
    << body.str() << "  </testsuite>\n</testsuites>\n";
  return o.str();
}

void write_junit(const std::string& path, const std::vector<SetResult>& sets) {
  plot::write_file_atomic(path, junit_xml(sets));
}

}  // namespace hc::hil::report
