#include "plot/plot.hpp"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace hc::plot {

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

namespace {

// Writes the script beside the plot (`out` + ".gp"), renders to a temporary name with the given
// terminal, time-limited, and renames: a failed or interrupted run never leaves a partial plot.
std::string gnuplot_render(const std::string& out, const std::string& terminal,
                           const std::string& script) {
  const std::string gp = out + ".gp";
  const std::string ext = std::filesystem::path(out).extension().string();
  const std::string tmp = out + ".tmp" + ext;
  write_file_atomic(gp, terminal + "\nset output '" + tmp + "'\n" + script + "\nunset output\n");
  const std::string cmd = "timeout 30 gnuplot '" + gp + "' 2>'" + out + ".log'";
  const int rc = std::system(cmd.c_str());
  std::error_code ec;
  if (rc != 0 || !std::filesystem::exists(tmp)) {
    std::filesystem::remove(tmp, ec);
    return "gnuplot failed on " + gp + " (see " + out + ".log); install it with tools/setup.sh";
  }
  std::filesystem::rename(tmp, out, ec);
  if (ec) return "cannot rename " + tmp + " to " + out;
  std::filesystem::remove(out + ".log", ec);
  return "";
}

}  // namespace

std::string gnuplot_png(const std::string& png, const std::string& script) {
  return gnuplot_render(png, "set terminal pngcairo size 1000,700 enhanced font 'DejaVu Sans,10'",
                        script);
}

std::string gnuplot_svg(const std::string& svg, const std::string& script) {
  return gnuplot_render(
      svg,
      "set terminal svg size 1000,700 dynamic enhanced font 'DejaVu Sans,10' background '#ffffff'",
      script);
}

}  // namespace hc::plot
