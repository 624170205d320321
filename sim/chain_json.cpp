#include "sim/chain_json.hpp"

#include <cstdint>
#include <limits>
#include <set>
#include <sstream>
#include <vector>

namespace hc {

using nlohmann::json;

namespace {

[[noreturn]] void fail(const std::string& msg) {
  throw vec::VectorSetError(msg);
}

std::string join_path(const std::string& path, const std::string& key) {
  return path.empty() ? key : path + "." + key;
}

std::string got(const json& j) {
  std::string s;
  try {
    s = j.dump();
  } catch (const json::exception&) {
    s = "an unprintable value";
  }
  if (s.size() > 40) s = s.substr(0, 40) + "...";
  return "got " + s;
}

int64_t int_in(const json& j, const std::string& path, int64_t lo, int64_t hi, const char* what) {
  if (j.is_number_unsigned()) {
    const uint64_t u = j.get<uint64_t>();
    if (u <= static_cast<uint64_t>(hi)) return static_cast<int64_t>(u);
  } else if (j.is_number_integer()) {
    const int64_t v = j.get<int64_t>();
    if (v >= lo && v <= hi) return v;
  }
  fail(path + ": expected " + what + ", " + got(j));
}

uint64_t u64_of(const json& j, const std::string& path) {
  if (!j.is_number_unsigned()) fail(path + ": expected an unsigned 64-bit integer, " + got(j));
  return j.get<uint64_t>();
}

uint32_t u32_of(const json& j, const std::string& path) {
  return static_cast<uint32_t>(
      int_in(j, path, 0, std::numeric_limits<uint32_t>::max(), "an unsigned 32-bit integer"));
}

int32_t i32_of(const json& j, const std::string& path) {
  return static_cast<int32_t>(int_in(j, path, std::numeric_limits<int32_t>::min(),
                                     std::numeric_limits<int32_t>::max(), "a 32-bit integer"));
}

double num_of(const json& j, const std::string& path) {
  if (!j.is_number()) fail(path + ": expected a number, " + got(j));
  return j.get<double>();
}

// A JSON object read key by key; done() rejects keys nobody asked for.
class Obj {
 public:
  Obj(const json& j, std::string path) : j_(j), path_(std::move(path)) {
    if (!j.is_object())
      fail((path_.empty() ? std::string("value") : path_) + ": expected an object, " + got(j));
  }
  std::string path(const char* key) const { return join_path(path_, key); }
  const json& at(const char* key) {
    used_.insert(key);
    const auto it = j_.find(key);
    if (it == j_.end()) fail(path(key) + ": missing");
    return *it;
  }
  double num(const char* key) { return num_of(at(key), path(key)); }
  uint64_t u64(const char* key) { return u64_of(at(key), path(key)); }
  uint32_t u32(const char* key) { return u32_of(at(key), path(key)); }
  int32_t i32(const char* key) { return i32_of(at(key), path(key)); }
  bool boolean(const char* key) {
    const json& v = at(key);
    if (!v.is_boolean()) fail(path(key) + ": expected true or false, " + got(v));
    return v.get<bool>();
  }
  const json& array(const char* key, size_t exact = SIZE_MAX) {
    const json& v = at(key);
    if (!v.is_array()) fail(path(key) + ": expected an array, " + got(v));
    if (exact != SIZE_MAX && v.size() != exact) {
      fail(path(key) + ": expected an array of " + std::to_string(exact) + " entries, got " +
           std::to_string(v.size()));
    }
    return v;
  }
  std::vector<int32_t> i32s(const char* key) {
    const json& v = array(key);
    std::vector<int32_t> out;
    out.reserve(v.size());
    for (size_t i = 0; i < v.size(); ++i) {
      out.push_back(i32_of(v[i], path(key) + "[" + std::to_string(i) + "]"));
    }
    return out;
  }
  void done() const {
    for (const auto& [k, v] : j_.items()) {
      if (used_.count(k)) continue;
      std::string known;
      for (const std::string& u : used_) known += (known.empty() ? "" : ", ") + u;
      fail(join_path(path_, k) + ": unknown key (the keys here are " + known + ")");
    }
  }

