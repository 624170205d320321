#include "hil/recording.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "hil/frame_csv.hpp"
#include "sim/text_fields.hpp"

namespace hc::hil {

const std::vector<std::string>& recording_columns() {
  static const std::vector<std::string> cols = [] {
    std::vector<std::string> c = {"t_s", "host_t_s"};
    for (std::string& f : frame_csv_columns(true)) c.push_back(std::move(f));
    for (const char* f : {"host_rx_ok", "host_rx_dropped", "host_seq_missing", "host_bytes"})
      c.push_back(f);
    return c;
  }();
  return cols;
}

const char* recording_end_word(RecordingEnd e) {
  switch (e) {
    case RecordingEnd::Clean:
      return "clean";
    case RecordingEnd::Interrupted:
      return "interrupted";
    case RecordingEnd::BoardSilent:
      return "board-silent";
    case RecordingEnd::LinkLost:
      return "link-lost";
  }
  return "?";
}

std::string recording_line(const proto::FrameMsg& f, double host_t_s, uint64_t board_us,
                           const LinkCounters& link) {
  char buf[640];
  int n = std::snprintf(buf, sizeof buf, "%" PRIu64 ".%06" PRIu64 ",%.6f", board_us / 1000000,
                        board_us % 1000000, host_t_s);
  std::string line(buf, static_cast<size_t>(n));
  append_frame_csv(line, f, true);
  n = std::snprintf(buf, sizeof buf, ",%" PRIu32 ",%" PRIu32 ",%" PRIu32 ",%" PRIu64, link.rx.ok,
                    link.rx_dropped(), link.board_seq_missing, link.bytes_received);
  line.append(buf, static_cast<size_t>(n));
  return line;
}

RecordingWriter::RecordingWriter(const std::string& path,
                                 const std::vector<std::pair<std::string, std::string>>& meta)
    : path_(path) {
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd_ < 0)
    throw RecordingError(
        path + ": cannot create the recording (" + std::strerror(errno) +
        (errno == EEXIST ? ": a recording is never overwritten, give another name" : "") + ")");
  std::string header;
  for (const auto& c : recording_columns()) header += (header.empty() ? "" : ",") + c;
  put(header);
  for (const auto& [k, v] : meta) put("# " + k + ": " + v);
}

RecordingWriter::~RecordingWriter() {
  if (fd_ >= 0) ::close(fd_);
}

void RecordingWriter::put(const std::string& line) {
  const std::string s = line + "\n";
  // One write(2) per line: what a kill leaves behind is whole lines only.
  size_t done = 0;
  while (done < s.size()) {
    const ssize_t w = ::write(fd_, s.data() + done, s.size() - done);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0)
      throw RecordingError(path_ + ": write failed (" + std::strerror(errno) +
                           "): the recording holds the frames before it");
    done += static_cast<size_t>(w);
  }
}

void RecordingWriter::write(const proto::FrameMsg& f, double host_t_s, const LinkCounters& link) {
  if (!started_) {
    started_ = true;
    host_first_s_ = host_t_s;
  } else {
    // uint32 differences: the board's clock and index wrap, their steps do not.
    board_us_ += static_cast<uint32_t>(f.timestamp_us - last_stamp_us_);
    const uint32_t step = f.frame_index - last_index_;
    if (step == 0 || step > UINT32_C(0x7FFFFFFF))
      ++sum_.out_of_order;
    else
      sum_.frames_missing += step - 1;
  }
  last_stamp_us_ = f.timestamp_us;
  last_index_ = f.frame_index;
  put(recording_line(f, host_t_s, board_us_, link));
  ++sum_.frames;
  sum_.board_s = static_cast<double>(board_us_) / 1e6;
  sum_.host_s = host_t_s - host_first_s_;
}

void RecordingWriter::finish(RecordingEnd end, const std::string& reason) {
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "# end: %s, %" PRIu64 " frames, %" PRIu64 " missing, %" PRIu64
                " out of order, board %.6f s, host %.6f s",
                recording_end_word(end), sum_.frames, sum_.frames_missing, sum_.out_of_order,
                sum_.board_s, sum_.host_s);
  put(std::string(buf) + (reason.empty() ? "" : ", " + reason));
  ::fsync(fd_);
  ::close(fd_);
  fd_ = -1;
}

