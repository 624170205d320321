// Chain parameters as JSON: exact round trips, strict reading, the integer coefficients.
#include "sim/chain_json.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <functional>

using namespace hc;
using namespace hc::vec;
using nlohmann::json;

namespace {

template <typename F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const VectorSetError& e) {
    return e.what();
  }
  return "";
}

// Every double field of p, as bit patterns (a round trip must reproduce each one exactly).
std::vector<uint64_t> double_bits(const ChainParams& p) {
  const std::vector<double> v = {p.synth.noise.temperature_k,
                                 p.synth.noise.rf_ohm,
                                 p.synth.noise.amp_floor_pa_rthz,
                                 p.tia.rf_ohm,
                                 p.tia.cf_farad,
                                 p.tia.hp_hz,
                                 p.tia.rail_v,
                                 p.bandpass.f0_hz,
                                 p.bandpass.q,
                                 p.bandpass.gain,
                                 p.bandpass.rail_v,
                                 p.pll.carrier_hz,
                                 p.pll.fn_hz,
                                 p.pll.zeta,
                                 p.pll.tuning_range,
                                 p.pll.ripple_pole_hz,
                                 p.pll.lock_tau_s,
                                 p.pll.lock_assert,
                                 p.pll.lock_deassert,
                                 p.pll.hysteresis_v,
                                 p.lockin.lpf_hz,
                                 p.lockin.gain,
                                 p.lockin.rail_lo_v,
                                 p.lockin.rail_hi_v,
                                 p.adc.vref_v,
                                 p.adc.offset_lsb,
                                 p.adc.gain_error,
                                 p.adc.noise_lsb,
                                 p.nominal_hz[0],
                                 p.nominal_hz[1]};
  std::vector<uint64_t> bits;
  for (double d : v) bits.push_back(std::bit_cast<uint64_t>(d));
  return bits;
}

// Parameters with awkward values in every field kind (still accepted by the blocks).
ChainParams awkward() {
  ChainParams p = ChainParams::robot();
  p.synth.led[0].freq_mhz = 5000123;
  p.synth.led[1].phase0 = 0xFFFFFFFFu;
  p.synth.led[1].duty_threshold = 0x7FFFFFFFu;
  p.synth.dark_pa = -1;  // the reader does not validate; the blocks do
  p.synth.flicker.harmonics_q15 = {32768, -3277, 1};
  p.synth.ballast = BallastParams::fluorescent();
  p.synth.pwm = PwmParams::led_lamp();
  p.synth.noise.seed = 0xFFFFFFFFFFFFFFFFull;
  p.synth.noise.temperature_k = 300.0 + 1.0 / 3.0;
  p.synth.noise.amp_floor_pa_rthz = 0.1 + 0.2;
  p.tia.cf_farad = 9.87654321e-12;
  p.tia.hp_hz = std::nextafter(300.0, 400.0);
  p.bandpass.q = 5.000000000000001;
  p.pll.fn_hz = 99.99999999999999;
  p.pll.zeta = 1.0 / std::sqrt(2.0);
  p.pll.hysteresis_v = 5e-324;  // the smallest denormal
  p.lockin.rail_lo_v = -0.0;
  p.lockin.mixer = MixerKind::Sine;
  p.adc = adc_datasheet_typical(3);
  p.adc.gain_error = -1.2345678901234567e-3;
  p.adc.stream = 0x8000000000000000ull;
  p.schedule.round = {5, 4, 3, 2, 1, 0, kAdcIdle, kAdcIdle};
  p.nominal_hz[0] = 5000.000000000001;
  p.trace_decimation = 0xFFFFFFFFu;
  return p;
}

// Through text, as in a manifest.
ChainParams through_text(const ChainParams& p) {
  return chain_params_from_json(json::parse(chain_params_to_json(p).dump(2)), "chain");
}

TEST(ChainJsonTest, RoundTripThroughTextGivesBitIdenticalDoubles) {
  for (const ChainParams& p :
       {ChainParams(), ChainParams::xy_table(), ChainParams::robot(), awkward()}) {
    const ChainParams q = through_text(p);
    EXPECT_EQ(double_bits(q), double_bits(p));
    EXPECT_EQ(chain_params_to_json(q).dump(), chain_params_to_json(p).dump());
  }
}

