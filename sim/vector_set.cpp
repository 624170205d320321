#include "sim/vector_set.hpp"

#include <fcntl.h>
#include <openssl/evp.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <set>
#include <system_error>

#include "dsp/synthesis.hpp"
#include "dsp/units.hpp"
#include "sim/chain_json.hpp"
#include "sim/firmware_setup.hpp"
#include "sim/input_file.hpp"

namespace hc::vec {

namespace fs = std::filesystem;

namespace {

const char* const kSetContents =
    "a vector set is a folder holding manifest.json and one integer CSV per stream, as written "
    "by `hypercube gen` (docs/vectors.md)";

[[noreturn]] void fail(const std::string& msg) {
  throw VectorSetError(msg);
}

std::string errno_text(int e) {
  return std::generic_category().message(e);
}

// A short, printable rendering of untrusted text for messages.
std::string shown(const char* b, const char* e) {
  static const size_t kMax = 32;
  std::string s;
  size_t n = 0;
  for (const char* p = b; p != e && n < kMax; ++p, ++n) {
    const unsigned char c = static_cast<unsigned char>(*p);
    if (c == '\r') {
      s += "\\r";
    } else if (c == '\t') {
      s += "\\t";
    } else if (c == '\'' || c == '\\') {
      s += '\\';
      s += static_cast<char>(c);
    } else if (c < 0x20 || c >= 0x7f) {
      char hex[8];
      std::snprintf(hex, sizeof hex, "\\x%02x", c);
      s += hex;
    } else {
      s += static_cast<char>(c);
    }
  }
  if (static_cast<size_t>(e - b) > kMax) s += "...";
  return s;
}

bool valid_name_char(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
}

void check_column_names(const std::vector<std::string>& columns, const std::string& where) {
  if (columns.empty()) fail(where + ": a stream needs at least one column");
  std::set<std::string> seen;
  for (const std::string& c : columns) {
    if (c.empty() || !std::all_of(c.begin(), c.end(), valid_name_char)) {
      fail(where + ": column name '" + shown(c.data(), c.data() + c.size()) +
           "' is not allowed (use letters, digits and '_')");
    }
    if (!seen.insert(c).second) fail(where + ": column '" + c + "' appears twice");
  }
}

std::string join(const std::vector<std::string>& v, const char* sep) {
  std::string s;
  for (size_t i = 0; i < v.size(); ++i) {
    if (i) s += sep;
    s += v[i];
  }
  return s;
}

std::string strip_trailing_slashes(std::string d) {
  while (d.size() > 1 && d.back() == '/') d.pop_back();
  return d;
}

// fsync a file or folder (best effort for folders on file systems that refuse it).
void sync_path(const std::string& path, bool is_dir) {
  const int fd = ::open(path.c_str(), is_dir ? (O_RDONLY | O_DIRECTORY) : O_RDONLY);
  if (fd < 0) fail("cannot open " + path + " to flush it to disk: " + errno_text(errno));
  const int r = ::fsync(fd);
  const int e = errno;
  ::close(fd);
  if (r != 0 && !(is_dir && (e == EINVAL || e == EROFS))) {
    fail("cannot flush " + path + " to disk: " + errno_text(e) + "; check the disk");
  }
}

std::string read_whole(const std::string& path) {
  try {
    return sim::read_input_file(path, "vector set file");
  } catch (const sim::InputFileError& e) {
    fail(e.what());
  }
}

std::string to_hex(const unsigned char* d, unsigned n) {
  static const char* const kHex = "0123456789abcdef";
  std::string s(2 * size_t{n}, '0');
  for (unsigned i = 0; i < n; ++i) {
    s[2 * i] = kHex[d[i] >> 4];
    s[2 * i + 1] = kHex[d[i] & 15];
  }
  return s;
}

class Sha256 {
 public:
  explicit Sha256(const std::string& what) : what_(what), ctx_(EVP_MD_CTX_new()) {
    if (!ctx_ || EVP_DigestInit_ex(ctx_, EVP_sha256(), nullptr) != 1) {
      EVP_MD_CTX_free(ctx_);
      fail("cannot compute the SHA-256 of " + what_ + ": OpenSSL failed to initialise");
    }
  }
  ~Sha256() { EVP_MD_CTX_free(ctx_); }
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;
  void update(const void* p, size_t n) {
    if (EVP_DigestUpdate(ctx_, p, n) != 1) fail("SHA-256 of " + what_ + ": OpenSSL failed");
  }
  std::string hex() {
    unsigned char d[EVP_MAX_MD_SIZE];
    unsigned n = 0;
    if (EVP_DigestFinal_ex(ctx_, d, &n) != 1) fail("SHA-256 of " + what_ + ": OpenSSL failed");
    return to_hex(d, n);
  }

