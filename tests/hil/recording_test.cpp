// The recording writer and reader (hil/recording.hpp): its lines, the board clock unwrapped across
// the 32-bit timestamp's wrap, lost and repeated frames counted, a file never overwritten; read
// back with every number range-checked.
#include "hil/recording.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace hc::hil {
namespace {

std::string read(const std::string& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

std::string temp_path(const char* name) {
  const auto p = std::filesystem::temp_directory_path() /
                 (std::string("hc_recording_test_") + std::to_string(::getpid()) + name);
  std::filesystem::remove(p);
  return p.string();
}

proto::FrameMsg frame(uint32_t index, uint32_t stamp_us) {
  proto::FrameMsg f{};
  f.frame_index = index;
  f.timestamp_us = stamp_us;
  f.mode = proto::kModeLive;
  return f;
}

TEST(RecordingTest, LineHasEveryFieldOfTheFrameInHeaderOrder) {
  proto::FrameMsg f = frame(7, 4000000123u);
  f.cycles = 12218;
  f.fifo_level = 3;
  f.frame_flags = 0x24;
  f.heading_turns = 0xFFFFFFFFu;
  f.rx_crc = 1, f.rx_framing = 2, f.rx_rejected = 3, f.block_gaps = 4, f.fifo_underruns = 5,
  f.tx_drops = 65535;
  f.carrier[0] = {0x01, -536870912, 536870911, -1250000, 7};
  f.carrier[1] = {0x3F, 0, -1, 2147483647, -2147483647 - 1};
  LinkCounters c;
  c.rx.ok = 10;
  c.rx.crc = 2;
  c.rx.truncated = 1;
  c.board_seq_missing = 4;
  c.bytes_received = 5000000000ull;
  const std::string line = recording_line(f, 1.25, 70000001, c);
  EXPECT_EQ(line,
            "70.000001,1.250000,7,4000000123,12218,3,1,36,4294967295,1,2,3,4,5,65535,"
            "1,-536870912,536870911,-1250000,7,63,0,-1,2147483647,-2147483648,10,3,4,5000000000");
  size_t fields = 1;
  for (char ch : line) fields += ch == ',';
  EXPECT_EQ(fields, recording_columns().size());
}

TEST(RecordingTest, BoardClockUnwrapsAcrossTheTimestampWrapAndCountsLostFrames) {
  const std::string p = temp_path("wrap.csv");
  {
    RecordingWriter w(p, {{"board", "test"}});
    w.write(frame(0, 4294960000u), 0.0, {});
    w.write(frame(1, 2704u), 0.01, {});   // 10 000 us later, across 2^32
    w.write(frame(4, 32704u), 0.04, {});  // frames 2 and 3 lost
    w.write(frame(4, 32704u), 0.05, {});  // a repeat
    EXPECT_EQ(w.summary().frames, 4u);
    EXPECT_EQ(w.summary().frames_missing, 2u);
    EXPECT_EQ(w.summary().out_of_order, 1u);
    EXPECT_DOUBLE_EQ(w.summary().board_s, 0.04);
    w.finish(RecordingEnd::Clean, "");
  }
  const std::string text = read(p);
  EXPECT_NE(text.find("\n# board: test\n0.000000,"), std::string::npos);
  EXPECT_NE(text.find("\n0.010000,0.010000,1,2704,"), std::string::npos);
  EXPECT_NE(text.find("\n0.040000,0.040000,4,32704,"), std::string::npos);
  EXPECT_NE(text.find("\n# end: clean, 4 frames, 2 missing, 1 out of order, board 0.040000 s, "
                      "host 0.050000 s\n"),
            std::string::npos);
  EXPECT_EQ(text.substr(0, 4), "t_s,");
  std::filesystem::remove(p);
}

TEST(RecordingTest, WithoutFinishEveryWrittenLineIsInTheFileAndNoEndLine) {
  const std::string p = temp_path("open.csv");
  RecordingWriter w(p, {});
  w.write(frame(0, 100), 0.0, {});
  w.write(frame(1, 10100), 0.01, {});
  const std::string text = read(p);  // read while the writer is still open: nothing buffered
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 3);
  EXPECT_EQ(text.find("# end"), std::string::npos);
  std::filesystem::remove(p);
}

TEST(RecordingTest, ExistingFileIsNeverOverwritten) {
  const std::string p = temp_path("exists.csv");
  { std::ofstream(p) << "precious\n"; }
  try {
    RecordingWriter w(p, {});
    FAIL() << "no error";
  } catch (const RecordingError& e) {
    EXPECT_NE(std::string(e.what()).find("never overwritten"), std::string::npos) << e.what();
  }
  EXPECT_EQ(read(p), "precious\n");
  std::filesystem::remove(p);
}

}  // namespace
TEST(RecordingTest, ReadBackGivesEveryFrameTheMetadataAndTheEndLineOrNoneWhenKilled) {
  const std::string p = temp_path("readback.csv");
  proto::FrameMsg f = frame(0, 1000);
  f.heading_turns = 123456789u;
  f.carrier[0].flags = 0;
  f.carrier[0].s_phi_q29 = -536870912;  // -1: the ratio's end of range
  f.carrier[0].s_psi_q29 = 12345;
  f.carrier[0].x_um = -300000;
  f.carrier[0].y_um = 200000;
  f.carrier[1].flags = 11;
  {
    RecordingWriter w(p, {{"board", "test"}});
    w.write(f, 0.5, LinkCounters{});
    proto::FrameMsg g = frame(1, 11000);
    w.write(g, 0.51, LinkCounters{});
    const RecordingRead killed = parse_recording(read(p), p);  // no end line yet
    EXPECT_EQ(killed.frames.size(), 2u);
    EXPECT_EQ(killed.end, "");
    w.finish(RecordingEnd::Clean, "");
  }
  const RecordingRead r = parse_recording(read(p), p);
  ASSERT_EQ(r.frames.size(), 2u);
  EXPECT_EQ(r.meta.at(0).first, "board");
  EXPECT_EQ(r.end.rfind("clean, 2 frames", 0), 0u);
  EXPECT_EQ(r.frames[0].t_s, 0.0);
  EXPECT_EQ(r.frames[1].t_s, 0.01);
  EXPECT_EQ(r.frames[1].frame_index, 1u);
  EXPECT_EQ(r.frames[0].heading_turns, 123456789u);
  EXPECT_EQ(r.frames[0].s_phi_q29[0], -536870912);
  EXPECT_EQ(r.frames[0].s_psi_q29[0], 12345);
  EXPECT_EQ(r.frames[0].x_um[0], -300000);
  EXPECT_EQ(r.frames[0].y_um[0], 200000);
  EXPECT_EQ(r.frames[0].flags[1], 11);
  std::filesystem::remove(p);
}

