#include "sim/frames.hpp"

#include <algorithm>
#include <cmath>
#include <map>

#include "sim/vector_set.hpp"

namespace hc::sim {

namespace {

const char* const kCarrierFields[] = {"locked", "flags", "s_phi_q29", "s_psi_q29",
                                      "xs_um",  "ys_um", "x_um",      "y_um"};
constexpr size_t kFieldsPerCarrier = sizeof(kCarrierFields) / sizeof(kCarrierFields[0]);

}  // namespace

const std::vector<std::string>& frames_columns() {
  static const std::vector<std::string> c = [] {
    std::vector<std::string> v = {"frame", "heading_turns"};
    for (int k = 0; k < kNumCarriers; ++k) {
      for (const char* f : kCarrierFields) v.push_back("c" + std::to_string(k) + "_" + f);
    }
    return v;
  }();
  return c;
}

size_t frames_col(int carrier, const std::string& field) {
  for (size_t i = 0; i < kFieldsPerCarrier; ++i) {
    if (field == kCarrierFields[i]) return 2 + static_cast<size_t>(carrier) * kFieldsPerCarrier + i;
  }
  throw std::invalid_argument("frames.csv has no field '" + field + "'");
}

std::vector<int64_t> frame_row(const fw::PipelineConfig& cfg, int64_t frame,
                               const std::vector<ChainConversion>& conversions,
                               const bool locked[kNumCarriers], uint32_t heading_turns) {
  fw::FrameAccumulator acc;
  for (const ChainConversion& c : conversions) {
    acc.add(static_cast<uint8_t>(c.channel), c.code);
  }
  fw::FrameOutput out;
  process_frame(cfg, acc, locked, heading_turns, out);
  std::vector<int64_t> row = {frame, static_cast<int64_t>(heading_turns)};
  for (int k = 0; k < kNumCarriers; ++k) {
    const fw::CarrierOutput& o = out.carrier[k];
    row.insert(row.end(), {locked[k] ? 1 : 0, o.flags, o.s_phi_q29, o.s_psi_q29, o.xs_um, o.ys_um,
                           o.x_um, o.y_um});
  }
  return row;
}

std::vector<std::vector<int64_t>> recompute_frames(const fw::PipelineConfig& cfg,
                                                   const vec::Table& adc,
                                                   const vec::Table& frames) {
  const size_t a_frame = adc.col("frame"), a_ch = adc.col("channel"), a_code = adc.col("code");
  const size_t f_frame = frames.col("frame"), f_head = frames.col("heading_turns");
  size_t f_locked[kNumCarriers];
  for (int k = 0; k < kNumCarriers; ++k) {
    f_locked[k] = frames.col("c" + std::to_string(k) + "_locked");
  }
  std::vector<std::vector<int64_t>> rows;
  rows.reserve(frames.rows());
  size_t i = 0;
  std::vector<ChainConversion> conv;
  for (size_t r = 0; r < frames.rows(); ++r) {
    const int64_t k = frames.at(r, f_frame);
    if (i < adc.rows() && adc.at(i, a_frame) < k) {
      throw vec::VectorSetError("adc.csv row " + std::to_string(i + 2) + " belongs to frame " +
                                std::to_string(adc.at(i, a_frame)) +
                                ", which frames.csv does not have (frames out of order?)");
    }
    conv.clear();
    for (; i < adc.rows() && adc.at(i, a_frame) == k; ++i) {
      const int64_t ch = adc.at(i, a_ch), code = adc.at(i, a_code);
      if (ch < 0 || ch >= fw::kChannels || code < 0 || code > kAdcMaxCode) {
        throw vec::VectorSetError("adc.csv row " + std::to_string(i + 2) + ": channel " +
                                  std::to_string(ch) + " / code " + std::to_string(code) +
                                  " out of range");
      }
      conv.push_back({0, static_cast<int>(ch), static_cast<uint16_t>(code), 0});
    }
    bool locked[kNumCarriers];
    for (int c = 0; c < kNumCarriers; ++c) locked[c] = frames.at(r, f_locked[c]) != 0;
    const int64_t h = frames.at(r, f_head);
    if (h < 0 || h > 0xFFFFFFFFll) {
      throw vec::VectorSetError("frames.csv row " + std::to_string(r + 2) +
                                ": heading_turns must be 0 .. 2^32-1");
    }
    rows.push_back(frame_row(cfg, k, conv, locked, static_cast<uint32_t>(h)));
  }
  if (i != adc.rows()) {
    throw vec::VectorSetError("adc.csv has codes of frame " + std::to_string(adc.at(i, a_frame)) +
                              " beyond frames.csv's last frame");
  }
  return rows;
}

}  // namespace hc::sim