TEST(ChainJsonTest, RoundTripKeepsEveryIntegerField) {
  const ChainParams p = awkward();
  const ChainParams q = through_text(p);
  EXPECT_EQ(q.synth.led[0].freq_mhz, 5000123u);
  EXPECT_EQ(q.synth.led[1].phase0, 0xFFFFFFFFu);
  EXPECT_EQ(q.synth.led[1].duty_threshold, 0x7FFFFFFFu);
  EXPECT_EQ(q.synth.led[0].area_sampled, true);
  EXPECT_EQ(q.synth.dark_pa, -1);
  EXPECT_EQ(q.synth.flicker.harmonics_q15, (std::vector<int32_t>{32768, -3277, 1}));
  EXPECT_EQ(q.synth.ballast.depth_q15, 3277);
  EXPECT_EQ(q.synth.pwm.depth_q15, 16384);
  EXPECT_EQ(q.synth.noise.seed, 0xFFFFFFFFFFFFFFFFull);
  EXPECT_EQ(q.lockin.mixer, MixerKind::Sine);
  EXPECT_EQ(q.adc.transitions_q27, p.adc.transitions_q27);
  EXPECT_EQ(q.adc.transitions_q27.size(), 1023u);
  EXPECT_EQ(q.adc.seed, 3u);
  EXPECT_EQ(q.adc.stream, 0x8000000000000000ull);
  EXPECT_EQ(q.schedule.round, p.schedule.round);
  EXPECT_EQ(q.schedule.prescaler, 128u);
  EXPECT_EQ(q.trace_decimation, 0xFFFFFFFFu);
  EXPECT_TRUE(std::signbit(q.lockin.rail_lo_v));
}

TEST(ChainJsonTest, ChainFromRoundTrippedParamsGivesTheSameDigests) {
  ChainParams p = ChainParams::robot();
  p.adc = adc_datasheet_typical(5);
  p.lockin.gain = 47.123456789;
  p.pll.fn_hz = 101.0 / 3.0 * 3.0;
  const ChainParams q = through_text(p);
  const PointSource src = [](uint64_t j) {
    SynthesisPoint pt{};
    for (int pd = 0; pd < kNumPhotodiodes; ++pd) {
      pt.env[pd][0] = 80000 + 1000 * pd + static_cast<int32_t>(j % 7);
      pt.env[pd][1] = 60000 - 2000 * pd;
      pt.ambient[pd] = 500000;
    }
    return pt;
  };
  Chain a(p), b(q);
  ChainFrame fa, fb;
  for (int f = 0; f < 3; ++f) {
    a.run_frame(src, fa);
    b.run_frame(src, fb);
    EXPECT_EQ(fb.state_digest, fa.state_digest) << "frame " << f;
    ASSERT_EQ(fb.conversions.size(), fa.conversions.size());
    for (size_t i = 0; i < fa.conversions.size(); ++i) {
      EXPECT_EQ(fb.conversions[i].code, fa.conversions[i].code) << "frame " << f << " #" << i;
    }
  }
}

TEST(ChainJsonTest, AdlHooksConvertTheWholeParams) {
  const ChainParams p = awkward();
  const json j = p;
  EXPECT_EQ(j["pll"]["fn_hz"], p.pll.fn_hz);
  EXPECT_EQ(j["lockin"]["mixer"], "sine");
  const ChainParams q = j.get<ChainParams>();
  EXPECT_EQ(double_bits(q), double_bits(p));
  const PllParams pll = j["pll"].get<PllParams>();
  EXPECT_EQ(std::bit_cast<uint64_t>(pll.fn_hz), std::bit_cast<uint64_t>(p.pll.fn_hz));
}

TEST(ChainJsonTest, MixerKindsAreNamedStrings) {
  for (MixerKind k : {MixerKind::Square, MixerKind::SquareSampled, MixerKind::Sine}) {
    EXPECT_EQ(mixer_kind_from_name(mixer_kind_name(k), "x"), k);
  }
  EXPECT_STREQ(mixer_kind_name(MixerKind::SquareSampled), "square_sampled");
  json j = chain_params_to_json(ChainParams());
  j["lockin"]["mixer"] = "Square";
  const std::string msg = error_of([&] { chain_params_from_json(j, "manifest.chain"); });
  EXPECT_NE(msg.find("manifest.chain.lockin.mixer: unknown mixer \"Square\"; expected \"square\", "
                     "\"square_sampled\" or \"sine\""),
            std::string::npos)
      << msg;
}

