// The analog mode's schedule (hil/analog.hpp): whole millivolts from Q4.27, the device's ideal
// transfer against dsp/adc.hpp's model, the injection's cycles and ADC inputs from the channel
// map, the lock lines from pll.csv, the heading choice, the errors, and the figures of a
// committed set (docs/hil.md "Analog mode").
#include "hil/analog.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "dsp/adc.hpp"

namespace hc::hil {
namespace {

namespace fs = std::filesystem;
const fs::path kRepo = fs::path(__FILE__).parent_path().parent_path().parent_path();

constexpr int64_t kOneVoltQ27 = int64_t{1} << 27;

vec::Table table(std::vector<std::string> columns) {
  vec::Table t;
  t.columns = std::move(columns);
  return t;
}
void add_row(vec::Table& t, std::vector<int64_t> row) {
  t.data.insert(t.data.end(), row.begin(), row.end());
}

// A two-frame set on the firmware's schedule: conversion i of frame f at sample
// 400 (i / 6) + 50 (i % 6) + 6, at (1000 f + 10 i + 1) mV (as Q27, truncated: within one Q27
// unit, so the millivolts come back exactly); pll: carrier 0 locked in both frames, carrier 1
// in frame 1 only.
struct MiniSet {
  vec::Table lockin = table({"frame", "sample", "channel", "v_q27"});
  vec::Table adc = table({"frame", "sample", "channel", "code"});
  vec::Table pll = table({"frame", "carrier", "locked", "freq_word", "lock_metric"});
  vec::Table frames = table(sim::frames_columns());
  nlohmann::json manifest;
  sim::FirmwareSetup setup;
  explicit MiniSet(uint32_t heading1 = 0) {
    for (int64_t f = 0; f < 2; ++f) {
      for (int64_t i = 0; i < 60; ++i) {
        const int64_t sample = 400 * (i / 6) + 50 * (i % 6) + 6;
        const int64_t mv = 1000 * f + 10 * i + 1;
        add_row(lockin, {f, sample, i % 6, mv * kOneVoltQ27 / 1000});
        add_row(adc, {f, sample, i % 6, mv * 1024 / 5000});
      }
      add_row(pll, {f, 0, 1, 0, 0});
      add_row(pll, {f, 1, f == 1 ? 1 : 0, 0, 0});
      std::vector<int64_t> row(frames.columns.size(), 0);
      row[frames.col("frame")] = f;
      row[frames.col("heading_turns")] = f == 1 ? heading1 : 0;
      add_row(frames, row);
    }
    manifest["rates"] = {{"fs_hz", 400000}, {"frame_samples", 4000}};
    manifest["chain"]["schedule"] = {{"f_cpu_hz", 16000000}, {"slot_samples", 50}};
    manifest["chain"]["adc"] = {{"vref_v", 5.0}};
  }
  AnalogSchedule schedule(const proto::DeviceConfig& cfg, const AnalogOptions& o = {}) const {
    return analog_schedule("mini", cfg, setup, lockin, adc, pll, frames, manifest, o);
  }
};

TEST(AnalogTest, MillivoltsFromQ27RoundToNearestAndClampNegativeToZero) {
  EXPECT_EQ(mv_from_q27(0), 0u);
  EXPECT_EQ(mv_from_q27(static_cast<int32_t>(kOneVoltQ27)), 1000u);
  EXPECT_EQ(mv_from_q27(static_cast<int32_t>(kOneVoltQ27 * 5 / 2)), 2500u);
  EXPECT_EQ(mv_from_q27(INT32_MAX), 16000u);  // 15.99999999 V
  // 1 mV = 134217.728 Q27 units: 0.5 mV = 67108.864, so 67108 rounds down and 67109 up.
  EXPECT_EQ(mv_from_q27(67108), 0u);
  EXPECT_EQ(mv_from_q27(67109), 1u);
  EXPECT_EQ(mv_from_q27(134217), 1u);
  EXPECT_EQ(mv_from_q27(201326), 1u);  // 1.49999 mV
  EXPECT_EQ(mv_from_q27(201327), 2u);  // 1.50000 mV
  EXPECT_EQ(mv_from_q27(-1), 0u);
  EXPECT_EQ(mv_from_q27(INT32_MIN), 0u);
}

TEST(AnalogTest, DeviceTransferOfWholeMillivoltsIsDspAdcIdealModel) {
  // dsp/adc.hpp's ideal levels T[k] = ceil(k Vref 2^27 / 1024) = 655360 k at 5 V: an integer,
  // so ceil(mV 2^27 / 1000) >= T[k] exactly when mV 1024 / 5000 >= k (mV 128 / 625 is never
  // within 1/655360 below an integer): the Q27 rounding up cannot change a code.
  AdcParams p;
  p.vref_v = 5.0;
  Adc ideal(p);
  for (uint32_t mv = 0; mv <= 5100; ++mv) {
    const int64_t q27 = (static_cast<int64_t>(mv) * kOneVoltQ27 + 999) / 1000;
    ASSERT_EQ(device_adc_code(mv, 5000), ideal.convert(static_cast<int32_t>(q27))) << mv << " mV";
  }
  // simavr's is the same or one lower: gain 1023/1024.
  int lower = 0;
  for (uint32_t mv = 0; mv <= 5000; ++mv) {
    const int d = int{device_adc_code(mv, 5000)} - int{simavr_adc_code(mv, 5000)};
    ASSERT_TRUE(d == 0 || d == 1) << mv << " mV";
    lower += d;
  }
  EXPECT_EQ(lower, 2503);  // about half of the 5001 levels, e.g. 2500 mV: 512 vs 511
  EXPECT_EQ(device_adc_code(2500, 5000), 512);
  EXPECT_EQ(simavr_adc_code(2500, 5000), 511);
}

TEST(AnalogTest, ScheduleInjectsEachConversionOnItsInputAtItsSampleInstant) {
  const MiniSet set;
  proto::DeviceConfig cfg = proto::default_device_config();
  cfg.adc_input[0] = 9;  // channel 0 on A9 (ADC9: the board's own ADC8..15 path)
  cfg.adc_input[5] = 0;
  const AnalogSchedule s = set.schedule(cfg);
  EXPECT_EQ(s.cycles_per_sample, 40u);
  EXPECT_EQ(s.frame_cycles, 160000u);
  EXPECT_EQ(s.lead_cycles, 2000u);
  ASSERT_EQ(s.conversions.size(), 120u);
  ASSERT_EQ(s.adc.size(), 120u);
  for (size_t c = 0; c < 120; ++c) {
    const uint32_t f = static_cast<uint32_t>(c / 60), i = static_cast<uint32_t>(c % 60);
    const AnalogConversion& a = s.conversions[c];
    EXPECT_EQ(a.frame, f);
    EXPECT_EQ(a.index, i);
    EXPECT_EQ(a.channel, i % 6);
    EXPECT_EQ(a.input, i % 6 == 0 ? 9 : i % 6 == 5 ? 0 : i % 6);
    EXPECT_EQ(a.mv, 1000 * f + 10 * i + 1) << "conversion " << c;  // exact from Q27
    // trigger + one slot (slot 0's compare match) + frame + the sample's 40 cycles
    const uint64_t cycle = 2000 + 160000 * f + 40 * (400 * (i / 6) + 50 * (i % 6) + 6);
    EXPECT_EQ(a.cycle, cycle);
    EXPECT_EQ(s.adc[c].cycle, cycle);
    EXPECT_EQ(s.adc[c].channel, a.input);
    EXPECT_EQ(s.adc[c].millivolts, a.mv);
  }
  EXPECT_EQ(s.conversions[6].cycle, 2000u + 40u * 406u);  // round 1, channel 0: 16,240 + 2000
  EXPECT_TRUE(s.heading_fixed);
  EXPECT_EQ(s.clamped_negative, 0u);
}

TEST(AnalogTest, GoldenCodeSourceInjectsTheMillivoltsSimavrConvertsToTheCode) {
  const MiniSet set;
  AnalogOptions o;
  o.source = AnalogSource::GoldenCode;
  const AnalogSchedule s = set.schedule(proto::default_device_config(), o);
  for (const AnalogConversion& a : s.conversions) {
    EXPECT_EQ(a.mv, simavr_mv_for_code(a.golden, 5000));
    EXPECT_EQ(simavr_adc_code(a.mv, 5000), a.golden);
  }
}

TEST(AnalogTest, LockLinesChangeMidFrameSoAFrameIsLockedOnlyIfPllWasLockedAtBothEnds) {
  const MiniSet set;
  proto::DeviceConfig cfg = proto::default_device_config();  // pins 2 and 3, active high
  cfg.lock_active_high = 0x01;                               // carrier 1 active low
  const AnalogSchedule s = set.schedule(cfg);
  // Per carrier: the level before frame 0 (unlocked), then pll.csv's state 4.5 ms into each
  // frame (2000 + 72000, 2000 + 160000 + 72000), half a round away from the lock samples.
  ASSERT_EQ(s.pins.size(), 6u);
  auto has = [&](uint64_t cycle, uint8_t pin, bool high) {
    for (const PinEvent& e : s.pins)
      if (e.cycle == cycle && e.pin == pin && e.high == high) return true;
    return false;
  };
  EXPECT_TRUE(has(0, 2, false));  // carrier 0 unlocked before frame 0: low
  EXPECT_TRUE(has(74000, 2, true));
  EXPECT_TRUE(has(234000, 2, true));
  EXPECT_TRUE(has(0, 3, true));  // carrier 1 unlocked, active low: high
  EXPECT_TRUE(has(74000, 3, true));
  EXPECT_TRUE(has(234000, 3, false));  // locked in frame 1: low
  for (size_t i = 1; i < s.pins.size(); ++i) EXPECT_LE(s.pins[i - 1].cycle, s.pins[i].cycle);
  // frames.csv's c<k>_locked: frame 0 unlocked for both (no earlier lock), frame 1 carrier 0
  // only (carrier 1 acquired during frame 1).
  ASSERT_EQ(s.lock_bits.size(), 2u);
  EXPECT_EQ(s.lock_bits[0], 0x00);
  EXPECT_EQ(s.lock_bits[1], 0x01);

  // From frame 1 on: the lines start at frame 0's state; a carrier without a pin is locked.
  cfg.lock_pin[1] = proto::kLockPinNone;
  AnalogOptions o;
  o.first_frame = 1;
  const AnalogSchedule s1 = set.schedule(cfg, o);
  ASSERT_EQ(s1.frames, 1u);
  ASSERT_EQ(s1.pins.size(), 2u);
  EXPECT_EQ(s1.pins[0].cycle, 0u);
  EXPECT_TRUE(s1.pins[0].high);  // carrier 0 was locked at frame 0's end
  EXPECT_EQ(s1.lock_bits[0], 0x03);
  EXPECT_EQ(s1.conversions[0].frame, 1u);
  EXPECT_EQ(s1.conversions[0].cycle, 2000u + 240u);  // live frame 0 = set frame 1
}

TEST(AnalogTest, HeadingIsFixedOnlyWhenConstantOverTheInjectedFrames) {
  const MiniSet set(123456);
  const AnalogSchedule s = set.schedule(proto::default_device_config());
  EXPECT_FALSE(s.heading_fixed);
  EXPECT_EQ(s.heading_turns, (std::vector<uint32_t>{0, 123456}));
  AnalogOptions o;
  o.frames = 1;
  EXPECT_TRUE(set.schedule(proto::default_device_config(), o).heading_fixed);
}

TEST(AnalogTest, SetsThatCannotBeInjectedAreRefusedNamingTheProblem) {
  const proto::DeviceConfig cfg = proto::default_device_config();
  auto message = [&](const MiniSet& m, const AnalogOptions& o = {}, uint32_t vref = 5000) {
    try {
      (void)analog_schedule("mini", cfg, m.setup, m.lockin, m.adc, m.pll, m.frames, m.manifest, o,
                            vref);
    } catch (const AnalogError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const MiniSet m;
  EXPECT_NE(message(m, {}, 3300).find("the virtual board's AVcc"), std::string::npos);
  AnalogOptions far;
  far.first_frame = 2;
  EXPECT_NE(message(m, far).find("first frame 2 is past its last frame 1"), std::string::npos);
  MiniSet swapped;
  std::swap(swapped.lockin.data[2], swapped.lockin.data[6]);  // rows 0, 1: channels 0, 1
  EXPECT_NE(message(swapped).find("lockin.csv row 2 is frame 0 channel 1"), std::string::npos);
  MiniSet rate;
  rate.manifest["chain"]["schedule"]["f_cpu_hz"] = 16000001;
  EXPECT_NE(message(rate).find("not a whole multiple of fs"), std::string::npos);
  MiniSet shortset;
  shortset.lockin.data.resize(shortset.lockin.data.size() - 4);
  EXPECT_NE(message(shortset).find("lockin.csv has 119 rows"), std::string::npos);
}

TEST(AnalogTest, XyTableLockinMillivoltsAgainstTheSetsAdcModel) {
  // The committed xy_table set: its adc.csv codes are dsp/adc.hpp's ideal model of the exact
  // Q27 voltage; whole millivolts lose at most 0.5 mV = 0.1 LSB, so the device transfer of the
  // injected mV is the golden code or one off, and simavr's is at most one further down.
  const std::string dir = (kRepo / "vectors/sets/xy_table").string();
  const vec::VectorSet set(dir);
  const Stimulus st = load_stimulus(dir);
  const AnalogSchedule s =
      analog_schedule(dir, st.config, st.setup, set.load("lockin"), set.load("adc"),
                      set.load("pll"), st.golden, set.manifest(), AnalogOptions{});
  ASSERT_EQ(s.frames, st.golden.rows());
  size_t dev_equal = 0, sim_equal = 0;
  int dev_max = 0, sim_max = 0;
  for (const AnalogConversion& a : s.conversions) {
    const int d = int{device_adc_code(a.mv, 5000)} - int{a.golden};
    const int m = int{simavr_adc_code(a.mv, 5000)} - int{a.golden};
    dev_equal += d == 0;
    sim_equal += m == 0;
    dev_max = std::max(dev_max, std::abs(d));
    sim_max = std::max(sim_max, std::abs(m));
  }
  std::printf(
      "xy_table: %zu conversions; device transfer of the injected mV = adc.csv: %zu "
      "(max %d LSB off); simavr's: %zu (max %d LSB off); %zu negative clamped\n",
      s.conversions.size(), dev_equal, dev_max, sim_equal, sim_max, s.clamped_negative);
  EXPECT_LE(dev_max, 1);
  EXPECT_LE(sim_max, 1);
  EXPECT_GT(dev_equal, sim_equal);
}

}  // namespace
}  // namespace hc::hil
