#include "sim/toml_reader.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace hc::sim {

namespace {

size_t levenshtein(const std::string& a, const std::string& b) {
  std::vector<size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t sub = prev[j - 1] + (a[i - 1] == b[j - 1] ? 0u : 1u);
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, sub});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

std::string leaf_of(const std::string& k) {
  const size_t d = k.rfind('.');
  return d == std::string::npos ? k : k.substr(d + 1);
}

std::string pos_string(const std::string& origin, const toml::source_position& p) {
  return origin + ":" + std::to_string(p.line) + ":" + std::to_string(p.column);
}

std::string trim(const std::string& s) {
  const size_t a = s.find_first_not_of(" \t\r\n");
  if (a == std::string::npos) return "";
  const size_t b = s.find_last_not_of(" \t\r\n");
  return s.substr(a, b - a + 1);
}

std::vector<std::string> split_dots(const std::string& k) {
  std::vector<std::string> out;
  size_t a = 0;
  while (true) {
    const size_t d = k.find('.', a);
    out.push_back(k.substr(a, d == std::string::npos ? std::string::npos : d - a));
    if (d == std::string::npos) break;
    a = d + 1;
  }
  return out;
}

// The schema's tables, or every proper prefix of its keys (an array of tables' index segments
// are not tables).
std::vector<std::string> tables_of(const TomlSchema& s) {
  if (!s.tables.empty()) return s.tables;
  std::vector<std::string> out;
  for (const std::string& k : s.keys) {
    for (size_t d = k.find('.'); d != std::string::npos; d = k.find('.', d + 1)) {
      const std::string t = k.substr(0, d);
      const std::string seg = leaf_of(t);
      if (!s.table_array.empty() && t != s.table_array && t.rfind(s.table_array + ".", 0) == 0 &&
          seg.find_first_not_of("0123456789") == std::string::npos) {
        continue;
      }
      if (std::find(out.begin(), out.end(), t) == out.end()) out.push_back(t);
    }
  }
  return out;
}

}  // namespace

std::string toml_type_name(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::string:
      return "a string";
    case toml::node_type::integer:
      return "an integer";
    case toml::node_type::floating_point:
      return "a number";
    case toml::node_type::boolean:
      return "a boolean";
    case toml::node_type::array:
      return "an array";
    case toml::node_type::table:
      return "a table";
    case toml::node_type::date:
      return "a date";
    case toml::node_type::time:
      return "a time";
    case toml::node_type::date_time:
      return "a date-time";
    default:
      return "nothing";
  }
}

std::string format_number(double v) {
  std::ostringstream o;
  o.precision(10);
  o << v;
  return o.str();
}

std::string closest_key(const TomlSchema& schema, const std::string& key) {
  std::string best;
  size_t best_d = static_cast<size_t>(-1);
  const std::string leaf = leaf_of(key);
  std::vector<std::string> candidates = schema.keys;
  for (const std::string& t : tables_of(schema)) candidates.push_back(t);
  for (const auto& c : candidates) {
    size_t d = levenshtein(key, c);
    const std::string cl = leaf_of(c);
    if (cl.size() > 2) d = std::min(d, levenshtein(leaf, cl) + 1);
    if (d < best_d) {
      best_d = d;
      best = c;
    }
  }
  const size_t limit = std::max<size_t>(3, key.size() / 3);
  return best_d <= limit ? best : std::string();
}

std::string unknown_key_message(const TomlSchema& schema, const std::string& key,
                                const std::string& where) {
  std::string m = "unknown key '" + key + "'" + where;
  const std::string s = closest_key(schema, key);
  if (!s.empty()) {
    m += ": did you mean '" + s + "'?";
  } else {
    m += " (" + schema.docs + " lists every key)";
  }
  return m;
}

