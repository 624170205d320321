// The frame log of a HIL run (hil/report): per set, a CSV of every block sent, one line per
// FrameRecord, written under its final name line by line and flushed after every line, so it is
// readable at any time and a crash keeps every frame logged so far. `hypercube analyze` reads it
// back.
#ifndef HC_HIL_REPORT_FRAME_LOG_HPP
#define HC_HIL_REPORT_FRAME_LOG_HPP

#include <cstddef>
#include <cstdio>
#include <string>
#include <vector>

#include "hil/hil_result.hpp"

namespace hc::hil::report {

// Columns: frame_log_columns(). A lost frame has received = 0, its lost_reason (quoted when it
// holds a comma, quote or line break) and empty board fields.
class FrameLog {
 public:
  // Creates (truncates) `path` and writes the header line. Throws std::runtime_error naming the
  // path if it cannot be created.
  explicit FrameLog(const std::string& path);
  ~FrameLog();
  FrameLog(const FrameLog&) = delete;
  FrameLog& operator=(const FrameLog&) = delete;

  // Appends one line and flushes it. Throws std::runtime_error if the write fails (disk full)
  // or the log was closed.
  void add(const FrameRecord& rec);
  void close();
  size_t lines() const { return lines_; }  // frames written (header not counted)
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::FILE* f_ = nullptr;
  size_t lines_ = 0;
};

// Where a set's frame log goes: out_dir/<set>_<mode>/frames.csv, beside its plots (the folder is
// created). The HTML report links a set's frame log from its section when it is there, or at
// out_dir/<set>_<mode>.frames.csv.
std::string frame_log_path(const std::string& out_dir, const SetResult& r);

// The header line's columns, in order.
std::vector<std::string> frame_log_columns();
// A frame log read back (`hypercube analyze LOG --set SET`): one record per line, the board's
// fields of received frames (frame_index, heading, per carrier flags, sums, X, Y). Throws
// std::invalid_argument "origin:line: ..." for a header that is not the frame log's, a wrong
// field count or a field that is not an integer in its range.
std::vector<FrameRecord> parse_frame_log(const std::string& text, const std::string& origin);
// One CSV line (without the line end) for a record.
std::string frame_log_line(const FrameRecord& rec);

}  // namespace hc::hil::report

#endif  // HC_HIL_REPORT_FRAME_LOG_HPP
