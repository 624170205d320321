#include "sim/generate.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <sstream>

#include "dsp/chain.hpp"
#include "sim/chain_json.hpp"
#include "sim/firmware_setup.hpp"
#include "sim/frames.hpp"
#include "sim/vector_set.hpp"
#include "sim/world.hpp"
#include "sim/xml_text.hpp"

namespace hc::sim {

namespace {

const char* const kGenerator = "hypercube-gen";
const char* const kGeneratorVersion = "0.1.0";

const std::vector<std::string> kStimulusColumns = {"j",        "env_l_c0", "env_r_c0", "env_m_c0",
                                                   "env_l_c1", "env_r_c1", "env_m_c1", "amb_l",
                                                   "amb_r",    "amb_m"};
const std::vector<std::string> kTruthColumns = {"frame", "t_us",         "x_um",      "y_um",
                                                "z_um",  "heading_urad", "roll_urad", "pitch_urad"};
const std::vector<std::string> kLockinColumns = {"frame", "sample", "channel", "v_q27"};
const std::vector<std::string> kAdcColumns = {"frame", "sample", "channel", "code"};
const std::vector<std::string> kPllColumns = {"frame", "carrier", "locked", "freq_word",
                                              "lock_metric"};
std::vector<std::string> digest_columns() {
  std::vector<std::string> c = {"frame"};
  for (int k = 0; k < kChainBlocks; ++k) c.push_back(kChainBlockNames[k]);
  return c;
}

std::vector<int64_t> stimulus_row(uint64_t j, const SynthesisPoint& pt) {
  return {static_cast<int64_t>(j),
          pt.env[0][0],
          pt.env[1][0],
          pt.env[2][0],
          pt.env[0][1],
          pt.env[1][1],
          pt.env[2][1],
          pt.ambient[0],
          pt.ambient[1],
          pt.ambient[2]};
}

// The rows one chain frame contributes to each golden stream (shared by gen and verify, so the
// two can never disagree on a stream's layout).
struct FrameRows {
  std::vector<std::vector<int64_t>> lockin, adc, pll;
  std::vector<int64_t> digests;
  std::vector<int64_t> frames;  // the firmware core on the frame's codes (sim/frames.hpp)
};

// `heading_urad`: the truth heading at the frame's centre (what motion capture would supply).
void frame_rows(const Chain& chain, const ChainFrame& f, const fw::PipelineConfig& cfg,
                FrameLock& lock, int64_t heading_urad, FrameRows& r) {
  const int64_t k = static_cast<int64_t>(f.index);
  r.lockin.clear();
  r.adc.clear();
  r.pll.clear();
  for (const ChainConversion& c : f.conversions) {
    r.lockin.push_back({k, c.sample, c.channel, c.v_q27});
    r.adc.push_back({k, c.sample, c.channel, c.code});
  }
  for (int c = 0; c < kNumCarriers; ++c) {
    r.pll.push_back({k, c, f.locked[c] ? 1 : 0, f.freq_word[c], f.lock_metric[c]});
  }
  uint64_t d[kChainBlocks];
  chain.block_digests(d);
  r.digests = {k};
  for (uint64_t x : d) r.digests.push_back(static_cast<int64_t>(x));
  r.frames = frame_row(cfg, k, f.conversions, lock.update(f.locked),
                       heading_turns_from_urad(heading_urad));
}

uint64_t frames_of(double duration_s) {
  return static_cast<uint64_t>(std::llround(duration_s * 100.0));
}

}  // namespace

GenerateSummary generate_vector_set(const Scenario& s, const std::string& dir, bool overwrite,
                                    const Progress& progress, const std::string& note) {
  const uint64_t frames = frames_of(s.duration_s);
  const uint64_t points = frames * (kSamplesPerFrame / kSamplesPerEnvelope) + 2;
  const World world(s.world, s.duration_s);
  const ChainParams cp = chain_params(s);
  const FirmwareSetup fws = firmware_setup(s);

  std::vector<SynthesisPoint> stim(points);
  for (uint64_t j = 0; j < points; ++j) stim[j] = world.point(j);

  vec::VectorSetWriter w(dir, overwrite);
  vec::CsvWriter& stimulus = w.stream("stimulus", kStimulusColumns);
  for (uint64_t j = 0; j < points; ++j) stimulus.row(stimulus_row(j, stim[j]));
  vec::CsvWriter& truth = w.stream("truth", kTruthColumns);
  vec::CsvWriter& lockin = w.stream("lockin", kLockinColumns);
  vec::CsvWriter& adc = w.stream("adc", kAdcColumns);
  vec::CsvWriter& pll = w.stream("pll", kPllColumns);
  vec::CsvWriter& digests = w.stream("digests", digest_columns());
  vec::CsvWriter& frames_out = w.stream("frames", frames_columns());

  Chain chain(cp);
  const PointSource src = [&stim](uint64_t j) {
    if (j >= stim.size()) throw std::logic_error("generate: envelope point past the stimulus");
    return stim[j];
  };
  GenerateSummary sum;
  sum.dir = dir;
  sum.frames = frames;
  uint64_t locked[kNumCarriers] = {0, 0};
  ChainFrame f;
  FrameRows rows;
  FrameLock lock;
  for (uint64_t k = 0; k < frames; ++k) {
    chain.run_frame(src, f);
    const Truth t = world.truth_at((static_cast<double>(k) + 0.5) / 100.0);
    frame_rows(chain, f, fws.config, lock, t.heading_urad, rows);
    for (const auto& r : rows.lockin) lockin.row(r);
    for (const auto& r : rows.adc) adc.row(r);
    for (const auto& r : rows.pll) pll.row(r);
    digests.row(rows.digests);
    truth.row({static_cast<int64_t>(k), t.t_us, t.x_um, t.y_um, t.z_um, t.heading_urad, t.roll_urad,
               t.pitch_urad});
    frames_out.row(rows.frames);
    sum.conversions += f.conversions.size();
    for (int c = 0; c < kNumCarriers; ++c) {
      locked[c] += f.locked[c] ? 1 : 0;
      if (!f.locked[c]) continue;
      for (const ChainConversion& x : f.conversions) {
        if (x.channel / kNumPhotodiodes == c && x.code == kAdcMaxCode) {
          ++sum.saturated_codes;
        }
      }
    }
    if (progress && ((k + 1) % 20 == 0 || k + 1 == frames)) progress(k + 1, frames);
  }
  for (int c = 0; c < kNumCarriers; ++c) {
    sum.locked_fraction[c] = frames ? static_cast<double>(locked[c]) / double(frames) : 0.0;
  }

  nlohmann::json m;
  m["generator"] = {{"name", kGenerator}, {"version", kGeneratorVersion}};
  m["note"] = note;
  m["scenario"] = {{"name", s.name},
                   {"description", s.description},
                   {"toml", s.source_toml},
                   {"duration_s", s.duration_s}};
  m["seeds"] = {{"scenario", s.seed},
                {"noise", cp.synth.noise.seed},
                {"adc", cp.adc.seed},
                {"world", s.world.seed}};
  m["rates"] = {{"fs_hz", kFs},
                {"frame_samples", kSamplesPerFrame},
                {"envelope_samples", kSamplesPerEnvelope},
                {"frames", frames}};
  m["q_formats"] = {{"voltage", "Q4.27 (1 V = 2^27)"},
                    {"current", "int32 picoamperes"},
                    {"lock_metric", "Q2.30"},
                    {"freq_word", "uint32, f = w * fs / 2^32"},
                    {"digests", "FNV-1a 64 as int64 (the uint64 bit pattern)"}};
  m["chain"] = vec::chain_params_to_json(cp);
  m["coefficients"] = vec::chain_coeffs_json(cp);
  m["firmware"] = firmware_setup_to_json(fws);
  if (!std::isnan(s.accuracy.budget_p95_mm)) {
    nlohmann::json a = {{"budget_p95_mm", s.accuracy.budget_p95_mm},
                        {"carrier", s.accuracy.carrier},
                        {"metric",
                         "95th percentile (nearest rank) of the Euclidean position "
                         "error of the carrier's valid frames against truth.csv"}};
    if (!std::isnan(s.accuracy.paper_sigma_x_mm) && !std::isnan(s.accuracy.paper_sigma_y_mm))
      a["paper_sigma_mm"] = {s.accuracy.paper_sigma_x_mm, s.accuracy.paper_sigma_y_mm};
    m["accuracy"] = a;
  }
  m["summary"] = {{"conversions", sum.conversions},
                  {"locked_fraction", {sum.locked_fraction[0], sum.locked_fraction[1]}},
                  {"full_scale_codes_while_locked", sum.saturated_codes}};
  w.commit(m);
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.is_regular_file()) sum.bytes += e.file_size();
  }
  return sum;
}

