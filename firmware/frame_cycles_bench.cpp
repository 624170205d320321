// Frame-processing cycle benchmark for the ATmega2560 (run in simavr, docs/firmware.md):
// fw::process_frame of two carriers on a set of frames chosen to take the slow paths (non-zero
// sums, so both ratio divisions run; headings in every quadrant), timed with the Timer3 cycle
// counter with interrupts off, probe overhead subtracted. Also the cost of the other per-frame
// work of the firmware (FRAME encoding). Prints one text line per case on UART0 and halts
// (sleep with interrupts off, which ends a simavr run):
//   frame_cycles case=<i> cycles=<n>
//   frame_cycles max=<n> budget=16000 within|OVER gate=11500 within|OVER
// (the budget: 1 ms of the 10 ms frame; the gate: the measured worst frame plus a margin, so
// that a change which slows the frame fails Firmware.WorstFrameWithin11500Cycles)
//   encode_frame cycles=<n>
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>

#include "firmware/avr/cycle_counter.hpp"
#include "firmware/avr/uart0.hpp"
#include "firmware/core/frame_pipeline.hpp"
#include "firmware/core/protocol.hpp"

namespace {

using namespace hc;

void put_str(const char* s) {
  uint16_t n = 0;
  while (s[n]) ++n;
  while (!fw::hw::uart0_write(reinterpret_cast<const uint8_t*>(s), n)) {
  }
}

void put_u32(uint32_t v) {
  char buf[11];
  uint8_t i = sizeof buf - 1;
  buf[i] = '\0';
  do {
    buf[--i] = static_cast<char>('0' + v % 10u);
    v /= 10u;
  } while (v != 0 && i > 0);
  put_str(buf + i);
}

void put_i32(int32_t v) {
  if (v < 0) {
    put_str("-");
    put_u32(static_cast<uint32_t>(-(v + 1)) + 1u);
  } else {
    put_u32(static_cast<uint32_t>(v));
  }
}

// Codes per channel (l, r, m for carrier 0, then carrier 1) of the benchmark frames; each
// channel gets 10 conversions of code + (i % 3) so the sums are not round numbers.
const uint16_t kCases[][6] = {
    {512, 300, 700, 100, 900, 450},        // both carriers lit, asymmetric
    {1000, 20, 500, 20, 1000, 500},        // strong left/right imbalance
    {600, 601, 3, 3, 600, 1000},           // weak middle
    {1022, 1021, 1020, 1019, 1018, 1017},  // near full scale
    {37, 911, 222, 640, 128, 256},
    {5, 7, 11, 13, 17, 19},  // weak: flags, still full arithmetic
    // ratios just below +-1: quotients with almost every bit set (a subtraction at each step
    // of the long division), negative S and offsets (every sign correction of the multiplies)
    {1, 1020, 1021, 1020, 1, 0},
    {1019, 2, 0, 3, 1021, 1020},
};
const uint32_t kHeadings[] = {0x00000000u, 0x2AAAAAABu, 0x6487ED51u, 0xA0000000u,
                              0xDEADBEEFu, 0x7FFFFFFFu, 0xBFFFFFFFu, 0x5A5A5A5Au};

}  // namespace

