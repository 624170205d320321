// The host's one file reader (sim/input_file.hpp): a named pipe, a folder or a file over the size
// limit is refused at once with its name, by every reader that takes a user's file.
#include "sim/input_file.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "sim/calibrate.hpp"
#include "sim/scenario.hpp"
#include "sim/vector_set.hpp"

namespace fs = std::filesystem;
using namespace hc;

namespace {

class InputFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("hc_input_file_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  // A named pipe with no writer: opening it for reading in blocking mode would never return.
  std::string fifo(const std::string& name) {
    const std::string p = (dir_ / name).string();
    EXPECT_EQ(::mkfifo(p.c_str(), 0600), 0);
    return p;
  }
  fs::path dir_;
};

template <typename E, typename F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_F(InputFileTest, ReadsARegularFileWhole) {
  const std::string p = (dir_ / "a.txt").string();
  std::ofstream(p) << "t_s,x_m\n0,1\n";
  EXPECT_EQ(sim::read_input_file(p, "test file"), "t_s,x_m\n0,1\n");
}

TEST_F(InputFileTest, NamedPipeIsRefusedAtOnceNotReadForever) {
  const std::string p = fifo("pipe.toml");
  const std::string msg =
      error_of<sim::InputFileError>([&] { sim::read_input_file(p, "scenario file"); });
  EXPECT_NE(msg.find(p + ": the scenario file is a named pipe, not a regular file"),
            std::string::npos)
      << msg;
}

TEST_F(InputFileTest, FolderIsRefusedByName) {
  const std::string msg =
      error_of<sim::InputFileError>([&] { sim::read_input_file(dir_.string(), "recorded run"); });
  EXPECT_NE(msg.find("is a folder, not a regular file"), std::string::npos) << msg;
}

TEST_F(InputFileTest, FileOverTheLimitIsRefusedBeforeItIsRead) {
  const std::string p = (dir_ / "big.csv").string();
  std::ofstream(p).close();
  fs::resize_file(p, sim::kMaxInputBytes + 1);  // sparse: nothing is written
  const std::string msg =
      error_of<sim::InputFileError>([&] { sim::read_input_file(p, "recorded run"); });
  EXPECT_NE(msg.find("the recorded run is 256.0 MiB, over the 256.0 MiB limit of an input file"),
            std::string::npos)
      << msg;
  fs::resize_file(p, 5);
  EXPECT_EQ(sim::read_input_file(p, "recorded run", 5).size(), 5u);  // at the limit: read
  EXPECT_FALSE(error_of<sim::InputFileError>([&] { sim::read_input_file(p, "run", 4); }).empty());
}

TEST_F(InputFileTest, MissingFileIsNamed) {
  const std::string p = (dir_ / "none.toml").string();
  const std::string msg =
      error_of<sim::InputFileError>([&] { sim::read_input_file(p, "scenario file"); });
  EXPECT_NE(msg.find(p + ": cannot open the scenario file: No such file or directory"),
            std::string::npos)
      << msg;
}

// Every reader of a user's file goes through the helper: a pipe in place of each is refused.
TEST_F(InputFileTest, ScenarioReaderRefusesANamedPipe) {
  const std::string p = fifo("s.toml");
  const std::string msg = error_of<sim::ScenarioError>([&] { sim::load_scenario(p); });
  EXPECT_NE(msg.find("is a named pipe"), std::string::npos) << msg;
}

TEST_F(InputFileTest, WaypointReaderRefusesANamedPipe) {
  fifo("path.csv");
  const std::string toml =
      "[[led]]\nfrequency_hz = 11000\nposition_m = [0, 0, 2]\n[trajectory]\nkind = "
      "\"waypoints\"\n"
      "waypoints_csv = \"path.csv\"\n";
  const std::string msg =
      error_of<sim::ScenarioError>([&] { sim::parse_scenario(toml, (dir_ / "s.toml").string()); });
  EXPECT_NE(msg.find("path.csv' is not a regular file"), std::string::npos) << msg;
}

TEST_F(InputFileTest, CalibrationReaderRefusesANamedPipe) {
  const std::string p = fifo("cal.json");
  const std::string msg = error_of<sim::CalibrationError>([&] { sim::load_calibration_file(p); });
  EXPECT_NE(msg.find("the calibration file is a named pipe"), std::string::npos) << msg;
}

TEST_F(InputFileTest, VectorSetReaderRefusesANamedPipeManifest) {
  fs::create_directories(dir_ / "set");
  fifo("set/manifest.json");
  const std::string msg =
      error_of<vec::VectorSetError>([&] { vec::VectorSet s((dir_ / "set").string()); });
  EXPECT_NE(msg.find("manifest.json: the vector set file is a named pipe"), std::string::npos)
      << msg;
}
