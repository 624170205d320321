#include "hil/stimulus.hpp"

#include <filesystem>
#include <set>

#include "firmware/core/schedule.hpp"
#include "hil/frame_compare.hpp"

namespace hc::hil {

namespace p = hc::proto;

namespace {

std::string folder_name(std::string dir) {
  while (dir.size() > 1 && dir.back() == '/') dir.pop_back();
  const std::string n = std::filesystem::path(dir).filename().string();
  return n.empty() || n == "." || n == ".." ? std::string("set") : n;
}

double number_at(const nlohmann::json& j, const char* a, const char* b, const std::string& where) {
  if (!j.contains(a) || !j[a].contains(b) || !j[a][b].is_number())
    throw StimulusError(where + ": the manifest has no number " + a + "." + b);
  return j[a][b].get<double>();
}

}  // namespace

Stimulus load_stimulus(const std::string& dir) {
  try {
    const vec::VectorSet set(dir);
    Stimulus s;
    s.dir = dir;
    s.name = folder_name(dir);
    const std::string where = dir + "/manifest.json";
    if (!set.manifest().contains("firmware") || !set.has("frames"))
      throw StimulusError(dir + ": no golden frames (manifest 'firmware' object, frames.csv): " +
                          "regenerate it with this version (hypercube gen SCENARIO -o " + dir +
                          " --overwrite)");
    s.setup = sim::firmware_setup_from_json(set.manifest()["firmware"], where + ": firmware");
    s.config = p::default_device_config();
    s.config.pipeline = s.setup.config;
    s.config.heading_source = p::kHeadingFromHost;  // each block carries its frame's heading
    s.config.boot_mode = p::kModeIdle;
    uint8_t first_bad = 0;
    if (const uint8_t code = p::check_device_config(s.config, &first_bad); code != 0)
      throw StimulusError(dir + ": its firmware configuration fails the board's check (code " +
                          std::to_string(code) + ", item " + std::to_string(first_bad) +
                          ", docs/protocol.md §5)");
    s.frame_period_us = 1e6 * number_at(set.manifest(), "rates", "frame_samples", where) /
                        number_at(set.manifest(), "rates", "fs_hz", where);

    s.golden = set.load("frames");
    if (s.golden.columns != sim::frames_columns())
      throw StimulusError(dir +
                          ": frames.csv's columns are not this version's (docs/vectors.md): " +
                          "regenerate it (hypercube gen SCENARIO -o " + dir + " --overwrite)");
    s.truth = set.load("truth");
    const vec::Table adc = set.load("adc");
    const size_t c_frame = adc.col("frame"), c_channel = adc.col("channel"),
                 c_code = adc.col("code");
    const size_t g_frame = s.golden.col("frame"), g_heading = s.golden.col("heading_turns");
    const size_t g_locked[2] = {sim::frames_col(0, "locked"), sim::frames_col(1, "locked")};
    const size_t per_frame = fw::kConversionsPerFrame;
    const size_t frames = s.golden.rows();
    if (adc.rows() != frames * per_frame)
      throw StimulusError(dir + ": adc.csv has " + std::to_string(adc.rows()) +
                          " conversions for " + std::to_string(frames) +
                          " frames; the firmware's schedule takes " + std::to_string(per_frame) +
                          " a frame (channel i mod 6, ten rounds): this set was generated with "
                          "another ADC schedule and cannot be streamed to the board");
    s.blocks.resize(frames);
    for (size_t f = 0; f < frames; ++f) {
      p::SamplesMsg& b = s.blocks[f];
      b = p::SamplesMsg{};
      if (s.golden.at(f, g_frame) != static_cast<int64_t>(f))
        throw StimulusError(dir + ": frames.csv row " + std::to_string(f + 2) + " is frame " +
                            std::to_string(s.golden.at(f, g_frame)) + ", expected " +
                            std::to_string(f));
      b.h.frame_index = static_cast<uint32_t>(f);
      b.h.heading_turns = static_cast<uint32_t>(s.golden.at(f, g_heading));
      b.h.lock_bits = static_cast<uint8_t>((s.golden.at(f, g_locked[0]) ? 1 : 0) |
                                           (s.golden.at(f, g_locked[1]) ? 2 : 0));
      b.h.count = static_cast<uint8_t>(per_frame);
      for (uint8_t i = 0; i < per_frame; ++i) {
        const size_t r = f * per_frame + i;
        const uint8_t channel = fw::conversion_channel(i);
        if (adc.at(r, c_frame) != static_cast<int64_t>(f) || adc.at(r, c_channel) != channel)
          throw StimulusError(dir + ": adc.csv row " + std::to_string(r + 2) + " is frame " +
                              std::to_string(adc.at(r, c_frame)) + " channel " +
                              std::to_string(adc.at(r, c_channel)) +
                              "; the firmware's schedule "
                              "expects frame " +
                              std::to_string(f) + " channel " + std::to_string(channel));
        b.codes[i] = static_cast<uint16_t>(adc.at(r, c_code));  // 0..1023: VectorSet::load
      }
    }
    if (s.truth.rows() != frames)
      throw StimulusError(dir + ": truth.csv has " + std::to_string(s.truth.rows()) + " rows for " +
                          std::to_string(frames) + " frames");
    const auto& m = set.manifest();
    if (m.contains("accuracy") && m["accuracy"].is_object()) {
      const auto& a = m["accuracy"];
      if (a.contains("budget_p95_mm") && a["budget_p95_mm"].is_number())
        s.budget_mm = a["budget_p95_mm"].get<double>();
      if (a.contains("carrier") && a["carrier"].is_number_integer())
        s.accuracy_carrier = a["carrier"].get<int>();
      if (a.contains("paper_sigma_mm") && a["paper_sigma_mm"].is_array() &&
          a["paper_sigma_mm"].size() == 2)
        s.paper_sigma_mm = std::array<double, 2>{a["paper_sigma_mm"][0].get<double>(),
                                                 a["paper_sigma_mm"][1].get<double>()};
      if (s.accuracy_carrier < 0 || s.accuracy_carrier >= fw::kCarriers)
        throw StimulusError(where + ": accuracy.carrier must be 0 or 1");
    }
    return s;
  } catch (const vec::VectorSetError& e) {
    throw StimulusError(e.what());
  } catch (const nlohmann::json::exception& e) {
    throw StimulusError(dir + "/manifest.json: " + e.what());
  }
}

std::vector<std::string> set_output_names(const std::vector<std::string>& dirs) {
  std::vector<std::string> out;
  std::set<std::string> taken;
  for (const std::string& d : dirs) {
    const std::string base = folder_name(d);
    std::string n = base;
    for (int k = 2; !taken.insert(n).second; ++k) n = base + "-" + std::to_string(k);
    out.push_back(n);
  }
  return out;
}

proto::SamplesMsg samples_block(uint32_t frame_index, uint32_t heading_turns,
                                const bool locked[fw::kCarriers],
                                const std::vector<ChainConversion>& conv) {
  p::SamplesMsg m{};
  m.h.frame_index = frame_index;
  m.h.heading_turns = heading_turns;
  for (int k = 0; k < fw::kCarriers; ++k)
    if (locked[k]) m.h.lock_bits = static_cast<uint8_t>(m.h.lock_bits | (1u << k));
  if (conv.size() > p::kMaxBlockCodes)
    throw StimulusError("frame " + std::to_string(frame_index) + " has " +
                        std::to_string(conv.size()) + " conversions; a SAMPLES block holds " +
                        std::to_string(p::kMaxBlockCodes));
  m.h.count = static_cast<uint8_t>(conv.size());
  for (uint8_t i = 0; i < conv.size(); ++i) {
    if (conv[i].channel != fw::conversion_channel(i))
      throw StimulusError("frame " + std::to_string(frame_index) + ": conversion " +
                          std::to_string(i) + " is channel " + std::to_string(conv[i].channel) +
                          "; the firmware's schedule expects channel " +
                          std::to_string(fw::conversion_channel(i)) +
                          " (this ADC schedule cannot be streamed to a board)");
    m.codes[i] = conv[i].code;
  }
  return m;
}

proto::CarrierResult golden_carrier(const Stimulus& s, size_t frame, int carrier) {
  return carrier_of_row(s.golden.data.data() + frame * s.golden.columns.size(), carrier);
}

}  // namespace hc::hil
