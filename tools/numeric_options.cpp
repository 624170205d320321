#include "tools/numeric_options.hpp"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <limits>

namespace hc::tools {

namespace {

bool all_digits(const std::string& s, size_t from) {
  if (from >= s.size()) return false;
  for (size_t i = from; i < s.size(); ++i)
    if (s[i] < '0' || s[i] > '9') return false;
  return true;
}

// Shortest decimal rendering of a bound, for messages ("0.5", "600", "1e+06").
std::string shown(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

}  // namespace

std::optional<int64_t> parse_integer(const std::string& text, int64_t lo, int64_t hi) {
  if (!all_digits(text, !text.empty() && text[0] == '-' ? 1 : 0)) return std::nullopt;
  int64_t v = 0;
  const auto r = std::from_chars(text.data(), text.data() + text.size(), v);
  if (r.ec != std::errc() || r.ptr != text.data() + text.size()) return std::nullopt;
  if (v < lo || v > hi) return std::nullopt;
  return v;
}

std::optional<uint64_t> parse_count(const std::string& text, uint64_t lo, uint64_t hi) {
  if (!all_digits(text, 0)) return std::nullopt;
  uint64_t v = 0;
  const auto r = std::from_chars(text.data(), text.data() + text.size(), v);
  if (r.ec != std::errc() || r.ptr != text.data() + text.size()) return std::nullopt;
  if (v < lo || v > hi) return std::nullopt;
  return v;
}

std::optional<double> parse_number(const std::string& text, double lo, double hi, bool lo_open) {
  // Decimal only: digits, one '.', an exponent; strtod alone would take "nan", "inf", "0x1p3".
  if (text.empty()) return std::nullopt;
  for (const char c : text) {
    if (!((c >= '0' && c <= '9') || c == '.' || c == '-' || c == '+' || c == 'e' || c == 'E'))
      return std::nullopt;
  }
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end != text.c_str() + text.size() || errno == ERANGE || !std::isfinite(v))
    return std::nullopt;
  if (lo_open ? !(v > lo) : !(v >= lo)) return std::nullopt;
  if (!(v <= hi)) return std::nullopt;
  return v;
}

CLI::Validator IntegerIn(int64_t lo, int64_t hi) {
  const std::string range = "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  return CLI::Validator(
      [lo, hi, range](std::string& s) -> std::string {
        if (parse_integer(s, lo, hi)) return {};
        return "'" + s + "' is not a whole number in " + range;
      },
      "INT in " + range, "IntegerIn");
}

CLI::Validator CountIn(uint64_t lo, uint64_t hi) {
  const std::string range = "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  return CLI::Validator(
      [lo, hi, range](std::string& s) -> std::string {
        if (parse_count(s, lo, hi)) return {};
        return "'" + s + "' is not a whole number in " + range + " (digits only)";
      },
      "UINT in " + range, "CountIn");
}

CLI::Validator NumberIn(double lo, double hi) {
  const std::string range = "[" + shown(lo) + ", " + shown(hi) + "]";
  return CLI::Validator(
      [lo, hi, range](std::string& s) -> std::string {
        if (parse_number(s, lo, hi)) return {};
        return "'" + s + "' is not a finite number in " + range;
      },
      "NUMBER in " + range, "NumberIn");
}

CLI::Validator NumberAbove(double lo, double hi) {
  const std::string range = "(" + shown(lo) + ", " + shown(hi) + "]";
  return CLI::Validator(
      [lo, hi, range](std::string& s) -> std::string {
        if (parse_number(s, lo, hi, true)) return {};
        return "'" + s + "' is not a finite number in " + range;
      },
      "NUMBER in " + range, "NumberAbove");
}

}  // namespace hc::tools
