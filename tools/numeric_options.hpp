// The checks of every command's numeric options, shared by all of tools/*_cmd.cpp.
//
// CLI11 2.1 converts before it validates, and its conversions take what a number option must
// not: "nan" for a double (it then passes CLI::Range and CLI::NonNegativeNumber, whose
// comparisons are false), "-1" or 99999999999999999999 for an unsigned integer (strtoull makes
// them 2^64-1: "no limit"), "010" as octal and "0x10" as hex. These validators read the option's
// text before it is converted and refuse all of that with a message naming the allowed range.
#ifndef HC_TOOLS_NUMERIC_OPTIONS_HPP
#define HC_TOOLS_NUMERIC_OPTIONS_HPP

#include <CLI/CLI.hpp>
#include <cstdint>
#include <optional>
#include <string>

namespace hc::tools {

// A decimal integer (an optional '-', then digits) in [lo, hi]; nullopt for anything else.
std::optional<int64_t> parse_integer(const std::string& text, int64_t lo, int64_t hi);
std::optional<uint64_t> parse_count(const std::string& text, uint64_t lo, uint64_t hi);
// A finite decimal number in [lo, hi] (or (lo, hi] when lo_open); nullopt for NaN, infinities,
// hex floats, trailing text or a value outside the range.
std::optional<double> parse_number(const std::string& text, double lo, double hi,
                                   bool lo_open = false);

// Validators for add_option(...)->check(...): the same rules, CLI11's error naming the option.
CLI::Validator IntegerIn(int64_t lo, int64_t hi);
CLI::Validator CountIn(uint64_t lo, uint64_t hi);  // unsigned options: no '-' at all
CLI::Validator NumberIn(double lo, double hi);
CLI::Validator NumberAbove(double lo, double hi);  // (lo, hi]

}  // namespace hc::tools

#endif  // HC_TOOLS_NUMERIC_OPTIONS_HPP
