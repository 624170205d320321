// Analog mode of the HIL harness (virtual board only): instead of streaming a set's ADC codes,
// the lock-in outputs of its lockin.csv are injected as millivolts into the emulated ADC pins on
// the emulated clock, and the PLL lock-detect lines of its pll.csv are driven on the lock pins,
// so the firmware's own live path runs (Timer1 slot schedule, ADC conversions, lock sampling,
// frame close). The board's ADC trace (VBoard::drain_adc_trace) then says which code every
// conversion gave, and each board frame is compared with the host core on those traced codes.
//
// Alignment (docs/hil.md "Analog mode"): the injection is armed on VBoard's Timer1 start trigger
// (the TCCR1B write of SET_MODE live), so the set's frame grid sits on the board's slot grid
// whatever the link's latency: set frame first_frame + n is live frame n, and the conversion at
// sample s of it (lockin.csv) is injected at cycle T + lead + (n * frame_samples + s) * cycles
// per sample after the trigger T (lead = one slot: the first compare match opens slot 0). The
// firmware samples 12..20 us into each slot and reads the result (when simavr converts) at the
// next slot's interrupt; each input changes only once per 1 ms round, so the value in effect at
// the read is exactly the one injected for that conversion (checked per conversion).
#ifndef HC_HIL_ANALOG_HPP
#define HC_HIL_ANALOG_HPP

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "firmware/core/protocol.hpp"
#include "hil/harness.hpp"
#include "hil/hil_result.hpp"
#include "hil/session.hpp"
#include "hil/stimulus.hpp"
#include "hil/vboard.hpp"
#include "sim/vector_set.hpp"

