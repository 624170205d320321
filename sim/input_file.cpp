#include "sim/input_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <system_error>

namespace hc::sim {

namespace {

std::string kind_of(mode_t m) {
  if (S_ISDIR(m)) return "a folder";
  if (S_ISFIFO(m)) return "a named pipe";
  if (S_ISSOCK(m)) return "a socket";
  if (S_ISCHR(m)) return "a character device";
  if (S_ISBLK(m)) return "a block device";
  return "not a plain file";
}

std::string size_text(uint64_t bytes) {
  char b[48];
  if (bytes >= (uint64_t{1} << 20))
    std::snprintf(b, sizeof b, "%.1f MiB", static_cast<double>(bytes) / 1048576.0);
  else
    std::snprintf(b, sizeof b, "%llu bytes", static_cast<unsigned long long>(bytes));
  return b;
}

[[noreturn]] void too_big(const std::string& path, const std::string& what, uint64_t size,
                          uint64_t max_bytes) {
  throw InputFileError(path + ": the " + what + " is " + size_text(size) + ", over the " +
                       size_text(max_bytes) +
                       " limit of an input file (files are read whole; docs/vectors.md): split "
                       "it or shorten the run");
}

}  // namespace

InputFile open_input_file(const std::string& path, const std::string& what, uint64_t max_bytes) {
  // O_NONBLOCK: opening a named pipe with no writer would otherwise block here, before fstat
  // could tell what it is.
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_NOCTTY | O_CLOEXEC);
  if (fd < 0) {
    const int e = errno;
    throw InputFileError(path + ": cannot open the " + what + ": " +
                         std::generic_category().message(e) +
                         (e == ENOENT ? " (check the path)" : ""));
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    const mode_t m = st.st_mode;
    ::close(fd);
    throw InputFileError(path + ": the " + what + " is " + kind_of(m) +
                         ", not a regular file; give the file itself");
  }
  const uint64_t size = static_cast<uint64_t>(st.st_size);
  if (size > max_bytes) {
    ::close(fd);
    too_big(path, what, size, max_bytes);
  }
  return {fd, size};
}

std::string read_input_file(const std::string& path, const std::string& what, uint64_t max_bytes) {
  const InputFile in = open_input_file(path, what, max_bytes);
  std::string s;
  s.reserve(static_cast<size_t>(in.size));
  char buf[1 << 16];
  for (;;) {
    const ssize_t n = ::read(in.fd, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int e = errno;
      ::close(in.fd);
      throw InputFileError(path + ": cannot read the " + what + ": " +
                           std::generic_category().message(e));
    }
    if (n == 0) break;
    s.append(buf, static_cast<size_t>(n));
    if (s.size() > max_bytes) {
      ::close(in.fd);
      too_big(path, what, s.size(), max_bytes);
    }
  }
  ::close(in.fd);
  return s;
}

}  // namespace hc::sim
