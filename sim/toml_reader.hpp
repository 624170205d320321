// The one TOML front-end of sim/: scenario files (sim/scenario) and robot scenario files
// (sim/robot_scenario) are each a key table (TomlSchema) handed to this reader, which parses the
// text, applies --set overrides, refuses unknown keys with the closest known one, and reads each
// value with its type and range checked. Every message starts with "FILE:LINE:COLUMN" (or the
// --set that gave the value) and throws ScenarioError. sim-internal: only the front-ends include
// it (it brings toml++).
#ifndef HC_SIM_TOML_READER_HPP
#define HC_SIM_TOML_READER_HPP

#include <toml++/toml.h>

#include <cstddef>
#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "sim/scenario_error.hpp"

namespace hc::sim {

// The keys a file may hold. `keys` are the leaf keys as dotted paths; the keys of an array of
// tables ([[led]]) are listed per index ("led.0.frequency_hz", "led.1.frequency_hz").
struct TomlSchema {
  std::vector<std::string> keys;
  // Table names ("chain.pll"). Empty: every proper prefix of a key.
  std::vector<std::string> tables;
  std::string docs;         // the page listing every key, named when no key is close
  std::string example;      // an override for the --set syntax message ("run.feedback=hypercube")
  std::string table_array;  // the one array of tables ("led"), or ""
  size_t table_array_max = 0;  // its tables read (more are refused by the front-end)
};

// The key of `schema` closest to `key` (edit distance over the dotted path, or over the last
// segment + 1, so that a key put in the wrong table is still found), or "" if none is close.
std::string closest_key(const TomlSchema& schema, const std::string& key);
// "unknown key 'K'<where>: did you mean 'C'?" or "... (<docs> lists every key)".
std::string unknown_key_message(const TomlSchema& schema, const std::string& key,
                                const std::string& where = "");

// Refuses, as TOML syntax errors, the inputs that reach undefined behaviour in toml++ 3.3 (found
// by tests/fuzz/scenario_fuzz.cpp): a table header not starting with a key character or a quote
// ("[ #", "[[[1]]]"), a non-ASCII byte outside strings and comments, '}' after '[' or ','.
void check_toml_syntax(const std::string& text, const std::string& origin);

// A number as messages print it (10 significant digits).
std::string format_number(double v);

class TomlReader {
 public:
  // Checks and parses `text` (`origin` names it in messages), applies `overrides` ("key=value" as
  // --set gives them: the value as a TOML value, or else as a string), then refuses every unknown
  // key (all at once, by line) and a known table given as a value.
  TomlReader(const TomlSchema& schema, const std::string& text, const std::string& origin,
             const std::vector<std::string>& overrides = {});

  // The node at a dotted key ("led.0.position_m"), or nullptr.
  const toml::node* find(const std::string& key) const;
  bool has(const std::string& key) const { return find(key) != nullptr; }

  // "FILE:LINE:COLUMN" of a key's value, or the --set that gave it, or the file.
  std::string where(const std::string& key) const;
  [[noreturn]] void fail(const std::string& key, const std::string& what) const;
  // The same for a value inside an array ("led.0.position_m[1]"), located by its node.
  [[noreturn]] void fail_at(const std::string& key, const toml::node& n,
                            const std::string& what) const;
  [[noreturn]] void type_error(const std::string& key, const std::string& expected,
                               const toml::node& n) const;
  // Fails with "<key> must be <rule>, got <got>" unless `ok`.
  void require(const std::string& key, bool ok, const std::string& rule, double got) const;

  // Each returns `def` for an absent key and fails on a wrong type.
  double number_of(const std::string& key, const toml::node& n) const;  // finite
  double number(const std::string& key, double def) const;
  // In [lo, hi]: "<key> must be >= lo and <= hi (<unit>), got v".
  double number(const std::string& key, double def, double lo, double hi,
                const std::string& unit) const;
  int64_t integer(const std::string& key, int64_t def) const;
  int64_t integer(const std::string& key, int64_t def, int64_t lo, int64_t hi) const;
  bool boolean(const std::string& key, bool def) const;
  std::string string(const std::string& key, const std::string& def) const;
  // One of `allowed`.
  std::string choice(const std::string& key, const std::string& def,
                     const std::vector<std::string>& allowed) const;
  std::vector<double> numbers(const std::string& key) const;  // any length; absent: empty
  // Exactly `count` numbers, each in [lo, hi].
  std::vector<double> numbers(const std::string& key, size_t count, const std::vector<double>& def,
                              double lo, double hi) const;
  std::vector<std::string> strings(const std::string& key) const;  // absent: empty

  const std::string& origin() const { return origin_; }

 private:
  void apply_override(const std::string& text);
  void check_keys() const;
  void check_table_types() const;
  void walk(const toml::table& t, const std::string& prefix,
            std::vector<std::pair<toml::source_position, std::string>>& bad) const;

  const TomlSchema& schema_;
  std::set<std::string> keys_, tables_;
  std::string origin_;
  toml::table root_;
  std::map<std::string, std::string> over_;  // key -> "--set '...'"
};

// "a string", "an integer", ...: a node's type as messages name it.
std::string toml_type_name(const toml::node& n);

}  // namespace hc::sim

#endif  // HC_SIM_TOML_READER_HPP