// Inputs that reach undefined behaviour in toml++ 3.3, rejected as syntax errors before it sees
// them (both found by tests/fuzz/scenario_fuzz.cpp): (1) its table-header parser asserts (debug
// builds) or assumes (release builds) that the key starts with a bare-key character or a quote,
// which "[ #", "[[[1]]]" or "[\n" break (fixed upstream after 3.3); (2) non-ASCII characters
// outside strings and comments (invalid TOML anyway), see below; (3) "[}" and ",}". It follows
// strings, comments and array brackets so that only a '[' at the start of a line outside any value
// opens a table header.
void check_toml_syntax(const std::string& text, const std::string& origin) {
  const size_t n = text.size();
  auto bare_or_quote = [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '-' || c == '"' || c == '\'' || c == ']';
  };
  size_t i = 0, line = 1, line_start = 0;
  int depth = 0;
  bool at_start = true, in_header = false;
  char prev = 0;  // the last significant character outside comments ('"' for a string)
  while (i < n) {
    const char c = text[i];
    if (c == '\n') {
      ++line;
      line_start = ++i;
      at_start = true;
      in_header = false;
      continue;
    }
    if (at_start && (c == ' ' || c == '\t')) {
      ++i;
      continue;
    }
    if (static_cast<unsigned char>(c) >= 0x80) {
      // Outside strings and comments TOML is ASCII; toml++ 3.3's whitespace classifier reaches
      // __builtin_unreachable for some non-ASCII code points (U+00A1.., U+FB26..), so stop here.
      if (i == 0 && text.compare(0, 3, "\xEF\xBB\xBF") == 0) {  // a UTF-8 byte-order mark
        i = 3;
        continue;
      }
      throw ScenarioError(origin + ":" + std::to_string(line) + ":" +
                          std::to_string(i - line_start + 1) +
                          ": TOML syntax error: a non-ASCII character outside a string or "
                          "comment (byte " +
                          std::to_string(static_cast<unsigned char>(c)) + ")");
    }
    const bool was_start = at_start;
    at_start = false;
    if (c == '#') {
      while (i < n && text[i] != '\n') ++i;
      continue;
    }
    // (3) toml++ 3.3's array parser asserts/assumes that no '}' follows '[' or ','.
    if (c == '}' && (prev == ',' || (prev == '[' && depth > 0))) {
      throw ScenarioError(origin + ":" + std::to_string(line) + ":" +
                          std::to_string(i - line_start + 1) +
                          ": TOML syntax error: expected a value or ']', saw '}'");
    }
    if (c != ' ' && c != '\t' && c != '\r') prev = c == '\'' ? '"' : c;
    if (c == '"' || c == '\'') {
      const bool basic = c == '"';
      if (text.compare(i, 3, std::string(3, c)) == 0) {  // multi-line string
        i += 3;
        while (i < n && text.compare(i, 3, std::string(3, c)) != 0) {
          if (basic && text[i] == '\\') ++i;
          if (i < n && text[i] == '\n') {
            ++line;
            line_start = i + 1;
          }
          ++i;
        }
        i += 3;
        continue;
      }
      ++i;
      while (i < n && text[i] != c && text[i] != '\n') {
        if (basic && text[i] == '\\') ++i;
        ++i;
      }
      if (i < n && text[i] == c) ++i;
      continue;
    }
    if (c == '[' && was_start && depth == 0) {
      size_t j = i + 1;
      while (j < n && (text[j] == ' ' || text[j] == '\t')) ++j;
      bool array_of_tables = false;
      if (j == i + 1 && j < n && text[j] == '[') {
        array_of_tables = true;
        ++j;
        while (j < n && (text[j] == ' ' || text[j] == '\t')) ++j;
      }
      // "[ [" (brackets not contiguous): toml++ reports it properly.
      const bool spaced_brackets = !array_of_tables && j > i + 1 && j < n && text[j] == '[';
      if (j < n && !spaced_brackets && !bare_or_quote(text[j])) {
        const unsigned char bad = static_cast<unsigned char>(text[j]);
        std::string saw = bad >= 0x20 && bad < 0x7F ? std::string("'") + text[j] + "'"
                                                    : "byte " + std::to_string(bad);
        throw ScenarioError(origin + ":" + std::to_string(line) + ":" +
                            std::to_string(j - line_start + 1) +
                            ": TOML syntax error: expected a table name after '[', saw " + saw);
      }
      in_header = true;  // to the end of the line: its brackets are not arrays
      ++i;
      continue;
    }
    if (c == '[' && !in_header) ++depth;
    if (c == ']' && depth > 0 && !in_header) --depth;
    ++i;
  }
}

// ---------------------------------------------------------------------------------------------

