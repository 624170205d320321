#include "hil/recording.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cinttypes>
#include <cstdio>
#include <cstring>

namespace hc::hil {

const std::vector<std::string>& recording_columns() {
  static const std::vector<std::string> cols = [] {
    std::vector<std::string> c = {"t_s",           "host_t_s",       "frame_index", "timestamp_us",
                                  "cycles",        "fifo_level",     "mode",        "frame_flags",
                                  "heading_turns", "rx_crc",         "rx_framing",  "rx_rejected",
                                  "block_gaps",    "fifo_underruns", "tx_drops"};
    for (int k = 0; k < fw::kCarriers; ++k)
      for (const char* f : {"flags", "s_phi_q29", "s_psi_q29", "x_um", "y_um"})
        c.push_back("c" + std::to_string(k) + "_" + f);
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
  int n = std::snprintf(buf, sizeof buf,
                        "%" PRIu64 ".%06" PRIu64 ",%.6f,%" PRIu32 ",%" PRIu32 ",%" PRIu32
                        ",%u,%u,%u,%" PRIu32 ",%u,%u,%u,%u,%u,%u",
                        board_us / 1000000, board_us % 1000000, host_t_s, f.frame_index,
                        f.timestamp_us, f.cycles, unsigned{f.fifo_level}, unsigned{f.mode},
                        unsigned{f.frame_flags}, f.heading_turns, unsigned{f.rx_crc},
                        unsigned{f.rx_framing}, unsigned{f.rx_rejected}, unsigned{f.block_gaps},
                        unsigned{f.fifo_underruns}, unsigned{f.tx_drops});
  std::string line(buf, static_cast<size_t>(n));
  for (const auto& c : f.carrier) {
    n = std::snprintf(buf, sizeof buf, ",%u,%" PRId32 ",%" PRId32 ",%" PRId32 ",%" PRId32,
                      unsigned{c.flags}, c.s_phi_q29, c.s_psi_q29, c.x_um, c.y_um);
    line.append(buf, static_cast<size_t>(n));
  }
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

}  // namespace hc::hil
