// Fields of the hand- or tool-written CSV files the host reads (recorded runs, motion-capture
// exports): surrounding spaces, tabs and a CR (a CRLF line end) are not part of a field.
#ifndef HC_SIM_TEXT_FIELDS_HPP
#define HC_SIM_TEXT_FIELDS_HPP

#include <charconv>
#include <optional>
#include <string>
#include <system_error>
#include <vector>

namespace hc::sim {

inline std::string trim_field(const std::string& s) {
  size_t a = 0, b = s.size();
  auto blank = [](char c) { return c == ' ' || c == '\t' || c == '\r'; };
  while (a < b && blank(s[a])) ++a;
  while (b > a && blank(s[b - 1])) --b;
  return s.substr(a, b - a);
}

// The comma-separated fields of one line, each trimmed; an empty line gives one empty field.
inline std::vector<std::string> split_fields(const std::string& line) {
  std::vector<std::string> out;
  size_t start = 0;
  for (;;) {
    const size_t p = line.find(',', start);
    out.push_back(
        trim_field(line.substr(start, p == std::string::npos ? std::string::npos : p - start)));
    if (p == std::string::npos) break;
    start = p + 1;
  }
  return out;
}

// A whole field as a decimal number (optional sign, digits, '.', exponent; from_chars, so the
// locale does not matter); nullopt for anything else. NaN and infinity parse: callers refuse them
// by name.
inline std::optional<double> parse_decimal(const std::string& f) {
  if (f.empty()) return std::nullopt;
  const char* b = f.data();
  const char* e = b + f.size();
  if (*b == '+') ++b;  // from_chars does not take a leading '+'
  double v = 0;
  const auto r = std::from_chars(b, e, v);
  if (r.ec != std::errc() || r.ptr != e) return std::nullopt;
  return v;
}

}  // namespace hc::sim

#endif  // HC_SIM_TEXT_FIELDS_HPP