TomlReader::TomlReader(const TomlSchema& schema, const std::string& text, const std::string& origin,
                       const std::vector<std::string>& overrides)
    : schema_(schema), keys_(schema.keys.begin(), schema.keys.end()), origin_(origin) {
  const std::vector<std::string> tables = tables_of(schema);
  tables_.insert(tables.begin(), tables.end());
  check_toml_syntax(text, origin);
  try {
    root_ = toml::parse(text, origin);
  } catch (const toml::parse_error& e) {
    throw ScenarioError(pos_string(origin, e.source().begin) +
                        ": TOML syntax error: " + std::string(e.description()));
  }
  for (const auto& o : overrides) apply_override(o);
  check_keys();
  check_table_types();
}

// "key.path=value" applied to the parsed table before it is read.
void TomlReader::apply_override(const std::string& text) {
  const std::string ctx = "--set '" + text + "'";
  const size_t eq = text.find('=');
  if (eq == std::string::npos) {
    throw ScenarioError(ctx + ": expected key.path=value (e.g. " + schema_.example + ")");
  }
  const std::string key = trim(text.substr(0, eq));
  const std::string val = trim(text.substr(eq + 1));
  if (keys_.count(key) == 0) throw ScenarioError(ctx + ": " + unknown_key_message(schema_, key));
  if (val.empty()) throw ScenarioError(ctx + ": no value after '=' for " + key);

  // The value as a TOML value; text that is not one (raster, a path) is taken as a string.
  toml::table vt;
  bool ok = false;
  if (val.find_first_of("\r\n") == std::string::npos) {
    try {
      check_toml_syntax("v = " + val, "--set");
      vt = toml::parse(std::string_view("v = " + val), std::string_view("--set"));
      ok = vt.size() == 1 && vt.contains("v");
    } catch (const toml::parse_error&) {
      ok = false;
    } catch (const ScenarioError&) {
      ok = false;
    }
  }
  if (!ok) {
    vt = toml::table{};
    vt.insert_or_assign("v", val);
  }
  toml::node& value = *vt.get("v");

  const std::vector<std::string> parts = split_dots(key);
  toml::table* t = &root_;
  for (size_t i = 0; i + 1 < parts.size(); ++i) {
    const std::string& seg = parts[i];
    if (i == 0 && !schema_.table_array.empty() && seg == schema_.table_array) {
      const std::string& name = schema_.table_array;
      toml::node* n = root_.get(name);
      if (n == nullptr) {
        root_.insert(name, toml::array{});
        n = root_.get(name);
      }
      toml::array* arr = n->as_array();
      if (arr == nullptr || (!arr->is_array_of_tables() && !arr->empty())) {
        throw ScenarioError(ctx + ": '" + name + "' in the file is not a list of [[" + name +
                            "]] tables");
      }
      const size_t idx = static_cast<size_t>(std::stoul(parts[1]));  // a known key's index
      if (idx > arr->size()) {
        throw ScenarioError(ctx + ": the file has " + std::to_string(arr->size()) + " [[" + name +
                            "]] table(s); --set can change those or add the next one (" + name +
                            "." + std::to_string(arr->size()) + ")");
      }
      if (idx == arr->size()) arr->push_back(toml::table{});
      t = (*arr)[idx].as_table();
      ++i;  // the index segment
      continue;
    }
    toml::node* n = t->get(seg);
    if (n == nullptr) {
      t->insert(seg, toml::table{});
      n = t->get(seg);
    }
    if (!n->is_table()) {
      throw ScenarioError(ctx + ": '" + seg + "' in the file is " + toml_type_name(*n) +
                          ", not a table");
    }
    t = n->as_table();
  }
  t->insert_or_assign(parts.back(), value);
  over_[key] = ctx;
}

void TomlReader::check_keys() const {
  std::vector<std::pair<toml::source_position, std::string>> bad;
  walk(root_, "", bad);
  if (bad.empty()) return;
  std::stable_sort(bad.begin(), bad.end(), [](const auto& a, const auto& b) {
    return a.first.line != b.first.line ? a.first.line < b.first.line
                                        : a.first.column < b.first.column;
  });
  std::string m;
  for (const auto& [p, key] : bad) {
    if (!m.empty()) m += "\n";
    m += (p ? pos_string(origin_, p) : where(key)) + ": " +
         unknown_key_message(schema_, key, " at line " + std::to_string(p.line));
  }
  throw ScenarioError(m);
}

