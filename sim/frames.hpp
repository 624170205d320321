// The golden `frames` stream of a vector set: the firmware core (firmware/core/frame_pipeline.hpp)
// run on the set's ADC codes, one row per 100 Hz frame (the configuration it runs with is
// sim/firmware_setup.hpp). Generation, `verify`, `calibrate`, `analyze` and the HIL harness all
// compute or read frames through this file, so they cannot disagree on a layout.
//
// frames.csv columns (docs/vectors.md):
//   frame, heading_turns                         inputs: heading given to Eq. 19 (Q0.32 turns,
//                                                 from the truth heading: motion capture)
//   c<k>_locked                                  input: carrier k's PLL was locked over the
//                                                 whole frame (pll.csv's locked at the end of
//                                                 the previous frame and of this one)
//   c<k>_flags, c<k>_s_phi_q29, c<k>_s_psi_q29,  outputs of fw::process_frame for carrier k
//   c<k>_xs_um, c<k>_ys_um, c<k>_x_um, c<k>_y_um
// for k = 0, 1, in that order (c0_locked, c0_flags, ..., c0_y_um, c1_locked, ...).
// A frame's codes are the adc.csv rows with that frame number; the heading is the truth heading
// at the frame's centre.
#ifndef HC_SIM_FRAMES_HPP
#define HC_SIM_FRAMES_HPP

#include <cstdint>
#include <string>
#include <vector>

#include "dsp/chain.hpp"
#include "firmware/core/frame_pipeline.hpp"

namespace hc::vec {
struct Table;
}

namespace hc::sim {

// The firmware's lock input for a frame (the c<k>_locked column): the PLL was locked over the
// whole frame, i.e. at the end of the previous frame and at the end of this one. The frame in
// which the PLL acquires lock was sampled while the lock-ins were still settling, so it is
// flagged unlocked. Feed it each frame's pll.csv `locked` in frame order.
struct FrameLock {
  bool prev[kNumCarriers] = {false, false};
  bool now[kNumCarriers] = {false, false};
  const bool* update(const bool* locked_at_end) {
    for (int c = 0; c < kNumCarriers; ++c) {
      now[c] = prev[c] && locked_at_end[c];
      prev[c] = locked_at_end[c];
    }
    return now;
  }
};

// frames.csv's column names.
const std::vector<std::string>& frames_columns();
// Column index of carrier k's field, e.g. frames_col(1, "x_um").
size_t frames_col(int carrier, const std::string& field);

// One frame through the firmware core: the frame's conversions (channel, code), the lock flags
// and the heading in; the frames.csv row out.
std::vector<int64_t> frame_row(const fw::PipelineConfig& cfg, int64_t frame,
                               const std::vector<ChainConversion>& conversions,
                               const bool locked[kNumCarriers], uint32_t heading_turns);

// Recomputes every frames.csv row from a set's stored streams: adc.csv's codes and the input
// columns (heading_turns, c<k>_locked) of `frames`, with the configuration `cfg` (the set's own,
// or another calibration). Throws vec::VectorSetError if adc.csv's frames do not match.
std::vector<std::vector<int64_t>> recompute_frames(const fw::PipelineConfig& cfg,
                                                   const vec::Table& adc, const vec::Table& frames);

}  // namespace hc::sim

#endif  // HC_SIM_FRAMES_HPP