TEST(RecordingTest, ReadBackRefusesAnotherHeaderAndNumbersOutOfTheirColumnsRange) {
  std::string header;
  for (const auto& c : recording_columns()) header += (header.empty() ? "" : ",") + c;
  const std::string line = recording_line(frame(0, 0), 0.0, 0, LinkCounters{});
  auto error = [](const std::string& text) {
    try {
      parse_recording(text, "r.csv");
    } catch (const RecordingError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(error("t_s,x_m\n").find("r.csv:1: not a recording"), std::string::npos);
  EXPECT_NE(error(header + "\n").find("holds no frame"), std::string::npos);
  // c0_s_phi_q29 beyond +-2^29 (a ratio above 1), c0_flags above 255, a negative frame index.
  auto with = [&](const std::string& col, const std::string& v) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    const auto& cols = recording_columns();
    f[static_cast<size_t>(std::find(cols.begin(), cols.end(), col) - cols.begin())] = v;
    std::string out;
    for (const auto& x : f) out += (out.empty() ? "" : ",") + x;
    return header + "\n" + out + "\n";
  };
  EXPECT_NE(error(with("c0_s_phi_q29", "536870913")).find("r.csv:2: column 'c0_s_phi_q29'"),
            std::string::npos);
  EXPECT_NE(error(with("c0_flags", "256")).find("column 'c0_flags'"), std::string::npos);
  EXPECT_NE(error(with("frame_index", "-1")).find("column 'frame_index'"), std::string::npos);
  EXPECT_NE(error(with("t_s", "nan")).find("column 't_s'"), std::string::npos);
  EXPECT_NE(error(header + "\n" + line + ",9\n").find("fields, the header has"), std::string::npos);
}

}  // namespace hc::hil