// The message chain_params_from_json gives after `edit` of the default JSON.
std::string error_after(const std::function<void(json&)>& edit) {
  json j = chain_params_to_json(ChainParams());
  edit(j);
  return error_of([&] { chain_params_from_json(j, "manifest.chain"); });
}

TEST(ChainJsonTest, MissingKeyIsNamedByItsPath) {
  const std::string msg = error_after([](json& j) { j["pll"].erase("fn_hz"); });
  EXPECT_NE(msg.find("manifest.chain.pll.fn_hz: missing"), std::string::npos) << msg;
  EXPECT_NE(error_after([](json& j) { j.erase("adc"); }).find("manifest.chain.adc: missing"),
            std::string::npos);
}

TEST(ChainJsonTest, WrongTypeIsNamedByItsPath) {
  std::string msg = error_after([](json& j) { j["pll"]["fn_hz"] = "fast"; });
  EXPECT_NE(msg.find("manifest.chain.pll.fn_hz: expected a number, got \"fast\""),
            std::string::npos)
      << msg;
  msg = error_after([](json& j) { j["synth"]["noise"]["seed"] = -1; });
  EXPECT_NE(
      msg.find("manifest.chain.synth.noise.seed: expected an unsigned 64-bit integer, got -1"),
      std::string::npos)
      << msg;
  msg = error_after([](json& j) { j["synth"]["led"][1]["phase0"] = 4294967296ull; });
  EXPECT_NE(msg.find("manifest.chain.synth.led[1].phase0: expected an unsigned 32-bit integer"),
            std::string::npos)
      << msg;
  msg = error_after([](json& j) { j["synth"]["dark_pa"] = 1.5; });
  EXPECT_NE(msg.find("manifest.chain.synth.dark_pa: expected a 32-bit integer, got 1.5"),
            std::string::npos)
      << msg;
  msg = error_after([](json& j) { j["synth"]["noise"]["enabled"] = 1; });
  EXPECT_NE(msg.find("manifest.chain.synth.noise.enabled: expected true or false"),
            std::string::npos)
      << msg;
  msg = error_after([](json& j) { j["adc"]["transitions_q27"] = {1, 2, "x"}; });
  EXPECT_NE(msg.find("manifest.chain.adc.transitions_q27[2]: expected a 32-bit integer"),
            std::string::npos)
      << msg;
  msg = error_after([](json& j) { j["tia"] = 3; });
  EXPECT_NE(msg.find("manifest.chain.tia: expected an object, got 3"), std::string::npos) << msg;
}

TEST(ChainJsonTest, FixedSizeArraysMustHaveTheirSize) {
  std::string msg = error_after([](json& j) { j["synth"]["led"].erase(1); });
  EXPECT_NE(msg.find("manifest.chain.synth.led: expected an array of 2 entries, got 1"),
            std::string::npos)
      << msg;
  msg = error_after([](json& j) { j["nominal_hz"] = 11000.0; });
  EXPECT_NE(msg.find("manifest.chain.nominal_hz: expected an array"), std::string::npos) << msg;
}

TEST(ChainJsonTest, UnknownKeyIsAnError) {
  const std::string msg = error_after([](json& j) { j["pll"]["fn"] = 100.0; });
  EXPECT_NE(msg.find("manifest.chain.pll.fn: unknown key (the keys here are "), std::string::npos)
      << msg;
  EXPECT_NE(msg.find("fn_hz"), std::string::npos) << msg;
}

// Walks j and fails on any non-integer leaf.
void expect_integers_only(const json& j, const std::string& path) {
  if (j.is_object()) {
    for (const auto& [k, v] : j.items()) expect_integers_only(v, path + "." + k);
  } else if (j.is_array()) {
    for (size_t i = 0; i < j.size(); ++i)
      expect_integers_only(j[i], path + "[" + std::to_string(i) + "]");
  } else {
    EXPECT_TRUE(j.is_number_integer()) << path << " = " << j.dump();
  }
}