RecordingRead parse_recording(const std::string& text, const std::string& origin) {
  const auto& cols = recording_columns();
  RecordingRead r;
  std::string header;
  for (const auto& c : cols) header += (header.empty() ? "" : ",") + c;
  size_t a = 0, line = 0;
  bool have_header = false;
  auto col = [&](const std::string& name) {
    return static_cast<size_t>(std::find(cols.begin(), cols.end(), name) - cols.begin());
  };
  const size_t c_t = col("t_s"), c_idx = col("frame_index"), c_head = col("heading_turns");
  while (a < text.size()) {
    size_t b = text.find('\n', a);
    if (b == std::string::npos) b = text.size();
    std::string l = text.substr(a, b - a);
    a = b + 1;
    ++line;
    if (!l.empty() && l.back() == '\r') l.pop_back();
    const std::string at = origin + ":" + std::to_string(line);
    if (!have_header) {
      if (l != header)
        throw RecordingError(at + ": not a recording of `hypercube record` (its header is " +
                             cols[0] + "," + cols[1] + ",..., docs/recording.md)");
      have_header = true;
      continue;
    }
    if (l.rfind("# end: ", 0) == 0) {
      r.end = l.substr(7);
      continue;
    }
    if (l.rfind("# ", 0) == 0) {
      const size_t colon = l.find(": ");
      if (colon != std::string::npos)
        r.meta.emplace_back(l.substr(2, colon - 2), l.substr(colon + 2));
      continue;
    }
    if (sim::trim_field(l).empty()) continue;
    const std::vector<std::string> f = sim::split_fields(l);
    if (f.size() != cols.size())
      throw RecordingError(at + ": " + std::to_string(f.size()) + " fields, the header has " +
                           std::to_string(cols.size()));
    auto integer = [&](size_t c, int64_t lo, int64_t hi) {
      int64_t v = 0;
      const char* e = f[c].data() + f[c].size();
      const auto res = std::from_chars(f[c].data(), e, v);
      if (res.ec != std::errc() || res.ptr != e || v < lo || v > hi)
        throw RecordingError(at + ": column '" + cols[c] + "': '" + f[c] +
                             "' is not an integer in [" + std::to_string(lo) + ", " +
                             std::to_string(hi) + "]");
      return v;
    };
    sim::SensorFrame fr;
    const auto t = sim::parse_decimal(f[c_t]);
    if (!t || !std::isfinite(*t) || *t < 0 || *t > 1e9)
      throw RecordingError(at + ": column 't_s': '" + f[c_t] + "' is not a time in seconds >= 0");
    if (!r.frames.empty() && !(*t > r.frames.back().t_s))
      throw RecordingError(at + ": t_s " + f[c_t] + " does not increase");
    fr.t_s = *t;
    fr.frame_index = static_cast<uint32_t>(integer(c_idx, 0, UINT32_MAX));
    fr.heading_turns = static_cast<uint32_t>(integer(c_head, 0, UINT32_MAX));
    for (size_t k = 0; k < 2; ++k) {
      const std::string p = "c" + std::to_string(k) + "_";
      fr.flags[k] = static_cast<uint8_t>(integer(col(p + "flags"), 0, 255));
      fr.s_phi_q29[k] =
          static_cast<int32_t>(integer(col(p + "s_phi_q29"), -fw::kRatioOne, fw::kRatioOne));
      fr.s_psi_q29[k] =
          static_cast<int32_t>(integer(col(p + "s_psi_q29"), -fw::kRatioOne, fw::kRatioOne));
      fr.x_um[k] = static_cast<int32_t>(integer(col(p + "x_um"), INT32_MIN, INT32_MAX));
      fr.y_um[k] = static_cast<int32_t>(integer(col(p + "y_um"), INT32_MIN, INT32_MAX));
    }
    r.frames.push_back(fr);
  }
  if (!have_header) throw RecordingError(origin + ": empty file, not a recording");
  if (r.frames.empty()) throw RecordingError(origin + ": the recording holds no frame");
  return r;
}

}  // namespace hc::hil
