// The chain parameters (dsp/chain.hpp ChainParams and every nested Params struct) as JSON, for
// the "chain" key of a vector set's manifest (docs/vectors.md), and the integer coefficients each
// block derives from them ("coefficients").
//
// Keys are the C++ field names; arrays of a fixed size (led, nominal_hz) are JSON arrays of that
// size; MixerKind is "square", "square_sampled" or "sine". Doubles round-trip bit-exactly
// (nlohmann prints 17 significant digits). Reading is strict: every key must be present with the
// right type, and an unknown key is an error. Errors are VectorSetError naming the key path
// ("manifest.chain.pll.fn_hz: expected a number, got \"fast\"").
#ifndef HC_SIM_CHAIN_JSON_HPP
#define HC_SIM_CHAIN_JSON_HPP

#include <nlohmann/json.hpp>
#include <string>

#include "dsp/chain.hpp"
#include "sim/vector_set.hpp"

namespace hc {

// ADL hooks (`nlohmann::json j = params; params = j.get<ChainParams>();`). from_json names key
// paths from the struct's own level ("pll.fn_hz"); use vec::chain_params_from_json for a path
// rooted elsewhere.
void to_json(nlohmann::json& j, const LedParams& p);
void to_json(nlohmann::json& j, const FlickerParams& p);
void to_json(nlohmann::json& j, const BallastParams& p);
void to_json(nlohmann::json& j, const PwmParams& p);
void to_json(nlohmann::json& j, const NoiseParams& p);
void to_json(nlohmann::json& j, const SynthesisParams& p);
void to_json(nlohmann::json& j, const TiaParams& p);
void to_json(nlohmann::json& j, const BandpassParams& p);
void to_json(nlohmann::json& j, const PllParams& p);
void to_json(nlohmann::json& j, const LockinParams& p);
void to_json(nlohmann::json& j, const AdcParams& p);
void to_json(nlohmann::json& j, const AdcScheduleParams& p);
void to_json(nlohmann::json& j, const ChainParams& p);

void from_json(const nlohmann::json& j, LedParams& p);
void from_json(const nlohmann::json& j, FlickerParams& p);
void from_json(const nlohmann::json& j, BallastParams& p);
void from_json(const nlohmann::json& j, PwmParams& p);
void from_json(const nlohmann::json& j, NoiseParams& p);
void from_json(const nlohmann::json& j, SynthesisParams& p);
void from_json(const nlohmann::json& j, TiaParams& p);
void from_json(const nlohmann::json& j, BandpassParams& p);
void from_json(const nlohmann::json& j, PllParams& p);
void from_json(const nlohmann::json& j, LockinParams& p);
void from_json(const nlohmann::json& j, AdcParams& p);
void from_json(const nlohmann::json& j, AdcScheduleParams& p);
void from_json(const nlohmann::json& j, ChainParams& p);

}  // namespace hc

namespace hc::vec {

// "square", "square_sampled", "sine".
const char* mixer_kind_name(MixerKind k);
// Throws VectorSetError naming `path` and the accepted names.
MixerKind mixer_kind_from_name(const std::string& name, const std::string& path);

nlohmann::json chain_params_to_json(const ChainParams& p);
// Strict reader; `path` prefixes every key path in errors ("manifest.chain").
ChainParams chain_params_from_json(const nlohmann::json& j, const std::string& path = "chain");

// The integer design of every block built from p (after hc::resolved(p)), as the Chain builds
// them: {"synthesis": {...}, "tia": {...}, "bandpass": [per carrier], "pll": [per carrier],
// "lockin": {...}, "adc": {"transitions_q27": [T1..T1023], "noise_sigma_q16"},
// "schedule": {"sh_offset_samples", "conversions": [[sample, channel], ...]}}. Throws
// std::invalid_argument (from the block constructors) for parameters the blocks reject.
nlohmann::json chain_coeffs_json(const ChainParams& p);
inline nlohmann::json chain_coeffs_json(const Chain& c) {
  return chain_coeffs_json(c.params());
}

}  // namespace hc::vec

#endif  // HC_SIM_CHAIN_JSON_HPP