int main() {
  fw::hw::cycle_counter_init();
  fw::hw::uart0_init();
  sei();
  fw::PipelineConfig cfg = fw::default_config();
  // A full calibration (every coefficient non-zero) so no multiply is skipped.
  for (uint8_t k = 0; k < fw::kCarriers; ++k) {
    const fw::AxisCoeffs phi = {INT32_C(-1234567), INT32_C(17000000), INT32_C(234567),
                                INT32_C(-345678), INT32_C(45678)};
    const fw::AxisCoeffs psi = {INT32_C(456789), INT32_C(-567890), INT32_C(-6789012),
                                INT32_C(16500000), INT32_C(-78901)};
    cfg.cal[k].phi = phi;
    cfg.cal[k].psi = psi;
  }
  const uint16_t overhead = fw::hw::cycles_probe_overhead();
  uint32_t worst = 0;
  const uint8_t n_cases = sizeof kCases / sizeof kCases[0];
  for (uint8_t c = 0; c < n_cases; ++c) {
    fw::FrameAccumulator acc;
    for (uint8_t r = 0; r < 10; ++r) {
      for (uint8_t ch = 0; ch < fw::kChannels; ++ch) {
        acc.add(ch, static_cast<uint16_t>(kCases[c][ch] + r % 3u));
      }
    }
    const bool locked[fw::kCarriers] = {true, true};
    fw::FrameOutput out;
    cli();
    const uint32_t t0 = fw::hw::cycles_now();
    fw::process_frame(cfg, acc, locked, kHeadings[c], out);
    const uint32_t t1 = fw::hw::cycles_now();
    sei();
    const uint32_t cyc = t1 - t0 - overhead;
    if (cyc > worst) worst = cyc;
    put_str("frame_cycles case=");
    put_u32(c);
    put_str(" cycles=");
    put_u32(cyc);
    put_str(" x0_um=");
    put_i32(out.carrier[0].x_um);
    put_str("\n");
  }
  put_str("frame_cycles max=");
  put_u32(worst);
  put_str(worst <= 16000u ? " budget=16000 within" : " budget=16000 OVER");
  put_str(worst <= 11500u ? " gate=11500 within\n" : " gate=11500 OVER\n");

  // Where the cycles go: each kernel of the pipeline once, on values from the last case.
  {
    volatile int32_t vn = -123456;
    volatile uint32_t vd = 654321u;
    volatile int32_t vs = 123456789;
    volatile uint32_t vt = 0x2AAAAAABu;
    volatile int64_t vr = INT64_C(-98765432109);
    int32_t sink = 0;
    uint32_t t0 = 0;
    uint32_t t1 = 0;
    bool ovf = false;
#define HC_BENCH(name, expr)                  \
  cli();                                      \
  t0 = fw::hw::cycles_now();                  \
  sink = static_cast<int32_t>(sink + (expr)); \
  t1 = fw::hw::cycles_now();                  \
  sei();                                      \
  put_str("kernel " name " cycles=");         \
  put_u32(t1 - t0 - overhead);                \
  put_str("\n");
    HC_BENCH("ratio_q29", fw::ratio_q29(vn, vd));
    HC_BENCH("square_q29", fw::square_q29(vs));
    HC_BENCH("eq1_q29", static_cast<int32_t>(fw::eq1_q29(cfg.cal[0].phi, vs, vs)));
    HC_BENCH("offset_um", fw::offset_um(vr, cfg.z_um, &ovf));
    HC_BENCH("sin_q30", fw::sin_q30(vt));
    HC_BENCH("shr_round64", static_cast<int32_t>(fx::shr_round(vr, 30)));
    HC_BENCH("mul32x32", static_cast<int32_t>(fx::mul32x32(vs, vn) >> 20));
#undef HC_BENCH
    int32_t x = 0;
    int32_t y = 0;
    cli();
    t0 = fw::hw::cycles_now();
    fw::rotate_um(vs, vn, vt, &x, &y, &ovf);
    t1 = fw::hw::cycles_now();
    sei();
    put_str("kernel rotate_um cycles=");
    put_u32(t1 - t0 - overhead);
    put_str(sink + x + y == 42 ? " \n" : "\n");
  }

  proto::FrameMsg m;
  for (uint8_t i = 0; i < sizeof m; ++i)
    reinterpret_cast<uint8_t*>(&m)[i] = static_cast<uint8_t>(i * 37u + 1u);
  uint8_t buf[proto::kMaxWireFrame];
  cli();
  const uint32_t t0 = fw::hw::cycles_now();
  const uint16_t n = proto::encode_frame(m, 1234, buf, sizeof buf);
  const uint32_t t1 = fw::hw::cycles_now();
  sei();
  put_str("encode_frame cycles=");
  put_u32(t1 - t0 - overhead);
  put_str(" bytes=");
  put_u32(n);
  put_str("\n");
  while (!fw::hw::uart0_tx_idle()) {
  }
  cli();
  sleep_enable();
  sleep_cpu();
  return 0;
}
