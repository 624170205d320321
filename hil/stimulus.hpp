// Stimulus: a vector set made ready for a board. The SAMPLES blocks (one per 100 Hz frame: the
// frame's 60 ADC codes in the firmware's schedule order, the heading and the lock bits of the
// golden frames' inputs), the DeviceConfig that makes the board's core the one the golden frames
// were computed with, the golden frames, the ground truth and the set's accuracy budget.
//
// The set must have been generated with the firmware's default ADC schedule (channel i mod 6 at
// conversion i, ten rounds, 60 conversions a frame): a set with another schedule, or whose
// adc.csv does not hold exactly its frames' conversions in order, is refused with a
// StimulusError that names the set and the mismatch.
#ifndef HC_HIL_STIMULUS_HPP
#define HC_HIL_STIMULUS_HPP

#include <array>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "dsp/chain.hpp"
#include "firmware/core/protocol.hpp"
#include "sim/firmware_setup.hpp"
#include "sim/frames.hpp"
#include "sim/vector_set.hpp"

namespace hc::hil {

class StimulusError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Stimulus {
  std::string name;  // the set's folder name: names its outputs (frame log, report, summary)
  std::string dir;
  sim::FirmwareSetup setup;    // the manifest's firmware object
  proto::DeviceConfig config;  // setup.config + heading from the host, boot idle, default map
  std::vector<proto::SamplesMsg> blocks;  // blocks[i].h.frame_index = frame i
  vec::Table golden;                      // frames.csv
  vec::Table truth;                       // truth.csv
  // The manifest's "accuracy" object (docs/vectors.md): budget on the 95th percentile of the
  // Euclidean position error of the valid frames of carrier `accuracy_carrier`, and the
  // paper's sigma X / sigma Y where the set reproduces one of its experiments.
  std::optional<double> budget_mm;
  int accuracy_carrier = 0;
  std::optional<std::array<double, 2>> paper_sigma_mm;
  double frame_period_us = 10000;  // from the set's schedule (frame_samples / fs)
};

// Loads and checks a set (vec::VectorSet: checksums, format version). Throws StimulusError
// (wrapping VectorSetError's message) naming the set.
Stimulus load_stimulus(const std::string& dir);

// The names of a run's sets in its outputs (frame logs, report sections, summary entries): each
// set's folder name, made unique within the run ("robot", "robot-2", in order), since two sets
// of one scenario name, or two folders of one name, must not overwrite each other's frame log.
std::vector<std::string> set_output_names(const std::vector<std::string>& dirs);

// The SAMPLES block of one frame computed on the host (a chain's conversions in time order, the
// lock flags, the heading): throws StimulusError naming the frame if the conversions are not in
// the firmware's schedule (conversion i on channel i mod 6) or more than a block holds.
proto::SamplesMsg samples_block(uint32_t frame_index, uint32_t heading_turns,
                                const bool locked[fw::kCarriers],
                                const std::vector<ChainConversion>& conversions);

// The golden frame of block i as a FRAME's carrier results (the fields the harness compares).
proto::CarrierResult golden_carrier(const Stimulus& s, size_t frame, int carrier);

}  // namespace hc::hil

#endif  // HC_HIL_STIMULUS_HPP