namespace {

// Compares one golden stream against regenerated rows; records the first difference.
class StreamComparer {
 public:
  StreamComparer(std::string block, std::string stream, const vec::Table& golden)
      : golden_(golden) {
    check_.block = std::move(block);
    check_.stream = std::move(stream);
    check_.passed = true;
  }
  void add(const std::vector<int64_t>& row) {
    const size_t i = next_++;
    if (!check_.passed) return;
    if (i >= golden_.rows()) {
      fail(i, "the golden stream ends at row " + std::to_string(golden_.rows()) +
                  " but the chain produced more rows");
      return;
    }
    for (size_t c = 0; c < row.size(); ++c) {
      if (golden_.at(i, c) != row[c]) {
        check_.column = golden_.columns[c];
        check_.expected = golden_.at(i, c);
        check_.got = row[c];
        std::ostringstream os;
        os << check_.stream << ".csv row " << (i + 1) << " (frame " << row[0];
        if (golden_.columns.size() > 1 && golden_.columns[1] == "sample")
          os << ", sample " << row[1];
        if (golden_.columns.size() > 2 && golden_.columns[2] == "channel")
          os << ", channel " << row[2];
        os << "), column '" << check_.column << "': expected " << check_.expected << ", got "
           << check_.got;
        fail(i, os.str());
        return;
      }
    }
  }
  StreamCheck finish() {
    if (check_.passed && next_ != golden_.rows()) {
      fail(next_, "the golden stream has " + std::to_string(golden_.rows()) +
                      " rows, the chain produced " + std::to_string(next_));
    }
    check_.rows = golden_.rows();
    return check_;
  }

