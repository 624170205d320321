// hil/frame_csv: the FRAME columns the recording and the frame log write, and their values.
#include "hil/frame_csv.hpp"

#include <gtest/gtest.h>

#include <algorithm>

namespace {

using namespace hc;
using namespace hc::hil;

TEST(FrameCsvTest, ColumnsAreTheProtocolsFrameFieldsThenEachCarriersInOrder) {
  const std::vector<std::string> head = {
      "frame_index", "timestamp_us",   "cycles",  "fifo_level", "mode",
      "frame_flags", "heading_turns",  "rx_crc",  "rx_framing", "rx_rejected",
      "block_gaps",  "fifo_underruns", "tx_drops"};
  std::vector<std::string> want = head;
  for (int k = 0; k < fw::kCarriers; ++k)
    for (const char* f : {"flags", "s_phi_q29", "s_psi_q29", "x_um", "y_um"})
      want.push_back("c" + std::to_string(k) + "_" + f);
  EXPECT_EQ(frame_csv_columns(true), want);
  want.erase(want.begin());  // the frame log writes the frame's index itself
  EXPECT_EQ(frame_csv_columns(false), want);
}

TEST(FrameCsvTest, ValuesAreDecimalOnePerColumnWithBytesAsNumbersAndNegativesSigned) {
  proto::FrameMsg f{};
  f.frame_index = 4294967295u;
  f.mode = 2;
  f.frame_flags = 200;  // a uint8_t: "200", not a character
  f.carrier[0].flags = 7;
  f.carrier[0].x_um = -2147483647 - 1;
  f.carrier[1].y_um = 1500000;
  std::string line;
  append_frame_csv(line, f, true);
  EXPECT_EQ(line, ",4294967295,0,0,0,2,200,0,0,0,0,0,0,0,7,0,0,-2147483648,0,0,0,0,0,1500000");
  std::string without;
  append_frame_csv(without, f, false);
  EXPECT_EQ(without, line.substr(std::string(",4294967295").size()));
  EXPECT_EQ(static_cast<size_t>(std::count(line.begin(), line.end(), ',')),
            frame_csv_columns(true).size());
}

}  // namespace
