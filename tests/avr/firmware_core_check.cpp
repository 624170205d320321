// Compiled by avr-g++ (gnu++11, no C++ standard library) for the ATmega2560 to prove that the
// firmware's numeric core (firmware/core/frame_pipeline.hpp) builds unchanged on the target.
// Every entry point is reached through volatile inputs so nothing is folded away; avr-size of the
// ELF gives the core's flash and RAM cost. Run by CTest as
// AvrBuild.FirmwareCoreCompilesForAtmega2560.
#include "firmware/core/frame_pipeline.hpp"

volatile uint16_t code_in;
volatile uint8_t lock_in;
volatile uint32_t heading_in;
volatile int32_t sink32;
volatile uint8_t sink8;
volatile int64_t raw_in;

int main() {
  using namespace hc::fw;
  PipelineConfig cfg = default_config();
  uint8_t bad = 0;
  sink8 = check_config(cfg, &bad);
  int64_t raw[kCoeffsPerCarrier];
  for (uint8_t i = 0; i < kCoeffsPerCarrier; ++i) raw[i] = raw_in;
  sink8 = static_cast<uint8_t>(check_coefficients(raw, kCoeffsPerCarrier, &bad) + bad);
  FrameAccumulator acc;
  for (uint8_t r = 0; r < 10; ++r) {
    for (uint8_t ch = 0; ch < kChannels; ++ch) acc.add(ch, code_in);
  }
  const bool locked[kCarriers] = {lock_in != 0, lock_in > 1};
  FrameOutput out;
  process_frame(cfg, acc, locked, heading_in, out);
  for (uint8_t k = 0; k < kCarriers; ++k) {
    sink32 = out.carrier[k].s_phi_q29;
    sink32 = out.carrier[k].s_psi_q29;
    sink32 = out.carrier[k].x_um;
    sink32 = out.carrier[k].y_um;
    sink8 = out.carrier[k].flags;
  }
  return 0;
}
