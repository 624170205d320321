#include "tools/plot.hpp"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace hc::tools {

void write_file_atomic(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f)
      throw std::runtime_error("cannot write " + tmp + ": check the folder exists and is writable");
    f << text;
    f.flush();
    if (!f) throw std::runtime_error("write failed for " + tmp + " (disk full?)");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw std::runtime_error("cannot rename " + tmp + " to " + path);
  }
}

std::string gnuplot_png(const std::string& png, const std::string& script) {
  const std::string gp = png + ".gp";
  const std::string tmp_png = png + ".tmp.png";
  write_file_atomic(gp,
                    "set terminal pngcairo size 1000,700 enhanced font 'DejaVu Sans,10'\n"
                    "set output '" +
                        tmp_png + "'\n" + script + "\nunset output\n");
  const std::string cmd = "timeout 30 gnuplot '" + gp + "' 2>'" + png + ".log'";
  const int rc = std::system(cmd.c_str());
  std::error_code ec;
  if (rc != 0 || !std::filesystem::exists(tmp_png)) {
    std::filesystem::remove(tmp_png, ec);
    return "gnuplot failed on " + gp + " (see " + png + ".log); install it with tools/setup.sh";
  }
  std::filesystem::rename(tmp_png, png, ec);
  if (ec) return "cannot rename " + tmp_png + " to " + png;
  std::filesystem::remove(png + ".log", ec);
  return "";
}

}  // namespace hc::tools