void TomlReader::walk(const toml::table& t, const std::string& prefix,
                      std::vector<std::pair<toml::source_position, std::string>>& bad) const {
  for (auto&& [k, v] : t) {
    const std::string path = prefix + std::string(k.str());
    toml::source_position p = k.source().begin;
    if (!p) p = v.source().begin;
    if (!schema_.table_array.empty() && path == schema_.table_array) {
      if (const toml::array* a = v.as_array(); a != nullptr && a->is_array_of_tables()) {
        // Tables beyond the last read are refused by the front-end when it reads them.
        for (size_t i = 0; i < a->size() && i < schema_.table_array_max; ++i) {
          walk(*a->get(i)->as_table(), path + "." + std::to_string(i) + ".", bad);
        }
      }
      continue;  // not an array of tables: a type error (check_table_types)
    }
    if (keys_.count(path) != 0) continue;
    if (v.is_table() && tables_.count(path) != 0) {
      walk(*v.as_table(), path + ".", bad);
      continue;
    }
    if (v.is_table() && !v.as_table()->empty()) {
      walk(*v.as_table(), path + ".", bad);  // an unknown table: report its keys
      continue;
    }
    if (tables_.count(path) != 0) continue;  // a known table given as a value: a type error
    bad.emplace_back(p, path);
  }
}

// A known table given as something else ("sensor = 3"), or [[led]] written as [led].
void TomlReader::check_table_types() const {
  for (const std::string& t : tables_of(schema_)) {
    const toml::node* n = find(t);
    if (n == nullptr) continue;
    if (t == schema_.table_array) {
      const toml::array* a = n->as_array();
      if (a == nullptr || !a->is_array_of_tables()) {
        fail(t, "expected [[" + t + "]] tables (an array of tables) for " + t + ", got " +
                    toml_type_name(*n) + ": write each as a [[" + t + "]] table");
      }
      continue;
    }
    if (!n->is_table()) type_error(t, "a table [" + t + "]", *n);
  }
}

const toml::node* TomlReader::find(const std::string& key) const {
  const std::vector<std::string> parts = split_dots(key);
  const toml::node* n = &root_;
  for (size_t i = 0; i < parts.size(); ++i) {
    if (n->is_array()) {
      const toml::array& a = *n->as_array();
      const std::string& seg = parts[i];
      if (seg.empty() || seg.size() > 3 ||
          seg.find_first_not_of("0123456789") != std::string::npos) {
        return nullptr;
      }
      const size_t idx = static_cast<size_t>(std::stoul(seg));
      if (idx >= a.size()) return nullptr;
      n = a.get(idx);
      continue;
    }
    const toml::table* t = n->as_table();
    if (t == nullptr) return nullptr;
    n = t->get(parts[i]);
    if (n == nullptr) return nullptr;
  }
  return n;
}

std::string TomlReader::where(const std::string& key) const {
  auto it = over_.find(key);
  if (it != over_.end()) return it->second;
  const toml::node* n = find(key);
  if (n == nullptr || !n->source().begin) return origin_;
  return pos_string(origin_, n->source().begin);
}

void TomlReader::fail(const std::string& key, const std::string& what) const {
  throw ScenarioError(where(key) + ": " + what);
}

void TomlReader::fail_at(const std::string& key, const toml::node& n,
                         const std::string& what) const {
  const std::string base = key.substr(0, key.find('['));
  if (over_.count(base) == 0 && n.source().begin) {
    throw ScenarioError(pos_string(origin_, n.source().begin) + ": " + what);
  }
  fail(base, what);
}

void TomlReader::type_error(const std::string& key, const std::string& expected,
                            const toml::node& n) const {
  fail_at(key, n, "expected " + expected + " for " + key + ", got " + toml_type_name(n));
}

void TomlReader::require(const std::string& key, bool ok, const std::string& rule,
                         double got) const {
  if (!ok) fail(key, key + " must be " + rule + ", got " + format_number(got));
}

