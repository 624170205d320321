// Analog mode on the real firmware (CTest label hil, a few seconds): the project's ELF in the
// virtual board, 1 s of a committed vector set injected as millivolts into its ADC pins and
// lock-detect lines (hil/analog.hpp). The firmware's own live path (Timer1 slots, ADC, lock
// sampling, frame close) must read every conversion as simavr's transfer of what was injected
// for it, and every board frame must equal the host core on the traced codes.
#include <gtest/gtest.h>

#include <functional>
#include <string>

#include "hil/analog.hpp"
#include "hil/pty_transport.hpp"
#include "hil/session.hpp"
#include "hil/stimulus.hpp"
#include "hil/vboard.hpp"

namespace hc::hil {
namespace {

using namespace std::chrono_literals;

// Boots the firmware in a fresh board, handshakes and runs `frames` frames of `set` from
// `first`.
SetResult run_on_vboard(const std::string& set, const AnalogOptions& options,
                        const std::function<void(Stimulus&)>& edit = {}) {
  VBoardConfig c;
  c.elf = HC_FIRMWARE_ELF;
  c.wait_for_client = true;
  VBoard board(c);
  board.start();
  PtyTransport t(board.pty_path());
  Session session(t, "virtual board " + board.pty_path());
  HandshakeTiming timing;
  timing.boot_wait = 0ms;  // nothing resets the board on open
  SetResult r;
  r.board = session.handshake(timing);
  Stimulus st = load_stimulus(set);
  if (edit) edit(st);
  run_analog(board, session, st, r, {}, options);
  board.stop();
  EXPECT_EQ(board.failure(), "");
  return r;
}

TEST(AnalogHil, XyTableLiveAdcPathReadsSimavrTransferAndFramesMatchHostCore) {
  AnalogOptions o;
  o.first_frame = 0;
  o.frames = 100;  // 1 s
  const SetResult r = run_on_vboard(HC_VECTOR_SETS "/xy_table", o);
  for (const auto& n : r.notes) std::printf("%s\n", n.c_str());
  for (const auto& d : r.divergences)
    std::printf("divergence: frame %u %s expected %lld got %lld\n", d.frame, d.field.c_str(),
                static_cast<long long>(d.expected), static_cast<long long>(d.got));
  ASSERT_TRUE(r.complete);
  EXPECT_EQ(r.link.frames_received, 100u);
  EXPECT_EQ(r.analog.conversions, 6000u);
  // Every code is simavr's transfer of the millivolts injected for that conversion: the
  // injection sits on the firmware's slot grid and the channel map reached the ADC mux.
  EXPECT_EQ(r.analog.codes_equal_simavr_model, 6000u);
  // The device's floor(V * 1024 / Vref) is the same or 1 higher (simavr's gain is 1023/1024).
  EXPECT_LE(r.analog.max_abs_diff_device_lsb, 1);
  EXPECT_EQ(r.analog.frames_compared, 100u);
  EXPECT_EQ(r.analog.frames_exact_vs_traced_codes, 100u);
  EXPECT_EQ(r.frames_exact, 100u);
}

TEST(AnalogHil, GoldenCodesInjectedAsMillivoltsGiveTheGoldenFrames) {
  AnalogOptions o;
  o.first_frame = 200;  // mid-set: the lock lines start from frame 199's state
  o.frames = 50;
  o.source = AnalogSource::GoldenCode;
  const SetResult r = run_on_vboard(HC_VECTOR_SETS "/lighting_half_light", o);
  for (const auto& n : r.notes) std::printf("%s\n", n.c_str());
  ASSERT_TRUE(r.complete);
  EXPECT_EQ(r.analog.codes_equal_simavr_model, 3000u);
  EXPECT_EQ(r.frames_exact, 50u);
  ASSERT_EQ(r.records.size(), 50u);
  // simavr_mv_for_code makes the emulated ADC return adc.csv's codes, so the live path's frames
  // are the golden ones bit for bit.
  const Stimulus st = load_stimulus(HC_VECTOR_SETS "/lighting_half_light");
  for (const FrameRecord& rec : r.records) {
    ASSERT_TRUE(rec.received);
    for (int k = 0; k < fw::kCarriers; ++k) {
      const proto::CarrierResult g = golden_carrier(st, rec.frame_index, k);
      EXPECT_EQ(rec.board.carrier[k].flags, g.flags) << "frame " << rec.frame_index;
      EXPECT_EQ(rec.board.carrier[k].s_phi_q29, g.s_phi_q29) << "frame " << rec.frame_index;
      EXPECT_EQ(rec.board.carrier[k].s_psi_q29, g.s_psi_q29) << "frame " << rec.frame_index;
      EXPECT_EQ(rec.board.carrier[k].x_um, g.x_um) << "frame " << rec.frame_index;
      EXPECT_EQ(rec.board.carrier[k].y_um, g.y_um) << "frame " << rec.frame_index;
    }
  }
}

TEST(AnalogHil, RobotHeadingFromHostReachesEveryFrameThroughTheHold) {
  // The robot set's heading changes every frame: HEADING messages, with the emulation held 3 ms
  // before each frame's close until the host has sent that frame's heading.
  AnalogOptions o;
  o.frames = 100;
  const SetResult r = run_on_vboard(HC_VECTOR_SETS "/robot", o);
  for (const auto& n : r.notes) std::printf("%s\n", n.c_str());
  ASSERT_TRUE(r.complete);
  EXPECT_EQ(r.analog.codes_equal_simavr_model, 6000u);
  EXPECT_EQ(r.frames_exact, 100u);
  const Stimulus st = load_stimulus(HC_VECTOR_SETS "/robot");
  const size_t col = st.golden.col("heading_turns");
  ASSERT_EQ(r.records.size(), 100u);
  for (const FrameRecord& rec : r.records) {
    ASSERT_TRUE(rec.received);
    EXPECT_EQ(rec.board.heading_turns, st.golden.at(rec.frame_index, col))
        << "frame " << rec.frame_index;
  }
}

TEST(AnalogHil, RemappedAdcInputsAndLockPinReachTheFirmwaresLivePath) {
  // Channel 0 on A9 and channel 5 on A15 (ADCSRB.MUX5: the board's own ADC8..15 path), carrier
  // 0's lock line on pin 22 (PA0) active low, carrier 1 without one (counts as locked): the
  // firmware's pin map and the board's agree, and the mux follows the configuration.
  AnalogOptions o;
  o.frames = 50;
  const SetResult r = run_on_vboard(HC_VECTOR_SETS "/xy_table", o, [](Stimulus& st) {
    st.config.adc_input[0] = 9;
    st.config.adc_input[5] = 15;
    st.config.lock_pin[0] = 22;
    st.config.lock_pin[1] = proto::kLockPinNone;
    st.config.lock_active_high = 0x00;
  });
  for (const auto& n : r.notes) std::printf("%s\n", n.c_str());
  ASSERT_TRUE(r.complete);
  EXPECT_EQ(r.analog.conversions, 3000u);
  EXPECT_EQ(r.analog.codes_equal_simavr_model, 3000u);
  EXPECT_EQ(r.frames_exact, 50u);
  ASSERT_EQ(r.records.size(), 50u);
  // Frame 0 unlocked (no lock before it), then carrier 0 locked; carrier 1 never flagged
  // unlocked (no pin), though xy_table's second PLL never locks.
  EXPECT_TRUE(r.records[0].board.carrier[0].flags & fw::kFlagUnlocked);
  for (size_t i = 1; i < r.records.size(); ++i) {
    EXPECT_FALSE(r.records[i].board.carrier[0].flags & fw::kFlagUnlocked) << "frame " << i;
    EXPECT_FALSE(r.records[i].board.carrier[1].flags & fw::kFlagUnlocked) << "frame " << i;
  }
}

}  // namespace
}  // namespace hc::hil
