// libFuzzer target for the vector set CSV parser (hc::vec::parse_csv): any input either parses
// or throws VectorSetError; nothing else may escape, and a parsed table must print back to text
// that parses to the same table.
//   clang++ -std=c++20 -g -O1 -fsanitize=fuzzer,address,undefined -I. tests/fuzz/csv_fuzz.cpp \
//     sim/vector_set.cpp -o /tmp/csv_fuzz -lcrypto && /tmp/csv_fuzz tests/fuzz/corpus/csv
#include <charconv>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "sim/vector_set.hpp"

namespace {

std::string print(const hc::vec::Table& t) {
  std::string s;
  for (size_t c = 0; c < t.columns.size(); ++c) s += (c ? "," : "") + t.columns[c];
  s += '\n';
  char buf[24];
  for (size_t i = 0; i < t.data.size(); ++i) {
    const auto r = std::to_chars(buf, buf + sizeof buf, t.data[i]);
    s.append(buf, r.ptr);
    s += (i + 1) % t.columns.size() == 0 ? '\n' : ',';
  }
  return s;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  hc::vec::Table t;
  try {
    t = hc::vec::parse_csv(text, "fuzz.csv");
  } catch (const hc::vec::VectorSetError&) {
    return 0;
  }
  if (t.columns.empty() || t.data.size() != t.rows() * t.columns.size()) std::abort();
  const hc::vec::Table u = hc::vec::parse_csv(print(t), "printed.csv");
  if (u.columns != t.columns || u.data != t.data) std::abort();
  return 0;
}
