// Vector sets (docs/vectors.md): a folder with manifest.json and one integer CSV per
// stream. The one place that reads and writes them: generation, verification, the HIL harness
// and the tests all go through this file.
//
// Writing is atomic: a VectorSetWriter fills "<dir>.tmp-<pid>-<unique>" and commit() writes the
// manifest (with the SHA-256 of every file) last and renames the folder into place, so an
// interrupted run never leaves a folder that looks like a complete set. Reading checks the format
// version and every checksum before any CSV is parsed; a changed file is reported as tampered, by
// name.
#ifndef HC_SIM_VECTOR_SET_HPP
#define HC_SIM_VECTOR_SET_HPP

#include <cstdint>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

namespace hc::vec {

// 2: the golden `frames` stream (firmware core) and the manifest's "firmware" object.
static const int kFormatVersion = 2;

// Every reading or writing problem: the message names the folder/file (and line:column for a
// CSV), what is wrong and what to do.
class VectorSetError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// An integer table: a header row of column names, then rows of int64 values.
struct Table {
  std::vector<std::string> columns;
  std::vector<int64_t> data;  // row-major, columns.size() values per row
  size_t rows() const { return columns.empty() ? 0 : data.size() / columns.size(); }
  int64_t at(size_t row, size_t col) const { return data[row * columns.size() + col]; }
  // Index of a column; throws VectorSetError naming the column and the table if absent.
  size_t col(const std::string& name) const;
};

// Streams a CSV file: header once, then integer rows. Buffered; the file is complete only when
// the owning writer commits.
class CsvWriter {
 public:
  CsvWriter(const std::string& path, const std::vector<std::string>& columns);
  void row(const std::vector<int64_t>& values);  // must match the column count
  void row(const int64_t* values, size_t n);
  size_t rows() const { return rows_; }
  void close();

 private:
  std::string path_;
  std::ofstream f_;
  size_t ncols_;
  size_t rows_ = 0;
  std::string buf_;
};

class VectorSetWriter {
 public:
  // Prepares a new "<dir>.tmp-<pid>-<unique>" folder. `dir` must not exist unless overwrite.
  explicit VectorSetWriter(const std::string& dir, bool overwrite = false);
  ~VectorSetWriter();  // removes the temporary folder unless committed
  VectorSetWriter(const VectorSetWriter&) = delete;
  VectorSetWriter& operator=(const VectorSetWriter&) = delete;

  // Opens stream `name` (file name + ".csv"); the writer keeps ownership.
  CsvWriter& stream(const std::string& name, const std::vector<std::string>& columns);
  // Closes every stream, writes manifest.json = `manifest` plus "format_version" and "files"
  // ({name: {"file": "name.csv", "sha256": hex, "rows": n, "columns": [...]}}), fsyncs, then
  // renames into place (with overwrite, an existing set is moved aside and removed only after the
  // rename succeeded). `manifest` must be an object without those two keys.
  void commit(nlohmann::json manifest);
  const std::string& temp_dir() const { return tmp_; }

 private:
  std::string dir_, tmp_;
  bool overwrite_, committed_ = false;
  std::map<std::string, std::unique_ptr<CsvWriter>> streams_;
  std::map<std::string, std::vector<std::string>> columns_;
};

class VectorSet {
 public:
  // Opens a set: manifest present and parseable, format version supported, every listed file
  // present with its SHA-256 (else VectorSetError: "not a vector set", "format version 7 is not
  // supported (this build reads 1)", "adc.csv was changed after generation (sha256 ...)", ...).
  // Every number of the manifest is checked here too, before any consumer runs or writes
  // anything: the rates are this build's (the chain's fixed sample rate and frame), the frame
  // count agrees with every stream's rows, the duration, accuracy, chain and firmware objects
  // hold values their readers accept.
  explicit VectorSet(const std::string& dir);
  const nlohmann::json& manifest() const { return manifest_; }
  const std::string& dir() const { return dir_; }
  bool has(const std::string& stream) const;
  // The manifest's stream names, sorted.
  std::vector<std::string> streams() const;
  // Problems that do not make the set unusable, one message each: files in the folder that the
  // manifest does not list ("notes.txt is not part of the set ...").
  const std::vector<std::string>& warnings() const { return warnings_; }
  // Parses stream `name` (checks the header against the manifest's columns, every row's count,
  // that every field is an integer and that it lies in its column's range (column_range);
  // errors name file:line:column). The file's SHA-256 and row
  // count are checked again against the manifest (it may have changed since the set was opened).
  Table load(const std::string& name) const;

 private:
  std::string dir_;
  nlohmann::json manifest_;
  std::vector<std::string> warnings_;
};

// The values a column of a set's stream may hold (docs/vectors.md, "Streams"). VectorSet::load
// checks every integer of a stream against its column's range, so a value that a consumer would
// cut (a stimulus current past 2^31 cast to int32) is an error naming file, row, column, value
// and range instead of another number.
struct ColumnRange {
  int64_t lo, hi;
  const char* meaning;  // what the column holds, for the message ("ADC code (10 bits)")
};
// The range of `column` in stream `stream` (frames.csv's "c0_x_um" and "c1_x_um" alike);
// nullptr for a column of no stream this format defines.
const ColumnRange* column_range(const std::string& stream, const std::string& column);

// Frames a set may hold: one hour at 100 Hz, the longest world (sim/world.hpp) there is.
static const uint64_t kMaxFrames = 360000;

// SHA-256 of a file, lowercase hex (OpenSSL's EVP interface). Throws VectorSetError.
std::string sha256_file(const std::string& path);
// SHA-256 of a byte string, lowercase hex.
std::string sha256_bytes(const std::string& bytes);

// Parses one CSV text (used by load and by the fuzz target): header of names, integer fields.
// Every line, the last included, ends in '\n'; no spaces, quotes, empty lines or empty fields.
// Throws VectorSetError "origin:line:column (column 'name'): ..." for anything else.
Table parse_csv(const std::string& text, const std::string& origin);

}  // namespace hc::vec

#endif  // HC_SIM_VECTOR_SET_HPP