 private:
  void fail(size_t i, const std::string& msg) {
    check_.passed = false;
    check_.message = msg;
    if (i < golden_.rows()) {
      check_.frame = golden_.at(i, 0);
      if (golden_.columns.size() > 1 && golden_.columns[1] == "sample") {
        check_.sample = golden_.at(i, 1);
      }
    }
  }
  const vec::Table& golden_;
  StreamCheck check_;
  size_t next_ = 0;
};

}  // namespace

VerifyReport verify_vector_set(const std::string& dir, const Progress& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  VerifyReport rep;
  rep.dir = dir;
  try {
    const vec::VectorSet vs(dir);  // checks format version and every checksum
    const nlohmann::json& m = vs.manifest();
    rep.name = m.at("scenario").at("name").get<std::string>();
    const ChainParams cp = vec::chain_params_from_json(m.at("chain"), "manifest.chain");

    // The integer design must come out the same here as where the set was made.
    StreamCheck design;
    design.block = "design";
    design.stream = "manifest.coefficients";
    design.passed = vec::chain_coeffs_json(cp) == m.at("coefficients");
    if (!design.passed) {
      design.message =
          "the chain's integer coefficients designed on this platform differ from the ones "
          "recorded in the manifest (libm differences?): the golden streams cannot be reproduced "
          "here";
    }
    rep.checks.push_back(design);

    const vec::Table stim = vs.load("stimulus");
    if (stim.columns != kStimulusColumns) {
      throw vec::VectorSetError(dir + "/stimulus.csv: unexpected columns");
    }
    std::vector<SynthesisPoint> points(stim.rows());
    for (size_t j = 0; j < stim.rows(); ++j) {
      if (stim.at(j, 0) != static_cast<int64_t>(j)) {
        throw vec::VectorSetError(dir + "/stimulus.csv row " + std::to_string(j + 2) +
                                  ": column 'j' must count 0, 1, 2, ...");
      }
      SynthesisPoint& p = points[j];
      for (int c = 0; c < kNumCarriers; ++c) {
        for (int pd = 0; pd < kNumPhotodiodes; ++pd) {
          p.env[pd][c] = static_cast<int32_t>(stim.at(j, 1 + static_cast<size_t>(3 * c + pd)));
        }
      }
      for (int pd = 0; pd < kNumPhotodiodes; ++pd) {
        p.ambient[pd] = static_cast<int32_t>(stim.at(j, 7 + static_cast<size_t>(pd)));
      }
    }
    const uint64_t frames = m.at("rates").at("frames").get<uint64_t>();
    if (points.size() < frames * (kSamplesPerFrame / kSamplesPerEnvelope) + 2) {
      throw vec::VectorSetError(dir + "/stimulus.csv has " + std::to_string(points.size()) +
                                " rows, too few for " + std::to_string(frames) + " frames");
    }

    const vec::Table g_lockin = vs.load("lockin"), g_adc = vs.load("adc"), g_pll = vs.load("pll"),
                     g_dig = vs.load("digests"), g_frames = vs.load("frames"),
                     truth = vs.load("truth");
    StreamComparer c_lockin("lockin", "lockin", g_lockin), c_adc("adc", "adc", g_adc),
        c_pll("pll", "pll", g_pll), c_dig("all", "digests", g_dig),
        c_frames("firmware", "frames", g_frames);
    const FirmwareSetup fws = firmware_setup_from_json(m.at("firmware"), "manifest.firmware");
    const size_t t_heading = truth.col("heading_urad");
    if (truth.rows() != frames) {
      throw vec::VectorSetError(dir + "/truth.csv has " + std::to_string(truth.rows()) +
                                " rows, the manifest says " + std::to_string(frames) + " frames");
    }

    Chain chain(cp);
    const PointSource src = [&points](uint64_t j) {
      if (j >= points.size()) throw vec::VectorSetError("stimulus.csv ends too early");
      return points[j];
    };
    ChainFrame f;
    FrameRows rows;
    FrameLock lock;
    for (uint64_t k = 0; k < frames; ++k) {
      chain.run_frame(src, f);
      frame_rows(chain, f, fws.config, lock, truth.at(k, t_heading), rows);
      for (const auto& r : rows.lockin) c_lockin.add(r);
      for (const auto& r : rows.adc) c_adc.add(r);
      for (const auto& r : rows.pll) c_pll.add(r);
      // The first differing checkpoint names the first block whose state diverged.
      if (rep.first_divergent_checkpoint < 0 && k < g_dig.rows()) {
        for (int b = 0; b < kChainBlocks; ++b) {
          if (g_dig.at(k, 1 + static_cast<size_t>(b)) != rows.digests[1 + static_cast<size_t>(b)]) {
            rep.first_divergent_checkpoint = static_cast<int64_t>(k);
            rep.first_divergent_block = kChainBlockNames[b];
            break;
          }
        }
      }
      c_dig.add(rows.digests);
      c_frames.add(rows.frames);
      if (progress && ((k + 1) % 50 == 0 || k + 1 == frames)) progress(k + 1, frames);
    }
    rep.checks.push_back(c_lockin.finish());
    rep.checks.push_back(c_adc.finish());
    rep.checks.push_back(c_pll.finish());
    StreamCheck dig = c_dig.finish();
    if (!dig.passed && rep.first_divergent_checkpoint >= 0) {
      dig.block = rep.first_divergent_block;
      dig.message = "state of block '" + rep.first_divergent_block +
                    "' first differs at the checkpoint after frame " +
                    std::to_string(rep.first_divergent_checkpoint) + " (" + dig.message + ")";
    }
    rep.checks.push_back(dig);
    rep.checks.push_back(c_frames.finish());
    rep.ok = std::all_of(rep.checks.begin(), rep.checks.end(),
                         [](const StreamCheck& c) { return c.passed; });
  } catch (const std::exception& e) {
    rep.ok = false;
    rep.error = e.what();
  }
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return rep;
}

