// hil/frame_compare: which FRAME fields are judged, under which names, and what a difference
// reports.
#include "hil/frame_compare.hpp"

#include <gtest/gtest.h>

#include "sim/frames.hpp"

namespace {

using namespace hc;
using namespace hc::hil;

TEST(FrameCompareTest, ComparesTheHeadingAndEveryCarrierFieldOfTheProtocolList) {
  std::vector<std::string> want = {"heading_turns"};
  for (int k = 0; k < fw::kCarriers; ++k) {
#define HC_TEST_FIELD(T, name) want.push_back("c" + std::to_string(k) + "_" #name);
    HC_PROTO_CARRIER_FIELDS(HC_TEST_FIELD)
#undef HC_TEST_FIELD
  }
  EXPECT_EQ(compared_fields(), want);
  EXPECT_EQ(compared_fields().size(), 11u);  // flags, S_phi, S_psi, X, Y of two carriers
}

TEST(FrameCompareTest, AFrameWrittenIntoARowComparesExactAndEachChangeIsNamed) {
  proto::FrameMsg f{};
  f.heading_turns = 0x40000000u;
  for (int k = 0; k < fw::kCarriers; ++k) {
    f.carrier[k].flags = static_cast<uint8_t>(k + 1);
    f.carrier[k].s_phi_q29 = -123456 * (k + 1);
    f.carrier[k].s_psi_q29 = 654321;
    f.carrier[k].x_um = -42;
    f.carrier[k].y_um = 1000 + k;
  }
  std::vector<int64_t> row(sim::frames_columns().size(), 7);
  put_compared_fields(f, row);
  EXPECT_TRUE(compare_frame(3, row, f).empty());
  EXPECT_EQ(row[sim::frames_col(1, "y_um")], 1001);

  proto::FrameMsg g = f;
  g.carrier[1].s_psi_q29 = 654320;
  g.heading_turns = 1;
  const std::vector<Divergence> d = compare_frame(9, row, g);
  ASSERT_EQ(d.size(), 2u);
  EXPECT_EQ(d[0].frame, 9u);
  EXPECT_EQ(d[0].field, "heading_turns");
  EXPECT_EQ(d[0].expected, 0x40000000);
  EXPECT_EQ(d[0].got, 1);
  EXPECT_EQ(d[1].field, "c1_s_psi_q29");
  EXPECT_EQ(d[1].expected, 654321);
  EXPECT_EQ(d[1].got, 654320);
  EXPECT_EQ(carrier_of_row(row.data(), 0).s_phi_q29, -123456);
}

TEST(FrameCompareTest, ATableNotInFramesCsvLayoutIsRefused) {
  vec::Table t;
  t.columns = {"frame", "x"};
  t.data = {0, 1};
  EXPECT_THROW(compare_frame(0, t, 0, proto::FrameMsg{}), std::invalid_argument);
}

}  // namespace