TEST(ChainJsonTest, SharedCentreFrequenciesTheCarrierRuleOverridesMustKeepTheirDefault) {
  // Carrier c's band-pass and PLL are tuned to nominal_hz[c] (bandpass_for, pll_for): a manifest
  // claiming another shared f0_hz or carrier_hz would be silently ignored, so it is refused.
  const ChainParams p = ChainParams::xy_table();
  EXPECT_EQ(bandpass_for(p, 0).f0_hz, 11000.0);
  EXPECT_EQ(pll_for(p, 1).carrier_hz, 17000.0);
  EXPECT_EQ(bandpass_for(p, 1).q, p.bandpass.q);
  json j = chain_params_to_json(p);
  EXPECT_EQ(error_of([&] { chain_params_from_json(j, "manifest.chain"); }), "");
  j["bandpass"]["f0_hz"] = 17000.0;
  EXPECT_EQ(error_of([&] { chain_params_from_json(j, "manifest.chain"); }),
            "manifest.chain.bandpass.f0_hz = 17000: each carrier's band-pass and PLL are tuned to "
            "its nominal_hz (dsp/chain.hpp bandpass_for, pll_for), so this field is not used and "
            "must hold its default 11000 (docs/vectors.md, manifest.json: chain)");
  j = chain_params_to_json(p);
  j["pll"]["carrier_hz"] = 5000.0;
  EXPECT_NE(error_of([&] {
              chain_params_from_json(j, "manifest.chain");
            }).find("manifest.chain.pll.carrier_hz = 5000: "),
            std::string::npos);
}

TEST(ChainJsonTest, CoefficientsAreTheBlocksIntegerDesign) {
  const ChainParams p = ChainParams::robot();
  const json c = chain_coeffs_json(p);
  expect_integers_only(c, "coefficients");

  const ChainParams r = resolved(p);
  EXPECT_EQ(c["synthesis"]["led_word"][1], Synthesis(r.synth).coeffs().led_word[1]);
  EXPECT_EQ(c["synthesis"]["k_shot_q32"], Synthesis(r.synth).coeffs().k_shot_q32);
  EXPECT_EQ(c["tia"]["tia"]["b0"], Tia(r.tia).coeffs().tia.b0);
  EXPECT_EQ(c["tia"]["hp_shift"], Tia(r.tia).coeffs().hp_shift);
  ASSERT_EQ(c["bandpass"].size(), 2u);
  BandpassParams bp = r.bandpass;
  bp.f0_hz = 5000.0;
  EXPECT_EQ(c["bandpass"][0]["a1"], Bandpass(bp).coeffs().a1);
  bp.f0_hz = 11000.0;
  EXPECT_EQ(c["bandpass"][1]["a1"], Bandpass(bp).coeffs().a1);
  ASSERT_EQ(c["pll"].size(), 2u);
  PllParams pll = r.pll;
  pll.carrier_hz = 11000.0;
  EXPECT_EQ(c["pll"][1]["w0"], Pll(pll).coeffs().w0);
  EXPECT_EQ(c["pll"][1]["ki"], Pll(pll).coeffs().ki);
  EXPECT_EQ(c["lockin"]["gain"]["mant"], Lockin(r.lockin).coeffs().gain.mant);
  EXPECT_EQ(c["lockin"]["rail_hi_q27"], Lockin(r.lockin).coeffs().rail_hi_q27);
  ASSERT_EQ(c["adc"]["transitions_q27"].size(), 1023u);
  EXPECT_EQ(c["adc"]["transitions_q27"][0], Adc(r.adc).coeffs()[1]);
  EXPECT_EQ(c["adc"]["transitions_q27"][1022], Adc(r.adc).coeffs()[1023]);
  EXPECT_EQ(c["adc"]["noise_sigma_q16"], 0);
  EXPECT_EQ(c["schedule"]["sh_offset_samples"], 6);
  ASSERT_EQ(c["schedule"]["conversions"].size(), 60u);  // 6 channels x 10 rounds
  EXPECT_EQ(c["schedule"]["conversions"][1], json::array({56, 1}));

  const Chain chain(p);
  EXPECT_EQ(chain_coeffs_json(chain), c);
}

}  // namespace