 private:
  std::string what_;
  EVP_MD_CTX* ctx_;
};

bool is_sha256_hex(const std::string& s) {
  return s.size() == 64 && std::all_of(s.begin(), s.end(), [](char c) {
           return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f');
         });
}

bool plain_file_name(const std::string& f) {
  return !f.empty() && f != "." && f != ".." && f.find('/') == std::string::npos &&
         f.find('\\') == std::string::npos && f.find('\0') == std::string::npos;
}

// 1-based line and column of byte offset `pos` in `text`.
std::pair<size_t, size_t> line_col(const std::string& text, size_t pos) {
  pos = std::min(pos, text.size());
  size_t line = 1, col = 1;
  for (size_t i = 0; i < pos; ++i) {
    if (text[i] == '\n') {
      ++line;
      col = 1;
    } else {
      ++col;
    }
  }
  return {line, col};
}

// '*' matches any run of characters.
bool glob_match(const char* p, const char* s) {
  if (*p == '\0') return *s == '\0';
  if (*p == '*') return glob_match(p + 1, s) || (*s != '\0' && glob_match(p, s + 1));
  return *p == *s && glob_match(p + 1, s + 1);
}

const int64_t kI32Lo = std::numeric_limits<int32_t>::min();
const int64_t kI32Hi = std::numeric_limits<int32_t>::max();
const int64_t kU32Hi = std::numeric_limits<uint32_t>::max();
const int64_t kFrameHi = static_cast<int64_t>(kMaxFrames) - 1;
const int64_t kSampleHi = static_cast<int64_t>(kSamplesPerFrame) - 1;
const int64_t kChannelHi = kNumCarriers * kNumPhotodiodes - 1;

struct StreamColumn {
  const char* stream;
  const char* column;  // a pattern: the first entry that matches gives the range
  ColumnRange range;
};

// Every stream of format version 2 (docs/vectors.md) and what its columns hold: the types the
// consumers convert to, narrowed where the chain or the firmware states a bound.
const StreamColumn kColumns[] = {
    {"stimulus", "j", {0, kI32Hi, "envelope point index"}},
    {"stimulus", "env_*", {0, kSynthesisMaxPointPa, "LED envelope in pA (dsp/synthesis.hpp)"}},
    {"stimulus", "amb_*", {0, kSynthesisMaxPointPa, "ambient DC in pA (dsp/synthesis.hpp)"}},
    {"truth", "frame", {0, kFrameHi, "frame number"}},
    {"truth", "t_us", {0, 3600000000, "time in us"}},
    {"truth", "*", {kI32Lo, kI32Hi, "int32 truth value (um or urad)"}},
    {"lockin", "frame", {0, kFrameHi, "frame number"}},
    {"lockin", "sample", {0, kSampleHi, "sample within the frame"}},
    {"lockin", "channel", {0, kChannelHi, "ADC channel"}},
    {"lockin", "v_q27", {kI32Lo, kI32Hi, "Q4.27 voltage (int32)"}},
    {"adc", "frame", {0, kFrameHi, "frame number"}},
    {"adc", "sample", {0, kSampleHi, "sample within the frame"}},
    {"adc", "channel", {0, kChannelHi, "ADC channel"}},
    {"adc", "code", {0, kAdcMaxCode, "ADC code (10 bits)"}},
    {"pll", "frame", {0, kFrameHi, "frame number"}},
    {"pll", "carrier", {0, kNumCarriers - 1, "carrier"}},
    {"pll", "locked", {0, 1, "lock flag"}},
    {"pll", "freq_word", {0, kU32Hi, "NCO frequency word (uint32)"}},
    {"pll", "lock_metric", {kI32Lo, kI32Hi, "Q2.30 lock metric (int32)"}},
    {"digests", "frame", {0, kFrameHi, "frame number"}},
    {"digests",
     "*",
     {std::numeric_limits<int64_t>::min(), std::numeric_limits<int64_t>::max(),
      "FNV-1a 64 digest"}},
    {"frames", "frame", {0, kFrameHi, "frame number"}},
    {"frames", "heading_turns", {0, kU32Hi, "Q0.32 heading (uint32)"}},
    {"frames", "c*_locked", {0, 1, "lock flag"}},
    {"frames", "c*_flags", {0, 255, "firmware flags (uint8)"}},
    {"frames", "c*_*", {kI32Lo, kI32Hi, "firmware output (int32)"}},
};

}  // namespace

const ColumnRange* column_range(const std::string& stream, const std::string& column) {
  for (const StreamColumn& c : kColumns) {
    if (stream == c.stream && glob_match(c.column, column.c_str())) return &c.range;
  }
  return nullptr;
}

// ---------------------------------------------------------------------------------------------
// Table
// ---------------------------------------------------------------------------------------------

size_t Table::col(const std::string& name) const {
  for (size_t i = 0; i < columns.size(); ++i) {
    if (columns[i] == name) return i;
  }
  fail("table has no column '" + name + "' (its columns: " + join(columns, ", ") + ")");
}

// ---------------------------------------------------------------------------------------------
// CsvWriter
// ---------------------------------------------------------------------------------------------

namespace {
const size_t kFlushBytes = 64 * 1024;
}

CsvWriter::CsvWriter(const std::string& path, const std::vector<std::string>& columns)
    : path_(path), ncols_(columns.size()) {
  check_column_names(columns, path);
  f_.open(path, std::ios::binary | std::ios::trunc);
  if (!f_) fail("cannot create " + path + ": " + errno_text(errno) + "; check the folder");
  buf_.reserve(kFlushBytes + 4096);
  buf_ = join(columns, ",");
  buf_ += '\n';
}

void CsvWriter::row(const std::vector<int64_t>& values) {
  row(values.data(), values.size());
}

void CsvWriter::row(const int64_t* values, size_t n) {
  if (!f_.is_open()) fail(path_ + ": row written after the stream was closed");
  if (n != ncols_) {
    fail(path_ + ": row of " + std::to_string(n) + " values, the stream has " +
         std::to_string(ncols_) + " columns");
  }
  char tmp[24];
  for (size_t i = 0; i < n; ++i) {
    const auto r = std::to_chars(tmp, tmp + sizeof tmp, values[i]);
    buf_.append(tmp, r.ptr);
    buf_ += i + 1 < n ? ',' : '\n';
  }
  ++rows_;
  if (buf_.size() >= kFlushBytes) {
    f_.write(buf_.data(), static_cast<std::streamsize>(buf_.size()));
    buf_.clear();
    if (!f_) fail("cannot write " + path_ + ": " + errno_text(errno) + "; is the disk full?");
  }
}

void CsvWriter::close() {
  if (!f_.is_open()) return;
  f_.write(buf_.data(), static_cast<std::streamsize>(buf_.size()));
  buf_.clear();
  buf_.shrink_to_fit();
  f_.close();
  if (!f_) fail("cannot write " + path_ + ": " + errno_text(errno) + "; is the disk full?");
}

// ---------------------------------------------------------------------------------------------
// VectorSetWriter
// ---------------------------------------------------------------------------------------------

VectorSetWriter::VectorSetWriter(const std::string& dir, bool overwrite)
    : dir_(strip_trailing_slashes(dir)), overwrite_(overwrite) {
  if (dir_.empty()) fail("vector set folder name is empty; name the folder to write");
  std::error_code ec;
  if (fs::exists(fs::symlink_status(dir_, ec)) && !overwrite_) {
    fail(dir_ + " already exists; remove it, choose another folder or allow overwriting it");
  }
  const fs::path parent = fs::path(dir_).parent_path();
  if (!parent.empty()) {
    fs::create_directories(parent, ec);
    if (ec) fail("cannot create " + parent.string() + ": " + ec.message());
  }
  // Unique for every writer (mkdtemp), not only per process: two writers of one process (gen -j)
  // never share a temporary folder, whatever their output paths.
  std::string tmpl = dir_ + ".tmp-" + std::to_string(::getpid()) + "-XXXXXX";
  if (!::mkdtemp(tmpl.data())) {
    fail("cannot create a temporary folder beside " + dir_ + ": " + errno_text(errno) +
         "; check the parent folder");
  }
  tmp_ = tmpl;
}

VectorSetWriter::~VectorSetWriter() {
  if (committed_) return;
  streams_.clear();  // closes the files
  std::error_code ec;
  fs::remove_all(tmp_, ec);
}

CsvWriter& VectorSetWriter::stream(const std::string& name,
                                   const std::vector<std::string>& columns) {
  if (committed_) fail(dir_ + ": stream '" + name + "' opened after commit()");
  if (name.empty() || !std::all_of(name.begin(), name.end(), valid_name_char)) {
    fail(dir_ + ": stream name '" + shown(name.data(), name.data() + name.size()) +
         "' is not allowed (use letters, digits and '_')");
  }
  if (name == "manifest") fail(dir_ + ": 'manifest' is reserved for manifest.json");
  if (streams_.count(name)) fail(dir_ + ": stream '" + name + "' opened twice");
  auto w = std::make_unique<CsvWriter>(tmp_ + "/" + name + ".csv", columns);
  CsvWriter& ref = *w;
  streams_[name] = std::move(w);
  columns_[name] = columns;
  return ref;
}

void VectorSetWriter::commit(nlohmann::json manifest) {
  if (committed_) fail(dir_ + ": commit() called twice");
  if (!manifest.is_object()) fail(dir_ + ": the manifest must be a JSON object");
  if (manifest.contains("format_version") || manifest.contains("files")) {
    fail(dir_ + ": the manifest must not set 'format_version' or 'files' (commit() adds them)");
  }
  nlohmann::json files = nlohmann::json::object();
  for (auto& [name, w] : streams_) {
    w->close();
    const std::string file = name + ".csv";
    const std::string path = tmp_ + "/" + file;
    sync_path(path, false);
    files[name] = {{"file", file},
                   {"sha256", sha256_file(path)},
                   {"rows", w->rows()},
                   {"columns", columns_[name]}};
  }
  manifest["format_version"] = kFormatVersion;
  manifest["files"] = std::move(files);
  std::string text;
  try {
    text = manifest.dump(2) + "\n";
  } catch (const nlohmann::json::exception& e) {
    fail(dir_ + ": cannot write manifest.json: " + e.what() + " (strings must be UTF-8)");
  }
  const std::string mpath = tmp_ + "/manifest.json";
  {
    std::ofstream f(mpath, std::ios::binary | std::ios::trunc);
    f.write(text.data(), static_cast<std::streamsize>(text.size()));
    f.close();
    if (!f) fail("cannot write " + mpath + ": " + errno_text(errno) + "; is the disk full?");
  }
  sync_path(mpath, false);
  sync_path(tmp_, true);

  std::error_code ec;
  const bool exists = fs::exists(fs::symlink_status(dir_, ec));
  std::string old;
  if (exists) {
    if (!overwrite_) {
      fail(dir_ + " appeared while the set was being written; nothing was written (remove it, " +
           "choose another folder or allow overwriting it)");
    }
    old = dir_ + ".old-" + std::to_string(::getpid());
    fs::remove_all(old, ec);
    fs::rename(dir_, old, ec);
    if (ec) fail("cannot move the existing " + dir_ + " aside: " + ec.message());
  }
  fs::rename(tmp_, dir_, ec);
  if (ec) {
    const std::string why = ec.message();
    if (!old.empty()) fs::rename(old, dir_, ec);  // put the old set back
    fail("cannot rename " + tmp_ + " to " + dir_ + ": " + why);
  }
  committed_ = true;
  streams_.clear();
  const fs::path parent = fs::path(dir_).parent_path();
  sync_path(parent.empty() ? std::string(".") : parent.string(), true);
  if (!old.empty()) {
    fs::remove_all(old, ec);
    if (ec) fail("the set was written to " + dir_ + " but the old one remains in " + old);
  }
}

// ---------------------------------------------------------------------------------------------
// VectorSet
// ---------------------------------------------------------------------------------------------

namespace {

const char* const kRegenerate = "; regenerate the set with hypercube gen";

// The manifest's numbers, each against what its readers accept (docs/vectors.md, "manifest.json").
// Objects a set may lack (a set written by a test) are checked where present; their readers
// refuse them when absent.
void check_manifest_numbers(const nlohmann::json& m, const std::string& mpath) {
  const auto where = [&](const std::string& key) { return mpath + ": " + key; };
  const auto integer = [&](const nlohmann::json& o, const std::string& key, int64_t lo, int64_t hi,
                           const std::string& what) -> int64_t {
    const std::string k = key.substr(key.rfind('.') + 1);
    if (!o.contains(k) || !o[k].is_number_integer() ||
        (o[k].is_number_unsigned() && o[k].get<uint64_t>() > static_cast<uint64_t>(hi)) ||
        o[k].get<int64_t>() < lo || o[k].get<int64_t>() > hi) {
      fail(where(key) + " = " + (o.contains(k) ? o[k].dump() : std::string("(absent)")) +
           ": expected " + what + kRegenerate);
    }
    return o[k].get<int64_t>();
  };
  const auto number = [&](const nlohmann::json& v, const std::string& key, double lo, double hi) {
    if (!v.is_number() || !(v.get<double>() >= lo && v.get<double>() <= hi)) {
      char range[80];
      std::snprintf(range, sizeof range, "a number in [%g, %g]", lo, hi);
      fail(where(key) + " = " + v.dump() + ": expected " + range + kRegenerate);
    }
    return v.get<double>();
  };
  const nlohmann::json& files = m["files"];
  const auto rows_of = [&](const char* stream) -> int64_t {
    return files.contains(stream) ? files[stream]["rows"].get<int64_t>() : -1;
  };
  if (m.contains("rates")) {
    const nlohmann::json& r = m["rates"];
    if (!r.is_object()) fail(where("rates") + ": expected an object" + kRegenerate);
    // The chain runs at one rate: a set made for another cannot be reproduced or streamed.
    integer(r, "rates.fs_hz", kFs, kFs, "this build's sample rate " + std::to_string(kFs));
    integer(r, "rates.frame_samples", kSamplesPerFrame, kSamplesPerFrame,
            "this build's " + std::to_string(kSamplesPerFrame) + " samples a frame");
    integer(r, "rates.envelope_samples", kSamplesPerEnvelope, kSamplesPerEnvelope,
            "this build's " + std::to_string(kSamplesPerEnvelope) + " samples an envelope point");
    const int64_t frames = integer(r, "rates.frames", 1, static_cast<int64_t>(kMaxFrames),
                                   "1 to " + std::to_string(kMaxFrames) + " frames");
    const int64_t per_frame = kSamplesPerFrame / kSamplesPerEnvelope;
    const struct {
      const char* stream;
      int64_t rows;
    } want[] = {
        {"truth", frames}, {"frames", frames}, {"digests", frames}, {"pll", frames * kNumCarriers}};
    for (const auto& w : want) {
      const int64_t got = rows_of(w.stream);
      if (got >= 0 && got != w.rows) {
        fail(where("rates.frames") + " = " + std::to_string(frames) + " but " + w.stream +
             ".csv has " + std::to_string(got) + " rows (expected " + std::to_string(w.rows) + ")" +
             kRegenerate);
      }
    }
    const int64_t stim = rows_of("stimulus");
    if (stim >= 0 && stim < frames * per_frame + 2) {
      fail(where("rates.frames") + " = " + std::to_string(frames) + " but stimulus.csv has " +
           std::to_string(stim) + " rows, fewer than the " +
           std::to_string(frames * per_frame + 2) + " those frames take" + kRegenerate);
    }
    if (rows_of("adc") >= 0 && rows_of("lockin") >= 0 && rows_of("adc") != rows_of("lockin")) {
      fail(mpath + ": adc.csv has " + std::to_string(rows_of("adc")) + " rows, lockin.csv " +
           std::to_string(rows_of("lockin")) + " (one row each per conversion)" + kRegenerate);
    }
    if (m.contains("scenario") && m["scenario"].is_object() &&
        m["scenario"].contains("duration_s")) {
      const double d =
          number(m["scenario"]["duration_s"], "scenario.duration_s", 0.005, kMaxFrames / 100.0);
      if (std::llround(d * 100.0) != frames) {
        fail(where("scenario.duration_s") + " = " + m["scenario"]["duration_s"].dump() +
             " s is not rates.frames = " + std::to_string(frames) + " frames of 10 ms" +
             kRegenerate);
      }
    }
  }
  if (m.contains("seeds")) {
    const nlohmann::json& s = m["seeds"];
    if (!s.is_object()) fail(where("seeds") + ": expected an object" + kRegenerate);
    for (const auto& [k, v] : s.items()) {
      if (!v.is_number_unsigned()) {
        fail(where("seeds." + k) + " = " + v.dump() + ": expected an unsigned integer" +
             kRegenerate);
      }
    }
  }
  if (m.contains("accuracy")) {
    const nlohmann::json& a = m["accuracy"];
    if (!a.is_object()) fail(where("accuracy") + ": expected an object" + kRegenerate);
    if (!a.contains("budget_p95_mm")) fail(where("accuracy.budget_p95_mm") + ": absent");
    number(a["budget_p95_mm"], "accuracy.budget_p95_mm", 0, 1e6);
    integer(a, "accuracy.carrier", 0, kNumCarriers - 1, "0 or 1");
    if (a.contains("paper_sigma_mm")) {
      const nlohmann::json& p = a["paper_sigma_mm"];
      if (!p.is_array() || p.size() != 2) {
        fail(where("accuracy.paper_sigma_mm") + ": expected [sigma_x, sigma_y] in mm" +
             kRegenerate);
      }
      number(p[0], "accuracy.paper_sigma_mm[0]", 0, 1e6);
      number(p[1], "accuracy.paper_sigma_mm[1]", 0, 1e6);
    }
  }
  // The chain and firmware objects through their own readers, which check every field, and the
  // chain's blocks, which check their parameters as they are designed.
  if (m.contains("chain")) {
    try {
      const ChainParams cp = chain_params_from_json(m["chain"], "chain");
      const Chain chain(cp);
      (void)chain;
    } catch (const VectorSetError& e) {
      fail(mpath + ": " + e.what() + kRegenerate);
    } catch (const std::exception& e) {
      fail(mpath + ": chain: " + e.what() + kRegenerate);
    }
  }
  if (m.contains("firmware"))
    (void)sim::firmware_setup_from_json(m["firmware"], mpath + ": firmware");
}

}  // namespace

VectorSet::VectorSet(const std::string& dir) : dir_(strip_trailing_slashes(dir)) {
  std::error_code ec;
  const fs::file_status st = fs::status(dir_, ec);
  if (!fs::exists(st)) fail(dir_ + " does not exist; " + kSetContents);
  if (!fs::is_directory(st)) fail(dir_ + " is not a vector set: not a folder; " + kSetContents);
  const std::string mpath = dir_ + "/manifest.json";
  if (!fs::exists(fs::status(mpath, ec))) {
    fail(dir_ + " is not a vector set: it has no manifest.json; " + kSetContents);
  }
  const std::string text = read_whole(mpath);
  try {
    manifest_ = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    const auto [line, col] = line_col(text, e.byte == 0 ? 0 : e.byte - 1);
    fail(mpath + ":" + std::to_string(line) + ":" + std::to_string(col) + ": not valid JSON (" +
         e.what() + "); regenerate the set with hypercube gen");
  }
  if (!manifest_.is_object()) fail(mpath + ": not a JSON object; " + kSetContents);
  if (!manifest_.contains("format_version")) {
    fail(mpath + ": no format_version; this build reads format version " +
         std::to_string(kFormatVersion) + "; regenerate the set with hypercube gen");
  }
  const nlohmann::json& fv = manifest_["format_version"];
  if (!fv.is_number_integer() || fv.get<int64_t>() != kFormatVersion) {
    fail(mpath + ": format version " + fv.dump() + " is not supported: this build reads " +
         std::to_string(kFormatVersion) + "; regenerate the set with hypercube gen");
  }
  if (!manifest_.contains("files") || !manifest_["files"].is_object()) {
    fail(mpath +
         ": no \"files\" object listing the streams; regenerate the set with hypercube gen");
  }
  std::set<std::string> listed = {"manifest.json"};
  for (const auto& [name, entry] : manifest_["files"].items()) {
    const std::string key = mpath + ": files." + name;
    if (!entry.is_object()) fail(key + ": expected an object");
    if (!entry.contains("file") || !entry["file"].is_string() ||
        !plain_file_name(entry["file"].get<std::string>())) {
      fail(key + ".file: expected a file name inside the set's folder");
    }
    if (!entry.contains("sha256") || !entry["sha256"].is_string() ||
        !is_sha256_hex(entry["sha256"].get<std::string>())) {
      fail(key + ".sha256: expected 64 lowercase hex digits");
    }
    if (!entry.contains("rows") || !entry["rows"].is_number_unsigned()) {
      fail(key + ".rows: expected a non-negative integer");
    }
    if (!entry.contains("columns") || !entry["columns"].is_array() || entry["columns"].empty() ||
        !std::all_of(entry["columns"].begin(), entry["columns"].end(),
                     [](const nlohmann::json& c) { return c.is_string(); })) {
      fail(key + ".columns: expected a non-empty array of column names");
    }
    const std::string file = entry["file"].get<std::string>();
    if (!listed.insert(file).second) fail(key + ".file: " + file + " is listed twice");
    const std::string path = dir_ + "/" + file;
    if (!fs::exists(fs::symlink_status(path, ec))) {
      fail(path + " is listed in manifest.json but missing; restore it or regenerate the set " +
           "with hypercube gen");
    }
    const std::string got = sha256_file(path);
    const std::string want = entry["sha256"].get<std::string>();
    if (got != want) {
      fail(path + " was changed after generation: sha256 " + got + " expected " + want +
           "; restore the file or regenerate the set with hypercube gen");
    }
  }
  check_manifest_numbers(manifest_, mpath);
  std::vector<std::string> extra;
  for (const fs::directory_entry& de : fs::directory_iterator(dir_, ec)) {
    const std::string f = de.path().filename().string();
    if (!listed.count(f)) extra.push_back(f);
  }
  std::sort(extra.begin(), extra.end());
  for (const std::string& f : extra) {
    warnings_.push_back(dir_ + "/" + f +
                        " is an extra file: not listed in manifest.json, so not part of the set "
                        "(ignored; remove it to silence this warning)");
  }
}

bool VectorSet::has(const std::string& stream) const {
  return manifest_["files"].contains(stream);
}

std::vector<std::string> VectorSet::streams() const {
  std::vector<std::string> v;
  for (const auto& [name, entry] : manifest_["files"].items()) v.push_back(name);
  return v;
}

Table VectorSet::load(const std::string& name) const {
  if (!has(name)) {
    fail(dir_ + " has no stream '" + name + "' (its streams: " + join(streams(), ", ") + ")");
  }
  const nlohmann::json& entry = manifest_["files"][name];
  const std::string path = dir_ + "/" + entry["file"].get<std::string>();
  const std::string text = read_whole(path);
  const std::string got = sha256_bytes(text);
  const std::string want = entry["sha256"].get<std::string>();
  if (got != want) {
    fail(path + " was changed after generation: sha256 " + got + " expected " + want +
         "; restore the file or regenerate the set with hypercube gen");
  }
  Table t = parse_csv(text, path);
  const std::vector<std::string> cols = entry["columns"].get<std::vector<std::string>>();
  if (t.columns != cols) {
    fail(path + ":1:1: header '" + join(t.columns, ",") + "' differs from the columns in " +
         "manifest.json ('" + join(cols, ",") + "'); regenerate the set with hypercube gen");
  }
  const uint64_t rows = entry["rows"].get<uint64_t>();
  if (t.rows() != rows) {
    fail(path + ": " + std::to_string(t.rows()) + " rows, manifest.json says " +
         std::to_string(rows) + "; regenerate the set with hypercube gen");
  }
  for (size_t c = 0; c < t.columns.size(); ++c) {
    const ColumnRange* r = column_range(name, t.columns[c]);
    if (!r) continue;
    for (size_t i = 0; i < t.rows(); ++i) {
      const int64_t v = t.at(i, c);
      if (v < r->lo || v > r->hi) {
        fail(path + ":" + std::to_string(i + 2) + " (row " + std::to_string(i + 1) + ", column '" +
             t.columns[c] + "'): " + std::to_string(v) + " is outside [" + std::to_string(r->lo) +
             ", " + std::to_string(r->hi) + "], the range of a " + r->meaning +
             "; regenerate the set with hypercube gen");
      }
    }
  }
  return t;
}

// ---------------------------------------------------------------------------------------------
// Checksums and parsing
// ---------------------------------------------------------------------------------------------

std::string sha256_file(const std::string& path) {
  sim::InputFile in;
  try {
    in = sim::open_input_file(path, "vector set file");
  } catch (const sim::InputFileError& e) {
    fail(e.what());
  }
  std::vector<char> buf(1 << 16);
  try {
    Sha256 h(path);
    for (;;) {
      const ssize_t n = ::read(in.fd, buf.data(), buf.size());
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) fail("cannot read " + path + ": " + errno_text(errno));
      if (n == 0) break;
      h.update(buf.data(), static_cast<size_t>(n));
    }
    ::close(in.fd);
    return h.hex();
  } catch (...) {
    ::close(in.fd);
    throw;
  }
}