namespace {

std::string xml_escape(const std::string& s) {
  return sim::xml_escape(s, true);  // every use here is an attribute value
}

}  // namespace

std::string junit_xml(const std::vector<VerifyReport>& reports) {
  std::ostringstream o;
  size_t tests = 0, failures = 0;
  for (const auto& r : reports) {
    tests += r.error.empty() ? r.checks.size() : 1;
    if (!r.error.empty()) ++failures;
    for (const auto& c : r.checks) failures += c.passed ? 0 : 1;
  }
  o << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<testsuites name=\"hypercube verify\" tests=\""
    << tests << "\" failures=\"" << failures << "\">\n";
  for (const auto& r : reports) {
    const std::string name = r.name.empty() ? r.dir : r.name;
    size_t f = r.error.empty() ? 0 : 1;
    for (const auto& c : r.checks) f += c.passed ? 0 : 1;
    o << "  <testsuite name=\"" << xml_escape(name) << "\" tests=\""
      << (r.error.empty() ? r.checks.size() : 1) << "\" failures=\"" << f << "\" time=\""
      << r.seconds << "\">\n";
    if (!r.error.empty()) {
      o << "    <testcase classname=\"" << xml_escape(name) << "\" name=\"read\">\n"
        << "      <failure message=\"" << xml_escape(r.error) << "\"/>\n    </testcase>\n";
    }
    for (const auto& c : r.checks) {
      o << "    <testcase classname=\"" << xml_escape(name) << "\" name=\""
        << xml_escape(c.block + "." + c.stream) << "\">";
      if (!c.passed) o << "\n      <failure message=\"" << xml_escape(c.message) << "\"/>\n    ";
      o << "</testcase>\n";
    }
    o << "  </testsuite>\n";
  }
  o << "</testsuites>\n";
  return o.str();
}

nlohmann::json reports_json(const std::vector<VerifyReport>& reports) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& r : reports) {
    nlohmann::json j = {
        {"dir", r.dir}, {"name", r.name}, {"ok", r.ok}, {"error", r.error}, {"seconds", r.seconds}};
    if (r.first_divergent_checkpoint >= 0) {
      j["first_divergent_checkpoint"] = {{"frame", r.first_divergent_checkpoint},
                                         {"block", r.first_divergent_block}};
    }
    nlohmann::json cs = nlohmann::json::array();
    for (const auto& c : r.checks) {
      nlohmann::json x = {
          {"block", c.block}, {"stream", c.stream}, {"passed", c.passed}, {"rows", c.rows}};
      if (!c.passed) {
        x["message"] = c.message;
        x["frame"] = c.frame;
        x["sample"] = c.sample;
        x["column"] = c.column;
        x["expected"] = c.expected;
        x["got"] = c.got;
      }
      cs.push_back(x);
    }
    j["checks"] = cs;
    a.push_back(j);
  }
  return {{"sets", a},
          {"ok", std::all_of(reports.begin(), reports.end(),
                             [](const VerifyReport& r) { return r.ok; })}};
}

}  // namespace hc::sim
