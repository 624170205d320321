// MonitorState (hil/monitor.hpp): the frame period and rate on the board's clock across its
// wrap, missing frames from index gaps, the trail's length, the flags by name; and the page's
// assets are in the binary.
#include "hil/monitor.hpp"

#include <gtest/gtest.h>

#include <cstring>

#include "hil/monitor_server.hpp"

namespace hc::hil {
namespace {

proto::FrameMsg frame(uint32_t index, uint32_t stamp_us, int32_t x_um) {
  proto::FrameMsg f{};
  f.frame_index = index;
  f.timestamp_us = stamp_us;
  f.mode = proto::kModeLive;
  f.carrier[0].x_um = x_um;
  f.carrier[1].flags = fw::kFlagWeak | fw::kFlagUnlocked;
  return f;
}

TEST(MonitorStateTest, RateAndPeriodComeFromTheBoardClockAcrossItsWrap) {
  MonitorState m(MonitorInfo{}, 50);
  // 201 frames 10 ms apart, the 32-bit microsecond clock wrapping half-way.
  uint32_t stamp = 0xFFFFFFFFu - 1000000u;
  for (uint32_t i = 0; i <= 200; ++i, stamp += 10000u)
    m.on_frame(frame(i, stamp, 1000 * static_cast<int32_t>(i)), i * 0.011, {});
  EXPECT_DOUBLE_EQ(m.frame_rate_hz(), 100.0);
  const nlohmann::json s = m.snapshot();
  EXPECT_DOUBLE_EQ(s["frame_period_ms"].get<double>(), 10.0);
  EXPECT_EQ(s["frames"].get<uint64_t>(), 201u);
  EXPECT_EQ(s["frames_missing"].get<uint64_t>(), 0u);
  EXPECT_EQ(s["trail_um"].size(), 50u);
  EXPECT_EQ(s["trail_um"].back()[0].get<int32_t>(), 200000);
  EXPECT_NEAR(s["host_rate_hz"].get<double>(), 1 / 0.011, 1e-6);  // the host's clock apart
  EXPECT_EQ(s["carriers"][1]["flag_names"].get<std::string>(), "weak,unlocked");
  EXPECT_FALSE(s["carriers"][1]["locked"].get<bool>());
  EXPECT_TRUE(s["carriers"][0]["locked"].get<bool>());
}

TEST(MonitorStateTest, IndexGapsCountAsMissingFramesAndThePeriodIsPerIndexStep) {
  MonitorState m(MonitorInfo{});
  m.on_frame(frame(10, 1000000, 0), 0, {});
  m.on_frame(frame(13, 1030000, 0), 0.03, {});  // two frames lost on the link
  const nlohmann::json s = m.snapshot();
  EXPECT_EQ(s["frames_missing"].get<uint64_t>(), 2u);
  EXPECT_DOUBLE_EQ(s["frame_period_ms"].get<double>(), 10.0);
  EXPECT_NE(m.status_line().find("missing 2"), std::string::npos) << m.status_line();
}

TEST(MonitorStateTest, PageAssetsAreEmbeddedAndFetchNothingFromOutside) {
  size_t n = 0;
  const WebAsset* a = monitor_assets(&n);
  bool index = false, js = false;
  for (size_t i = 0; i < n; ++i) {
    const std::string text(reinterpret_cast<const char*>(a[i].data), a[i].size);
    EXPECT_EQ(text.find("http://"), std::string::npos) << a[i].path;
    EXPECT_EQ(text.find("https://"), std::string::npos) << a[i].path;
    index = index || std::strcmp(a[i].path, "/index.html") == 0;
    js = js || std::strcmp(a[i].path, "/monitor.js") == 0;
  }
  EXPECT_TRUE(index);
  EXPECT_TRUE(js);
}

}  // namespace
}  // namespace hc::hil
