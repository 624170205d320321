#include "hil/report/frame_log.hpp"

#include <algorithm>
#include <charconv>
#include <cstdint>
#include <filesystem>
#include <sstream>
#include <stdexcept>

#include "hil/frame_csv.hpp"
#include "hil/report/text.hpp"

namespace fs = std::filesystem;

namespace hc::hil::report {

namespace {

// A CSV field, quoted (RFC 4180) when it holds a comma, a quote or a line break.
std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\r\n") == std::string::npos) return s;
  std::string o = "\"";
  for (const char ch : s) {
    if (ch == '"') o += '"';
    o += ch;
  }
  return o + "\"";
}

}  // namespace

std::vector<std::string> frame_log_columns() {
  std::vector<std::string> c = {"frame_index", "received", "exact", "lost_reason",
                                "host_arrival_s"};
  for (std::string& f : frame_csv_columns(false)) c.push_back(std::move(f));
  return c;
}

std::string frame_log_line(const FrameRecord& rec) {
  std::string s = std::to_string(rec.frame_index) + "," + (rec.received ? "1" : "0") + "," +
                  (rec.received && rec.exact ? "1" : "0") + "," + csv_field(rec.lost_reason) + ",";
  if (!rec.received) {
    // host_arrival_s and every board field empty.
    s += std::string(frame_csv_columns(false).size(), ',');
    return s;
  }
  s += fmt("%.6f", rec.host_arrival_s);
  append_frame_csv(s, rec.board, false);
  return s;
}

namespace {

// One CSV line split at commas outside double quotes ("" inside quotes is a quote).
std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> f(1);
  bool quoted = false;
  for (size_t i = 0; i < line.size(); ++i) {
    const char ch = line[i];
    if (quoted) {
      if (ch == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        f.back() += '"';
        ++i;
      } else if (ch == '"') {
        quoted = false;
      } else {
        f.back() += ch;
      }
    } else if (ch == '"') {
      quoted = true;
    } else if (ch == ',') {
      f.emplace_back();
    } else {
      f.back() += ch;
    }
  }
  return f;
}

}  // namespace

std::vector<FrameRecord> parse_frame_log(const std::string& text, const std::string& origin) {
  const std::vector<std::string> cols = frame_log_columns();
  auto col = [&](const std::string& name) {
    return static_cast<size_t>(std::find(cols.begin(), cols.end(), name) - cols.begin());
  };
  std::vector<FrameRecord> out;
  std::istringstream in(text);
  std::string line;
  size_t line_no = 0;
  bool header = false;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    const std::vector<std::string> f = split_csv_line(line);
    const std::string at = origin + ":" + std::to_string(line_no) + ": ";
    if (!header) {
      if (f != cols)
        throw std::invalid_argument(at + "not a frame log of `hypercube hil` (its header is " +
                                    line.substr(0, 60) + "...)");
      header = true;
      continue;
    }
    if (f.size() != cols.size())
      throw std::invalid_argument(at + std::to_string(f.size()) + " fields, the header has " +
                                  std::to_string(cols.size()));
    auto num = [&](size_t c, int64_t lo, int64_t hi) {
      int64_t v = 0;
      const char* b = f[c].data();
      const char* e = b + f[c].size();
      const auto r = std::from_chars(b, e, v);
      if (f[c].empty() || r.ec != std::errc() || r.ptr != e || v < lo || v > hi)
        throw std::invalid_argument(at + "column " + std::to_string(c + 1) + " '" + cols[c] +
                                    "': '" + f[c] + "' is not an integer in [" +
                                    std::to_string(lo) + ", " + std::to_string(hi) + "]");
      return v;
    };
    FrameRecord r;
    r.frame_index = static_cast<uint32_t>(num(0, 0, UINT32_MAX));
    r.received = num(1, 0, 1) == 1;
    r.lost_reason = f[3];
    if (r.received) {
      r.exact = num(2, 0, 1) == 1;
      r.board.timestamp_us = static_cast<uint32_t>(num(col("timestamp_us"), 0, UINT32_MAX));
      r.board.heading_turns = static_cast<uint32_t>(num(col("heading_turns"), 0, UINT32_MAX));
      for (int k = 0; k < fw::kCarriers; ++k) {
        const std::string p = "c" + std::to_string(k) + "_";
        auto& c = r.board.carrier[k];
        c.flags = static_cast<uint8_t>(num(col(p + "flags"), 0, 255));
        c.s_phi_q29 = static_cast<int32_t>(num(col(p + "s_phi_q29"), INT32_MIN, INT32_MAX));
        c.s_psi_q29 = static_cast<int32_t>(num(col(p + "s_psi_q29"), INT32_MIN, INT32_MAX));
        c.x_um = static_cast<int32_t>(num(col(p + "x_um"), INT32_MIN, INT32_MAX));
        c.y_um = static_cast<int32_t>(num(col(p + "y_um"), INT32_MIN, INT32_MAX));
      }
    }
    out.push_back(r);
  }
  if (!header) throw std::invalid_argument(origin + ": empty, not a frame log of `hypercube hil`");
  return out;
}

std::string frame_log_path(const std::string& out_dir, const SetResult& r) {
  const fs::path d = fs::path(out_dir) / set_folder_name(r);
  std::error_code ec;
  fs::create_directories(d, ec);
  if (ec) throw std::runtime_error("cannot create the folder " + d.string() + ": " + ec.message());
  return (d / "frames.csv").string();
}

FrameLog::FrameLog(const std::string& path) : path_(path) {
  f_ = std::fopen(path.c_str(), "w");
  if (!f_)
    throw std::runtime_error("cannot create the frame log " + path +
                             ": check the folder exists and is writable");
  std::string head;
  for (const auto& c : frame_log_columns()) head += (head.empty() ? "" : ",") + c;
  head += "\n";
  if (std::fputs(head.c_str(), f_) < 0 || std::fflush(f_) != 0)
    throw std::runtime_error("write failed for the frame log " + path + " (disk full?)");
}

FrameLog::~FrameLog() {
  close();
}

void FrameLog::add(const FrameRecord& rec) {
  if (!f_) throw std::runtime_error("frame log " + path_ + " written after close()");
  const std::string line = frame_log_line(rec) + "\n";
  if (std::fputs(line.c_str(), f_) < 0 || std::fflush(f_) != 0)
    throw std::runtime_error("write failed for the frame log " + path_ + " (disk full?)");
  ++lines_;
}

void FrameLog::close() {
  if (f_) std::fclose(f_);
  f_ = nullptr;
}

}  // namespace hc::hil::report