 private:
  const json& j_;
  std::string path_;
  std::set<std::string> used_;
};

LedParams read_led(const json& j, const std::string& path) {
  Obj o(j, path);
  LedParams p;
  p.freq_mhz = o.u64("freq_mhz");
  p.duty_threshold = o.u32("duty_threshold");
  p.phase0 = o.u32("phase0");
  p.area_sampled = o.boolean("area_sampled");
  o.done();
  return p;
}

FlickerParams read_flicker(const json& j, const std::string& path) {
  Obj o(j, path);
  FlickerParams p;
  p.mains_mhz = o.u64("mains_mhz");
  p.depth_q15 = o.i32("depth_q15");
  p.harmonics_q15 = o.i32s("harmonics_q15");
  p.phase0 = o.u32("phase0");
  o.done();
  return p;
}

BallastParams read_ballast(const json& j, const std::string& path) {
  Obj o(j, path);
  BallastParams p;
  p.freq_mhz = o.u64("freq_mhz");
  p.depth_q15 = o.i32("depth_q15");
  p.phase0 = o.u32("phase0");
  o.done();
  return p;
}

PwmParams read_pwm(const json& j, const std::string& path) {
  Obj o(j, path);
  PwmParams p;
  p.freq_mhz = o.u64("freq_mhz");
  p.duty_threshold = o.u32("duty_threshold");
  p.depth_q15 = o.i32("depth_q15");
  p.phase0 = o.u32("phase0");
  o.done();
  return p;
}

NoiseParams read_noise(const json& j, const std::string& path) {
  Obj o(j, path);
  NoiseParams p;
  p.enabled = o.boolean("enabled");
  p.seed = o.u64("seed");
  p.temperature_k = o.num("temperature_k");
  p.rf_ohm = o.num("rf_ohm");
  p.amp_floor_pa_rthz = o.num("amp_floor_pa_rthz");
  o.done();
  return p;
}

SynthesisParams read_synth(const json& j, const std::string& path) {
  Obj o(j, path);
  SynthesisParams p;
  const json& led = o.array("led", kNumCarriers);
  for (size_t c = 0; c < kNumCarriers; ++c) {
    p.led[c] = read_led(led[c], o.path("led") + "[" + std::to_string(c) + "]");
  }
  p.dark_pa = o.i32("dark_pa");
  p.flicker = read_flicker(o.at("flicker"), o.path("flicker"));
  p.ballast = read_ballast(o.at("ballast"), o.path("ballast"));
  p.pwm = read_pwm(o.at("pwm"), o.path("pwm"));
  p.noise = read_noise(o.at("noise"), o.path("noise"));
  o.done();
  return p;
}

TiaParams read_tia(const json& j, const std::string& path) {
  Obj o(j, path);
  TiaParams p;
  p.rf_ohm = o.num("rf_ohm");
  p.cf_farad = o.num("cf_farad");
  p.hp_hz = o.num("hp_hz");
  p.rail_v = o.num("rail_v");
  o.done();
  return p;
}

BandpassParams read_bandpass(const json& j, const std::string& path) {
  Obj o(j, path);
  BandpassParams p;
  p.f0_hz = o.num("f0_hz");
  p.q = o.num("q");
  p.gain = o.num("gain");
  p.rail_v = o.num("rail_v");
  o.done();
  return p;
}

PllParams read_pll(const json& j, const std::string& path) {
  Obj o(j, path);
  PllParams p;
  p.carrier_hz = o.num("carrier_hz");
  p.fn_hz = o.num("fn_hz");
  p.zeta = o.num("zeta");
  p.tuning_range = o.num("tuning_range");
  p.ripple_pole_hz = o.num("ripple_pole_hz");
  p.lock_tau_s = o.num("lock_tau_s");
  p.lock_assert = o.num("lock_assert");
  p.lock_deassert = o.num("lock_deassert");
  p.hysteresis_v = o.num("hysteresis_v");
  o.done();
  return p;
}

LockinParams read_lockin(const json& j, const std::string& path) {
  Obj o(j, path);
  LockinParams p;
  p.lpf_hz = o.num("lpf_hz");
  p.gain = o.num("gain");
  p.rail_lo_v = o.num("rail_lo_v");
  p.rail_hi_v = o.num("rail_hi_v");
  const json& m = o.at("mixer");
  if (!m.is_string()) fail(o.path("mixer") + ": expected a string, " + got(m));
  p.mixer = vec::mixer_kind_from_name(m.get<std::string>(), o.path("mixer"));
  o.done();
  return p;
}

AdcParams read_adc(const json& j, const std::string& path) {
  Obj o(j, path);
  AdcParams p;
  p.vref_v = o.num("vref_v");
  p.offset_lsb = o.num("offset_lsb");
  p.gain_error = o.num("gain_error");
  p.noise_lsb = o.num("noise_lsb");
  p.seed = o.u64("seed");
  p.stream = o.u64("stream");
  p.transitions_q27 = o.i32s("transitions_q27");
  o.done();
  return p;
}

AdcScheduleParams read_schedule(const json& j, const std::string& path) {
  Obj o(j, path);
  AdcScheduleParams p;
  p.f_cpu_hz = o.u32("f_cpu_hz");
  p.prescaler = o.u32("prescaler");
  p.slot_samples = o.u32("slot_samples");
  const std::vector<int32_t> round = o.i32s("round");
  p.round.assign(round.begin(), round.end());
  p.num_channels = o.u32("num_channels");
  p.rounds_per_frame = o.u32("rounds_per_frame");
  p.frame_samples = o.u32("frame_samples");
  p.sh_delay_adc_clocks = o.u32("sh_delay_adc_clocks");
  o.done();
  return p;
}

// A field the per-carrier rule does not use must hold its block's default.
void check_unused_default(double v, double def, const std::string& path) {
  if (v == def) return;
  std::ostringstream m;
  m.precision(17);
  m << path << " = " << v << ": each carrier's band-pass and PLL are tuned to its nominal_hz "
    << "(dsp/chain.hpp bandpass_for, pll_for), so this field is not used and must hold its "
    << "default " << def << " (docs/vectors.md, manifest.json: chain)";
  throw vec::VectorSetError(m.str());
}

ChainParams read_chain(const json& j, const std::string& path) {
  Obj o(j, path);
  ChainParams p;
  p.synth = read_synth(o.at("synth"), o.path("synth"));
  p.tia = read_tia(o.at("tia"), o.path("tia"));
  p.bandpass = read_bandpass(o.at("bandpass"), o.path("bandpass"));
  p.pll = read_pll(o.at("pll"), o.path("pll"));
  p.lockin = read_lockin(o.at("lockin"), o.path("lockin"));
  p.adc = read_adc(o.at("adc"), o.path("adc"));
  p.schedule = read_schedule(o.at("schedule"), o.path("schedule"));
  const json& nom = o.array("nominal_hz", kNumCarriers);
  for (size_t c = 0; c < kNumCarriers; ++c) {
    p.nominal_hz[c] = num_of(nom[c], o.path("nominal_hz") + "[" + std::to_string(c) + "]");
  }
  p.trace_decimation = o.u32("trace_decimation");
  o.done();
  // The per-carrier rule (dsp/chain.hpp bandpass_for, pll_for) tunes each carrier to
  // nominal_hz; a manifest claiming another shared centre frequency would be silently ignored.
  check_unused_default(p.bandpass.f0_hz, BandpassParams{}.f0_hz, o.path("bandpass") + ".f0_hz");
  check_unused_default(p.pll.carrier_hz, PllParams{}.carrier_hz, o.path("pll") + ".carrier_hz");
  return p;
}

json biquad_json(const BiquadCoeffs& c) {
  return {{"b0", c.b0}, {"b1", c.b1},       {"b2", c.b2}, {"b3", c.b3}, {"a1", c.a1},
          {"a2", c.a2}, {"shift", c.shift}, {"lo", c.lo}, {"hi", c.hi}};
}

json lockin_coeff_json(const LockinCoeff& c) {
  return {{"mant", c.mant}, {"shift", c.shift}};
}

}  // namespace

void to_json(json& j, const LedParams& p) {
  j = {{"freq_mhz", p.freq_mhz},
       {"duty_threshold", p.duty_threshold},
       {"phase0", p.phase0},
       {"area_sampled", p.area_sampled}};
}
void to_json(json& j, const FlickerParams& p) {
  j = {{"mains_mhz", p.mains_mhz},
       {"depth_q15", p.depth_q15},
       {"harmonics_q15", p.harmonics_q15},
       {"phase0", p.phase0}};
}
void to_json(json& j, const BallastParams& p) {
  j = {{"freq_mhz", p.freq_mhz}, {"depth_q15", p.depth_q15}, {"phase0", p.phase0}};
}
void to_json(json& j, const PwmParams& p) {
  j = {{"freq_mhz", p.freq_mhz},
       {"duty_threshold", p.duty_threshold},
       {"depth_q15", p.depth_q15},
       {"phase0", p.phase0}};
}
void to_json(json& j, const NoiseParams& p) {
  j = {{"enabled", p.enabled},
       {"seed", p.seed},
       {"temperature_k", p.temperature_k},
       {"rf_ohm", p.rf_ohm},
       {"amp_floor_pa_rthz", p.amp_floor_pa_rthz}};
}
void to_json(json& j, const SynthesisParams& p) {
  json led = json::array();
  for (const LedParams& l : p.led) led.push_back(l);
  j = {{"led", led},           {"dark_pa", p.dark_pa}, {"flicker", p.flicker},
       {"ballast", p.ballast}, {"pwm", p.pwm},         {"noise", p.noise}};
}
void to_json(json& j, const TiaParams& p) {
  j = {{"rf_ohm", p.rf_ohm}, {"cf_farad", p.cf_farad}, {"hp_hz", p.hp_hz}, {"rail_v", p.rail_v}};
}
void to_json(json& j, const BandpassParams& p) {
  j = {{"f0_hz", p.f0_hz}, {"q", p.q}, {"gain", p.gain}, {"rail_v", p.rail_v}};
}
void to_json(json& j, const PllParams& p) {
  j = {{"carrier_hz", p.carrier_hz},
       {"fn_hz", p.fn_hz},
       {"zeta", p.zeta},
       {"tuning_range", p.tuning_range},
       {"ripple_pole_hz", p.ripple_pole_hz},
       {"lock_tau_s", p.lock_tau_s},
       {"lock_assert", p.lock_assert},
       {"lock_deassert", p.lock_deassert},
       {"hysteresis_v", p.hysteresis_v}};
}
void to_json(json& j, const LockinParams& p) {
  j = {{"lpf_hz", p.lpf_hz},
       {"gain", p.gain},
       {"rail_lo_v", p.rail_lo_v},
       {"rail_hi_v", p.rail_hi_v},
       {"mixer", vec::mixer_kind_name(p.mixer)}};
}
void to_json(json& j, const AdcParams& p) {
  j = {{"vref_v", p.vref_v},
       {"offset_lsb", p.offset_lsb},
       {"gain_error", p.gain_error},
       {"noise_lsb", p.noise_lsb},
       {"seed", p.seed},
       {"stream", p.stream},
       {"transitions_q27", p.transitions_q27}};
}
void to_json(json& j, const AdcScheduleParams& p) {
  j = {{"f_cpu_hz", p.f_cpu_hz},           {"prescaler", p.prescaler},
       {"slot_samples", p.slot_samples},   {"round", p.round},
       {"num_channels", p.num_channels},   {"rounds_per_frame", p.rounds_per_frame},
       {"frame_samples", p.frame_samples}, {"sh_delay_adc_clocks", p.sh_delay_adc_clocks}};
}
void to_json(json& j, const ChainParams& p) {
  j = {{"synth", p.synth},
       {"tia", p.tia},
       {"bandpass", p.bandpass},
       {"pll", p.pll},
       {"lockin", p.lockin},
       {"adc", p.adc},
       {"schedule", p.schedule},
       {"nominal_hz", json::array({p.nominal_hz[0], p.nominal_hz[1]})},
       {"trace_decimation", p.trace_decimation}};
}

void from_json(const json& j, LedParams& p) {
  p = read_led(j, "led");
}
void from_json(const json& j, FlickerParams& p) {
  p = read_flicker(j, "flicker");
}
void from_json(const json& j, BallastParams& p) {
  p = read_ballast(j, "ballast");
}
void from_json(const json& j, PwmParams& p) {
  p = read_pwm(j, "pwm");
}
void from_json(const json& j, NoiseParams& p) {
  p = read_noise(j, "noise");
}
void from_json(const json& j, SynthesisParams& p) {
  p = read_synth(j, "synth");
}
void from_json(const json& j, TiaParams& p) {
  p = read_tia(j, "tia");
}
void from_json(const json& j, BandpassParams& p) {
  p = read_bandpass(j, "bandpass");
}
void from_json(const json& j, PllParams& p) {
  p = read_pll(j, "pll");
}
void from_json(const json& j, LockinParams& p) {
  p = read_lockin(j, "lockin");
}
void from_json(const json& j, AdcParams& p) {
  p = read_adc(j, "adc");
}
void from_json(const json& j, AdcScheduleParams& p) {
  p = read_schedule(j, "schedule");
}
void from_json(const json& j, ChainParams& p) {
  p = read_chain(j, "chain");
}

}  // namespace hc