double TomlReader::number_of(const std::string& key, const toml::node& n) const {
  if (!n.is_number()) type_error(key, "a number", n);
  const double v = n.value<double>().value_or(0.0);
  if (!std::isfinite(v)) {
    fail_at(key, n, "expected a finite number for " + key + ", got " + format_number(v));
  }
  return v;
}

double TomlReader::number(const std::string& key, double def) const {
  const toml::node* n = find(key);
  return n == nullptr ? def : number_of(key, *n);
}

double TomlReader::number(const std::string& key, double def, double lo, double hi,
                          const std::string& unit) const {
  const double v = number(key, def);
  if (v < lo || v > hi) {
    fail(key, key + " must be >= " + format_number(lo) + " and <= " + format_number(hi) + " (" +
                  unit + "), got " + format_number(v));
  }
  return v;
}

int64_t TomlReader::integer(const std::string& key, int64_t def) const {
  const toml::node* n = find(key);
  if (n == nullptr) return def;
  if (!n->is_integer()) type_error(key, "an integer", *n);
  return n->value<int64_t>().value_or(0);
}

int64_t TomlReader::integer(const std::string& key, int64_t def, int64_t lo, int64_t hi) const {
  const int64_t v = integer(key, def);
  if (v < lo || v > hi) {
    fail(key, key + " must be >= " + std::to_string(lo) + " and <= " + std::to_string(hi) +
                  ", got " + std::to_string(v));
  }
  return v;
}

bool TomlReader::boolean(const std::string& key, bool def) const {
  const toml::node* n = find(key);
  if (n == nullptr) return def;
  if (!n->is_boolean()) type_error(key, "a boolean (true or false)", *n);
  return n->value<bool>().value_or(def);
}

std::string TomlReader::string(const std::string& key, const std::string& def) const {
  const toml::node* n = find(key);
  if (n == nullptr) return def;
  if (!n->is_string()) type_error(key, "a string", *n);
  return n->value<std::string>().value_or(def);
}

std::string TomlReader::choice(const std::string& key, const std::string& def,
                               const std::vector<std::string>& allowed) const {
  const std::string v = string(key, def);
  if (std::find(allowed.begin(), allowed.end(), v) == allowed.end()) {
    std::string list;
    for (const auto& a : allowed) list += (list.empty() ? "\"" : ", \"") + a + "\"";
    fail(key, key + " must be one of " + list + ", got \"" + v + "\"");
  }
  return v;
}

std::vector<double> TomlReader::numbers(const std::string& key) const {
  const toml::node* n = find(key);
  std::vector<double> out;
  if (n == nullptr) return out;
  const toml::array* a = n->as_array();
  if (a == nullptr) type_error(key, "an array of numbers", *n);
  for (size_t i = 0; i < a->size(); ++i) {
    out.push_back(number_of(key + "[" + std::to_string(i) + "]", *a->get(i)));
  }
  return out;
}

std::vector<double> TomlReader::numbers(const std::string& key, size_t count,
                                        const std::vector<double>& def, double lo,
                                        double hi) const {
  const toml::node* n = find(key);
  if (n == nullptr) return def;
  const toml::array* a = n->as_array();
  if (a == nullptr || a->size() != count) {
    type_error(key, "an array of " + std::to_string(count) + " numbers", *n);
  }
  std::vector<double> v = numbers(key);
  for (size_t i = 0; i < v.size(); ++i) {
    if (v[i] < lo || v[i] > hi) {
      fail_at(key + "[" + std::to_string(i) + "]", *a->get(i),
              "each value of " + key + " must be >= " + format_number(lo) +
                  " and <= " + format_number(hi) + ", got " + format_number(v[i]));
    }
  }
  return v;
}

std::vector<std::string> TomlReader::strings(const std::string& key) const {
  const toml::node* n = find(key);
  if (n == nullptr) return {};
  const toml::array* a = n->as_array();
  if (a == nullptr) type_error(key, "an array of strings", *n);
  std::vector<std::string> v;
  for (size_t i = 0; i < a->size(); ++i) {
    if (!a->get(i)->is_string()) {
      type_error(key + "[" + std::to_string(i) + "]", "a string (\"key=value\")", *a->get(i));
    }
    v.push_back(a->get(i)->value<std::string>().value_or(""));
  }
  return v;
}

}  // namespace hc::sim