namespace hc::hil {

class AnalogError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Whole millivolts of a Q4.27 voltage: round to nearest (ties up), negative voltages 0 (an ADC
// pin cannot be driven below ground; the lock-in's lower rail is 0 V).
uint32_t mv_from_q27(int32_t v_q27);
// The device's ideal transfer of whole millivolts (dsp/adc.hpp's ideal levels, ATmega2560
// §26.7): floor(mV * 1024 / Vref), at most 1023.
uint16_t device_adc_code(uint32_t millivolts, uint32_t vref_mv);

enum class AnalogSource {
  LockinVoltage,  // lockin.csv's v_q27 as whole millivolts (the demodulator's output)
  GoldenCode,     // simavr_mv_for_code(adc.csv's code): the board converts the golden codes
};

struct AnalogOptions {
  uint32_t first_frame = 0;  // the set's frame that becomes live frame 0
  uint32_t frames = 0;       // how many (0 = the rest of the set)
  AnalogSource source = AnalogSource::LockinVoltage;
  // Wall-clock limit for the frames to arrive after SET_MODE (0 = 30 s + 2 s per emulated s).
  uint32_t timeout_ms = 0;
  std::function<bool()> should_stop;  // polled while frames come in: true ends the run
  // With HEADING messages (a set whose heading varies): hold the emulation 3 ms before each
  // frame's close until the host has sent that frame's heading (VBoard::hold_after_trigger), so
  // every frame gets the set's heading however slow the host is. Off: best effort (the host
  // answers FRAME n with frame n+1's heading and the emulation runs on).
  bool hold_for_heading = true;
  // Each FRAME of the injected part as it arrives (live frame index, host receive time): what
  // `hypercube record --drive` writes to its recording.
  std::function<void(const proto::FrameMsg&, double)> on_frame;
};

// One scheduled conversion: set frame `frame` (live frame frame - first_frame), conversion
// `index` (0..59, the firmware's order) of channel `channel` on ADC input `input`.
struct AnalogConversion {
  uint32_t frame = 0;
  uint8_t index = 0, channel = 0, input = 0;
  uint32_t sample = 0;  // lockin.csv's sample within the frame (400 kHz)
  int32_t v_q27 = 0;    // lockin.csv
  uint16_t golden = 0;  // adc.csv's code (the set's ADC model of v_q27)
  uint32_t mv = 0;      // injected
  uint64_t cycle = 0;   // injection cycle, relative to the trigger
};

struct AnalogSchedule {
  uint32_t first_frame = 0, frames = 0;
  uint32_t cycles_per_sample = 40;  // f_cpu / fs
  uint32_t frame_cycles = 160000;   // frame_samples * cycles_per_sample
  uint64_t lead_cycles = 2000;      // trigger -> slot 0 of live frame 0 (one slot)
  uint32_t vref_mv = 5000;
  std::vector<AnalogConversion> conversions;  // frame order, then index
  std::vector<AdcEvent> adc;                  // the injection (cycles relative to the trigger)
  std::vector<PinEvent> pins;                 // the lock-detect lines
  // Per live frame: the lock bits the firmware must see on its pins (bit k = carrier k locked
  // at all ten samples; carriers without a lock pin count as locked) and the heading to use.
  std::vector<uint8_t> lock_bits;
  std::vector<uint32_t> heading_turns;
  bool heading_fixed = true;    // every frame has the same heading: kHeadingFixed
  size_t clamped_negative = 0;  // conversions whose negative voltage was injected as 0 mV
};

// The schedule from a set's streams: lockin.csv (one row per conversion, in the order of
// adc.csv), adc.csv (golden codes), pll.csv (locked per frame and carrier), frames.csv (the
// heading per frame), mapped with `config`'s adc_input, lock_pin and lock_active_high. The
// lock line of carrier k is set to pll.csv's `locked` of frame f in the middle of frame f (so
// the firmware's ten lock samples of frame f see frame f-1's state, then frame f's: the frame
// counts as locked only if both are, which is frames.csv's c<k>_locked); before the first frame
// it is frame first_frame - 1's state (unlocked before frame 0). Throws AnalogError naming the
// set and the problem (rows out of schedule order, frames out of range, Vref != 5 V, ...).
AnalogSchedule analog_schedule(const std::string& set_name, const proto::DeviceConfig& config,
                               const sim::FirmwareSetup& setup, const vec::Table& lockin,
                               const vec::Table& adc, const vec::Table& pll,
                               const vec::Table& frames, const nlohmann::json& manifest,
                               const AnalogOptions& options, uint32_t vref_mv = 5000);

// progress(frames received, frames expected).
using AnalogProgress = std::function<void(uint32_t, uint32_t)>;

// One set in analog mode. Precondition: `session` is connected to `board` and the handshake is
// done (board idle). In steps: configure the board (SET_CONFIG: the set's configuration, heading
// fixed or from HEADING messages of the truth heading, the lock pins); arm the injection on the
// Timer1 start; SET_MODE live and collect the frames, then stop the board (SET_MODE idle) and
// drain the ADC trace; compare each frame with the host core on its traced codes
// (hil/frame_compare) and the codes with simavr's transfer. Then the harness's evaluate() with
// `evaluation`'s budgets judges timing, accuracy and the link and gives the verdict, this mode's
// comparison standing as the bit-exact check. Fills `result` (mode Analog, records,
// divergences, analog.*, timing, link, verdict, notes). Link errors (SessionError) propagate; a
// run that loses frames is verdict Link. Throws AnalogError for a set that cannot be injected.
void run_analog(VBoard& board, Session& session, const Stimulus& stimulus, SetResult& result,
                const AnalogProgress& progress = {}, const AnalogOptions& options = {},
                const HarnessOptions& evaluation = {});

// The harness's entry (tools/hil_cmd.cpp): the run above with o.max_frames frames (0 = the
// whole set), o.progress, o.should_stop and o's budgets; o.on_record per record. `base`
// supplies the options HarnessOptions has no word for (on_frame, first_frame).
SetResult run_analog(VBoard& board, Session& session, const Stimulus& stimulus,
                     const HarnessOptions& o, AnalogOptions base = {});

}  // namespace hc::hil

#endif  // HC_HIL_ANALOG_HPP