namespace hc::vec {

using nlohmann::json;

const char* mixer_kind_name(MixerKind k) {
  switch (k) {
    case MixerKind::Square:
      return "square";
    case MixerKind::SquareSampled:
      return "square_sampled";
    case MixerKind::Sine:
      return "sine";
  }
  return "square";
}

MixerKind mixer_kind_from_name(const std::string& name, const std::string& path) {
  if (name == "square") return MixerKind::Square;
  if (name == "square_sampled") return MixerKind::SquareSampled;
  if (name == "sine") return MixerKind::Sine;
  throw VectorSetError(path + ": unknown mixer \"" + name.substr(0, 40) +
                       "\"; expected \"square\", \"square_sampled\" or \"sine\"");
}

json chain_params_to_json(const ChainParams& p) {
  return json(p);
}

ChainParams chain_params_from_json(const json& j, const std::string& path) {
  return read_chain(j, path);
}

json chain_coeffs_json(const ChainParams& params) {
  const ChainParams p = resolved(params);
  json out = json::object();

  const Synthesis synth(p.synth);
  const SynthesisCoeffs& s = synth.coeffs();
  out["synthesis"] = {{"led_word", {s.led_word[0], s.led_word[1]}},
                      {"led_threshold", {s.led_threshold[0], s.led_threshold[1]}},
                      {"flicker_word", s.flicker_word},
                      {"ballast_word", s.ballast_word},
                      {"pwm_word", s.pwm_word},
                      {"pwm_threshold", s.pwm_threshold},
                      {"pwm_on_q30", s.pwm_on_q30},
                      {"pwm_off_q30", s.pwm_off_q30},
                      {"k_shot_q32", s.k_shot_q32},
                      {"floor_q32", s.floor_q32}};

  const Tia tia(p.tia);
  const TiaCoeffs& t = tia.coeffs();
  out["tia"] = {
      {"tia", biquad_json(t.tia)}, {"hp_c", t.hp_c}, {"hp_shift", t.hp_shift}, {"rail", t.rail}};

  json bp = json::array(), pll = json::array();
  for (int c = 0; c < kNumCarriers; ++c) {
    bp.push_back(biquad_json(Bandpass(bandpass_for(p, c)).coeffs()));
    const Pll loop(pll_for(p, c));
    const PllCoeffs& k = loop.coeffs();
    pll.push_back({{"w0", k.w0},
                   {"dw", k.dw},
                   {"kp", k.kp},
                   {"ki", k.ki},
                   {"ripple_a", k.ripple_a},
                   {"lock_b", k.lock_b},
                   {"assert_q30", k.assert_q30},
                   {"deassert_q30", k.deassert_q30},
                   {"hysteresis_q27", k.hysteresis_q27}});
  }
  out["bandpass"] = bp;
  out["pll"] = pll;

  const Lockin lockin(p.lockin);
  const LockinCoeffs& l = lockin.coeffs();
  out["lockin"] = {{"b1", lockin_coeff_json(l.b1)}, {"a2", lockin_coeff_json(l.a2)},
                   {"a3", lockin_coeff_json(l.a3)}, {"gain", lockin_coeff_json(l.gain)},
                   {"rail_lo_q27", l.rail_lo_q27},  {"rail_hi_q27", l.rail_hi_q27}};

  const Adc adc(p.adc);
  const auto& levels = adc.coeffs();
  out["adc"] = {{"transitions_q27", std::vector<int32_t>(levels.begin() + 1, levels.end())},
                {"noise_sigma_q16", adc.noise_sigma_q16()}};

  const AdcSchedule sched(p.schedule);
  json conv = json::array();
  for (const AdcSampleInstant& i : sched.frame()) conv.push_back({i.sample, i.channel});
  out["schedule"] = {{"sh_offset_samples", sched.sh_offset_samples()}, {"conversions", conv}};
  return out;
}

}  // namespace hc::vec