std::string sha256_bytes(const std::string& bytes) {
  Sha256 h("a byte string");
  h.update(bytes.data(), bytes.size());
  return h.hex();
}

namespace {

struct CsvContext {
  const std::string& origin;
  const std::vector<std::string>& columns;
  [[noreturn]] void error(size_t line, size_t col, size_t column_index,
                          const std::string& what) const {
    std::string m = origin + ":" + std::to_string(line) + ":" + std::to_string(col);
    if (column_index < columns.size()) m += " (column '" + columns[column_index] + "')";
    fail(m + ": " + what);
  }
};

const char* const kTruncated =
    "truncated: the last line has no line end (the file was cut short); regenerate the set";

}  // namespace

Table parse_csv(const std::string& text, const std::string& origin) {
  Table t;
  const char* const b = text.data();
  const char* const e = b + text.size();
  if (text.empty()) {
    fail(origin + ": empty file; expected a header row of column names, then integer rows");
  }
  const char* nl = static_cast<const char*>(std::memchr(b, '\n', text.size()));
  if (!nl) fail(origin + ":1:1: " + kTruncated);
  // Header.
  for (const char* p = b; p <= nl;) {
    const char* q = p;
    while (q < nl && *q != ',') ++q;
    const std::string name(p, q);
    const size_t col = static_cast<size_t>(p - b) + 1;
    if (name.empty()) {
      fail(origin + ":1:" + std::to_string(col) + ": empty column name in the header");
    }
    if (!std::all_of(name.begin(), name.end(), valid_name_char)) {
      const bool cr = name.back() == '\r';
      fail(origin + ":1:" + std::to_string(col) + ": column name '" + shown(p, q) + "' is " +
           (cr ? "followed by '\\r': line ends must be '\\n' alone"
               : "not allowed (letters, digits and '_' only)"));
    }
    if (std::find(t.columns.begin(), t.columns.end(), name) != t.columns.end()) {
      fail(origin + ":1:" + std::to_string(col) + ": column '" + name + "' appears twice");
    }
    t.columns.push_back(name);
    p = q + 1;
  }
  const size_t nc = t.columns.size();
  const CsvContext ctx{origin, t.columns};
  {
    const size_t lines = static_cast<size_t>(std::count(nl + 1, e, '\n'));
    t.data.reserve(std::min(lines * nc, text.size() / 2 + 1));
  }
  const char* p = nl + 1;
  size_t line = 2;
  while (p < e) {
    const char* const ls = p;
    if (*p == '\n') ctx.error(line, 1, nc, "empty line; every line is a row of integers");
    for (size_t c = 0; c < nc; ++c) {
      const char* const f0 = p;
      while (p < e && *p != ',' && *p != '\n') ++p;
      const size_t col = static_cast<size_t>(f0 - ls) + 1;
      if (p == e) ctx.error(line, static_cast<size_t>(p - ls) + 1, nc, kTruncated);
      if (f0 == p) ctx.error(line, col, c, "empty field; expected an integer");
      int64_t v = 0;
      const auto r = std::from_chars(f0, p, v);
      if (r.ec == std::errc::result_out_of_range && r.ptr == p) {
        ctx.error(line, col, c, "'" + shown(f0, p) + "' does not fit in a 64-bit signed integer");
      }
      if (r.ec != std::errc() || r.ptr != p) {
        const bool cr = p[-1] == '\r';
        ctx.error(line, col, c,
                  "'" + shown(f0, p) + "' is not an integer" +
                      (cr ? " (line ends must be '\\n' alone, not '\\r\\n')"
                          : " (an optional '-' and digits, no spaces)"));
      }
      t.data.push_back(v);
      if (c + 1 < nc) {
        if (*p == '\n') {
          ctx.error(line, static_cast<size_t>(p - ls) + 1, c + 1,
                    "the row ends after " + std::to_string(c + 1) + " fields; expected " +
                        std::to_string(nc));
        }
      } else if (*p == ',') {
        size_t n = nc;
        for (const char* q = p; q < e && *q != '\n'; ++q) n += *q == ',';
        ctx.error(line, static_cast<size_t>(p - ls) + 1, nc,
                  "the row has " + std::to_string(n) + " fields; expected " + std::to_string(nc));
      }
      ++p;  // the ',' or '\n'
    }
    ++line;
  }
  return t;
}

}  // namespace hc::vec
