// Recording: the file `hypercube record` writes, one line per FRAME as it arrives
// (docs/recording.md). Comma-separated text that numpy.loadtxt/genfromtxt read as it is: the
// header first, then '#' comment lines (what was recorded, from which board), the frames, and a
// last comment line, the end line, saying whether the recording ended cleanly. Each line goes
// to the file with one write(2) as soon as it is formatted, so a kill, a crash or a lost link
// leave every line received before it complete (the OS has it), and a missing end line says
// the recorder itself did not finish.
#ifndef HC_HIL_RECORDING_HPP
#define HC_HIL_RECORDING_HPP

#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "firmware/core/protocol.hpp"
#include "hil/session.hpp"
#include "sim/mocap.hpp"

namespace hc::hil {

class RecordingError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The header's column names, in order (docs/recording.md describes each).
const std::vector<std::string>& recording_columns();

// How a recording ended: the end line's first word.
enum class RecordingEnd {
  Clean,        // "clean": the time asked for, or stopped by the user (SIGINT/SIGTERM)
  Interrupted,  // "interrupted": stopped by a signal before --seconds ran out
  BoardSilent,  // "board-silent": no FRAME within the silence limit
  LinkLost,     // "link-lost": the port went away (cable unplugged, board reset)
};
const char* recording_end_word(RecordingEnd e);

struct RecordingSummary {
  uint64_t frames = 0;          // lines written
  uint64_t frames_missing = 0;  // gaps in frame_index (frames the link lost)
  uint64_t out_of_order = 0;    // frame_index not after the previous one
  double board_s = 0;           // board clock from the first frame to the last
  double host_s = 0;            // host receive time from the first frame to the last
};

class RecordingWriter {
 public:
  // Creates `path` (refuses an existing file: a recording is never overwritten) and writes the
  // header and one "# key: value" line per meta entry. Throws RecordingError naming the path.
  RecordingWriter(const std::string& path,
                  const std::vector<std::pair<std::string, std::string>>& meta);
  ~RecordingWriter();
  RecordingWriter(const RecordingWriter&) = delete;
  RecordingWriter& operator=(const RecordingWriter&) = delete;

  // One frame: its host receive time (seconds since the session started) and the link's
  // counters when it was received.
  void write(const proto::FrameMsg& f, double host_t_s, const LinkCounters& link);
  // The end line: "# end: WORD, N frames, ..., REASON"; then fsync and close.
  void finish(RecordingEnd end, const std::string& reason);

  const RecordingSummary& summary() const { return sum_; }
  const std::string& path() const { return path_; }

 private:
  void put(const std::string& line);

  std::string path_;
  int fd_ = -1;
  RecordingSummary sum_;
  bool started_ = false;
  uint32_t last_index_ = 0, last_stamp_us_ = 0;
  uint64_t board_us_ = 0;  // unwrapped board clock since the first frame
  double host_first_s_ = 0;
};

// The data line of a frame, without the newline (what write() appends): exposed for tests.
std::string recording_line(const proto::FrameMsg& f, double host_t_s, uint64_t board_us,
                           const LinkCounters& link);

// A recording read back: its frames as calibration and analysis use them (sim/mocap.hpp), the
// "# key: value" metadata and the end line's text after "# end: " ("" when there is none: the
// recorder was killed or crashed, and the frames are those written until then).
struct RecordingRead {
  std::vector<std::pair<std::string, std::string>> meta;
  std::vector<sim::SensorFrame> frames;
  std::string end;
};
// Throws RecordingError "origin:line: ..." for another header, a wrong field count, a field that
// is not an integer of its column's range (t_s: a decimal >= 0, increasing), or no frame.
RecordingRead parse_recording(const std::string& text, const std::string& origin);

}  // namespace hc::hil

#endif  // HC_HIL_RECORDING_HPP
