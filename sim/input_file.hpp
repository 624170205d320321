// The one way the host reads a file a user hands it: scenarios, waypoints, calibration files,
// vector-set manifests and CSVs, recorded runs. Every reader goes through here, so each refuses
// the same things with the same words (docs/vectors.md, "Input files"):
//   - anything but a regular file: a named pipe would block the reader forever, a device or a
//     socket never ends;
//   - a file over kMaxInputBytes: files are read whole and parsed in memory (a CSV takes several
//     times its size once parsed), so a 2 GB file would take most of the machine's memory.
#ifndef HC_SIM_INPUT_FILE_HPP
#define HC_SIM_INPUT_FILE_HPP

#include <cstdint>
#include <stdexcept>
#include <string>

namespace hc::sim {

// 256 MiB: more than 3 times the largest file `hypercube gen` writes (lockin.csv of a 600 s
// scenario, about 73 MB) and 12 hours of a 100 Hz recorded run.
inline constexpr uint64_t kMaxInputBytes = uint64_t{256} << 20;

// The message names the file and what is wrong with it; each reader rethrows it as its own
// error type.
class InputFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Opens `path` for reading and checks it is a regular file of at most `max_bytes`. Returns the
// file descriptor (the caller closes it) and its size. `what` names the file's role in messages
// ("scenario file", "waypoint file"): "<path>: <what> is a named pipe, not a regular file ...".
struct InputFile {
  int fd = -1;
  uint64_t size = 0;
};
InputFile open_input_file(const std::string& path, const std::string& what,
                          uint64_t max_bytes = kMaxInputBytes);

// The whole file, checked as above (and again while reading: a file that grows past the limit).
std::string read_input_file(const std::string& path, const std::string& what,
                            uint64_t max_bytes = kMaxInputBytes);

}  // namespace hc::sim

#endif  // HC_SIM_INPUT_FILE_HPP
