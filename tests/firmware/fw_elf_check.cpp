// The real firmware ELF (hypercube_fw.elf) in libsimavr, measured: handshake, HIL lockstep (one
// block in, one frame out, bit-exact against fw::process_frame), HIL real-time at 100 Hz (one
// block sent per FRAME received after the prefill: no underrun allowed, period from the board's
// timestamps), live mode with 1000..3500 mV injected on ADC0..5 (simavr's codes: floor(mV 1023 /
// 5000)), and the CPU time spent in interrupt handlers (cycles between a __vector_N entry and the
// reti that returns to the interrupted stack level, +8 cycles of entry per interrupt). Not the
// virtual board (hil/vboard): a direct, single-process emulation so that every cycle is counted.
// Usage: fw_elf_check FW.elf AVR_NM (avr-nm gives the __vector_N addresses); prints the figures,
// exit status 1 if a check fails, 2 if the ELF cannot be read. CTest:
// Firmware.ElfRunsAllModesInSimavr.
#include <simavr/avr_adc.h>
#include <simavr/avr_eeprom.h>
#include <simavr/avr_uart.h>
#include <simavr/sim_avr.h>
#include <simavr/sim_elf.h>
#include <simavr/sim_irq.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <string>
#include <vector>

#include "firmware/core/protocol.hpp"

namespace {

namespace p = hc::proto;
namespace fw = hc::fw;

struct Msg {
  uint8_t type;
  std::vector<uint8_t> payload;
};

avr_t* g_avr = nullptr;
std::deque<uint8_t> g_in;
bool g_xoff = false;
p::Decoder g_dec(p::kSideHost);
std::vector<Msg> g_msgs;
uint16_t g_seq = 0;
std::vector<uint32_t> g_vectors;
std::vector<std::string> g_vector_names;
std::vector<uint64_t> g_vector_cycles;
std::vector<uint64_t> g_vector_calls;
size_t g_current = 0;
bool g_in_isr = false;
uint16_t g_isr_sp = 0;
uint64_t g_isr_cycles = 0;
int g_failures = 0;
uint16_t g_min_sp = 0xFFFF;
// BoardApp::send_frame (frame processing, FRAME encoding, the copy into the transmit ring): the
// main loop's work per frame; the rest of the main loop in live mode is polling.
uint32_t g_send_addr = 0;
bool g_in_send = false;
uint16_t g_send_sp = 0;
uint64_t g_send_cycles = 0;  // inside send_frame, interrupts excluded
uint64_t g_send_calls = 0;

void on_out(avr_irq_t*, uint32_t v, void*) {
  if (g_dec.push(static_cast<uint8_t>(v)))
    g_msgs.push_back({g_dec.type(), std::vector<uint8_t>(g_dec.payload(),
                                                         g_dec.payload() + g_dec.payload_len())});
}
void on_xon(avr_irq_t*, uint32_t, void*) {
  g_xoff = false;
}
void on_xoff(avr_irq_t*, uint32_t, void*) {
  g_xoff = true;
}

template <typename F, typename M>
void send(F encode, const M& m) {
  uint8_t buf[p::kMaxWireFrame];
  const uint16_t n = encode(m, g_seq++, buf, sizeof buf);
  g_in.insert(g_in.end(), buf, buf + n);
}

uint16_t stack_pointer() {
  return static_cast<uint16_t>(g_avr->data[0x5D] | (g_avr->data[0x5E] << 8));
}

void run(avr_irq_t* uart_in, uint64_t cycles) {
  const uint64_t end = g_avr->cycle + cycles;
  while (g_avr->cycle < end) {
    if (!g_in.empty() && !g_xoff) {
      avr_raise_irq(uart_in, g_in.front());
      g_in.pop_front();
    }
    if (!g_in_isr) {
      for (size_t i = 0; i < g_vectors.size(); ++i) {
        if (g_avr->pc == g_vectors[i]) {
          g_current = i;
          ++g_vector_calls[i];
          g_vector_cycles[i] += 8;
          g_in_isr = true;
          g_isr_sp = stack_pointer();
          g_isr_cycles += 8;  // interrupt response (5) and the vector table's jmp (3)
        }
      }
    } else {
      // A naked vector that jumps to one of several handlers (the slot interrupt): the
      // handler's own __vector_ symbol takes the cycles from its first instruction on.
      for (size_t i = 0; i < g_vectors.size(); ++i) {
        if (g_avr->pc == g_vectors[i] && i != g_current) {
          g_current = i;
          ++g_vector_calls[i];
        }
      }
    }
    const uint16_t sp_now = stack_pointer();
    if (sp_now < g_min_sp) g_min_sp = sp_now;
    if (!g_in_send && !g_in_isr && g_send_addr != 0 && g_avr->pc == g_send_addr) {
      g_in_send = true;
      g_send_sp = sp_now;
      ++g_send_calls;
    }
    const uint64_t c0 = g_avr->cycle;
    const bool was_in_isr = g_in_isr;
    const int st = avr_run(g_avr);
    if (g_in_isr) {
      g_isr_cycles += g_avr->cycle - c0;
      g_vector_cycles[g_current] += g_avr->cycle - c0;
      if (stack_pointer() > g_isr_sp) g_in_isr = false;
    }
    if (g_in_send && !was_in_isr) {
      // The instruction that takes an interrupt runs before the vector's first one: its cycles
      // stay with send_frame, the interrupt's 8 entry cycles are counted at the vector.
      g_send_cycles += g_avr->cycle - c0;
      if (!g_in_isr && stack_pointer() > g_send_sp) g_in_send = false;
    }
    if (st == cpu_Done || st == cpu_Crashed) {
      std::printf("FAIL: the CPU stopped (state %d)\n", st);
      std::exit(1);
    }
  }
}

// Runs until a new message arrives (at most `limit` cycles).
bool wait_msg(avr_irq_t* in, uint64_t limit) {
  const size_t before = g_msgs.size();
  const uint64_t end = g_avr->cycle + limit;
  while (g_msgs.size() == before && g_avr->cycle < end) run(in, 160);
  return g_msgs.size() != before;
}

// SET_CONFIG in its parts (each ACKed) and COMMIT_CONFIG: true with the board's CONFIG_RESULT.
bool upload_config(avr_irq_t* in, const p::DeviceConfig& c, p::ConfigResultMsg* r) {
  uint8_t image[p::kDeviceConfigLen];
  p::put_device_config(c, image);
  for (uint8_t part = 0; part < p::kConfigParts; ++part) {
    const p::SetConfigPart m = p::config_part(image, part);
    send(p::encode_set_config, m);
    if (!wait_msg(in, 16000 * 50) || g_msgs.back().type != p::msg::kAck) return false;
  }
  send(p::encode_commit_config, p::CommitConfigMsg{p::crc16(image, p::kDeviceConfigLen)});
  return wait_msg(in, 16000 * 50) && g_msgs.back().type == p::msg::kConfigResult &&
         p::parse_config_result(g_msgs.back().payload.data(),
                                static_cast<uint16_t>(g_msgs.back().payload.size()), r) &&
         r->crc == p::crc16(image, p::kDeviceConfigLen);
}

void check(bool ok, const char* what) {
  if (!ok) {
    std::printf("FAIL: %s\n", what);
    ++g_failures;
  }
}

void send_empty(uint8_t type) {
  uint8_t buf[p::kMaxWireFrame];
  const uint16_t n = p::encode_empty(type, g_seq++, buf, sizeof buf);
  g_in.insert(g_in.end(), buf, buf + n);
}

p::SamplesMsg block(uint32_t i) {
  p::SamplesMsg s{};
  s.h.frame_index = i;
  s.h.heading_turns = 0x0A3D70A4u * i;
  s.h.lock_bits = 3;
  s.h.count = fw::kChannels * 10;
  for (uint8_t k = 0; k < s.h.count; ++k)
    s.codes[k] = static_cast<uint16_t>((100u + 37u * k + 13u * i) % 1024u);
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: fw_elf_check FW.elf AVR_NM\n");
    return 2;
  }
  {
    const std::string cmd = std::string(argv[2]) + " '" + argv[1] + "'";
    FILE* nm = popen(cmd.c_str(), "r");
    char line[256];
    while (nm && std::fgets(line, sizeof line, nm)) {
      char name[128];
      unsigned long addr = 0;
      char kind = 0;
      if (std::sscanf(line, "%lx %c %127s", &addr, &kind, name) == 3 && kind == 'T' &&
          std::strncmp(name, "__vector_", 9) == 0) {
        g_vectors.push_back(static_cast<uint32_t>(addr));
        g_vector_names.push_back(name);
      }
      if (kind == 'T' && std::strstr(name, "BoardApp10send_frame") != nullptr)
        g_send_addr = static_cast<uint32_t>(addr);
    }
    if (!nm || pclose(nm) != 0 || g_vectors.empty()) {
      std::fprintf(stderr, "fw_elf_check: '%s' found no __vector_N symbols in %s\n", argv[2],
                   argv[1]);
      return 2;
    }
  }
  elf_firmware_t f = {};
  if (elf_read_firmware(argv[1], &f) != 0) {
    std::fprintf(stderr, "fw_elf_check: cannot read %s\n", argv[1]);
    return 2;
  }
  g_vector_cycles.assign(g_vectors.size(), 0);
  g_vector_calls.assign(g_vectors.size(), 0);
  g_avr = avr_make_mcu_by_name("atmega2560");
  avr_init(g_avr);
  f.frequency = 16000000;
  avr_load_firmware(g_avr, &f);
  g_avr->vcc = g_avr->avcc = g_avr->aref = 5000;
  uint32_t flags = 0;
  avr_ioctl(g_avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
  flags &= ~static_cast<uint32_t>(AVR_UART_FLAG_STDIO | AVR_UART_FLAG_POLL_SLEEP);
  avr_ioctl(g_avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
  avr_irq_register_notify(avr_io_getirq(g_avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), on_out,
                          nullptr);
  avr_irq_register_notify(avr_io_getirq(g_avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON),
                          on_xon, nullptr);
  avr_irq_register_notify(avr_io_getirq(g_avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF),
                          on_xoff, nullptr);
  avr_irq_t* in = avr_io_getirq(g_avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
  for (int ch = 0; ch < 6; ++ch)
    avr_raise_irq(avr_io_getirq(g_avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC0 + ch),
                  static_cast<uint32_t>(1000 + 500 * ch));
  run(in, 16000 * 20);

  // Handshake.
  p::HelloReq h{p::kProtocolVersion, 0x12345678u};
  send(p::encode_hello, h);
  p::HelloResp hr{};
  check(wait_msg(in, 16000 * 50) && g_msgs.back().type == p::msg::kHelloResp &&
            p::parse_hello_resp(g_msgs.back().payload.data(),
                                static_cast<uint16_t>(g_msgs.back().payload.size()), &hr) &&
            hr.nonce == 0x12345678u && hr.protocol_version == p::kProtocolVersion,
        "HELLO answered with the nonce and the protocol version");
  std::printf("hello: firmware %u.%u.%u build %.16s protocol %u eeprom status %u reset flags %u\n",
              hr.fw_major, hr.fw_minor, hr.fw_patch, reinterpret_cast<const char*>(hr.build_id),
              hr.protocol_version, hr.eeprom_status, hr.reset_flags);

  // Lockstep: 50 blocks, each answered before the next is sent, each bit-exact against the
  // host's fw::process_frame. A full calibration (every Eq. 1 coefficient non-zero, both signs)
  // and the blocks' headings (kHeadingFromHost: 0.04 turn apart, every quadrant), so that every
  // AVR-only arithmetic path of the core runs.
  p::DeviceConfig full = p::default_device_config();
  for (int k = 0; k < 2; ++k) {
    full.pipeline.cal[k].phi = {-1234567 * (k + 1), 17000000, 234567, -345678, 45678 * (1 - 2 * k)};
    full.pipeline.cal[k].psi = {456789, -567890 * (k + 1), -6789012, 16500000, -78901};
  }
  full.heading_source = p::kHeadingFromHost;
  p::ConfigResultMsg lcr{};
  check(upload_config(in, full, &lcr) && lcr.result == fw::kCheckOk,
        "lockstep: the full calibration accepted");
  p::SetModeMsg sm{p::kModeHilLockstep, p::kSetModeReset};
  send(p::encode_set_mode, sm);
  wait_msg(in, 16000 * 50);
  const uint64_t t0 = g_avr->cycle;
  int frames = 0;
  int exact = 0;
  uint32_t max_cycles = 0;
  const fw::PipelineConfig cfg = full.pipeline;
  for (uint32_t i = 0; i < 50; ++i) {
    const p::SamplesMsg s = block(i);
    send(p::encode_samples, s);
    if (!wait_msg(in, 16000 * 100)) break;
    p::FrameMsg fm;
    const Msg& m = g_msgs.back();
    if (m.type != p::msg::kFrame ||
        !p::parse_frame(m.payload.data(), static_cast<uint16_t>(m.payload.size()), &fm))
      continue;
    ++frames;
    if (fm.cycles > max_cycles) max_cycles = fm.cycles;
    fw::FrameAccumulator acc;
    for (uint8_t k = 0; k < s.h.count; ++k) acc.add(static_cast<uint8_t>(k % 6), s.codes[k]);
    const bool locked[2] = {true, true};
    fw::FrameOutput out;
    fw::process_frame(cfg, acc, locked, s.h.heading_turns, out);  // heading from the block
    bool same = fm.frame_index == i;
    for (int k = 0; k < 2; ++k) {
      same = same && fm.carrier[k].flags == out.carrier[k].flags &&
             fm.carrier[k].s_phi_q29 == out.carrier[k].s_phi_q29 &&
             fm.carrier[k].s_psi_q29 == out.carrier[k].s_psi_q29 &&
             fm.carrier[k].x_um == out.carrier[k].x_um && fm.carrier[k].y_um == out.carrier[k].y_um;
    }
    if (same) ++exact;
  }
  const double lockstep_rate = frames / (static_cast<double>(g_avr->cycle - t0) / 16e6);
  std::printf(
      "lockstep: %d frames for 50 blocks, %d bit-exact, max processing %u cycles, %.1f frames/s\n",
      frames, exact, max_cycles, lockstep_rate);
  check(frames == 50 && exact == 50, "lockstep: every block answered by its bit-exact frame");

  // Real time: prefill, then one block per FRAME; 300 frames.
  p::SetModeMsg rm{p::kModeHilRealtime, p::kSetModeReset};
  send(p::encode_set_mode, rm);
  wait_msg(in, 16000 * 50);
  uint32_t next = 0;
  for (; next < 4; ++next) send(p::encode_samples, block(next));
  int rt_frames = 0;
  int underruns = 0;
  int naks = 0;
  uint32_t ts0 = 0;
  uint32_t ts1 = 0;
  uint32_t rt_max = 0;
  uint32_t rt_rx_errors = 0;  // a byte lost to a late interrupt shows as a CRC or framing error
  while (rt_frames < 300 && wait_msg(in, 16000 * 100)) {
    const Msg& m = g_msgs.back();
    if (m.type == p::msg::kNak) ++naks;
    p::FrameMsg fm;
    if (m.type != p::msg::kFrame ||
        !p::parse_frame(m.payload.data(), static_cast<uint16_t>(m.payload.size()), &fm))
      continue;
    if (rt_frames == 0) ts0 = fm.timestamp_us;
    ts1 = fm.timestamp_us;
    if (fm.frame_flags & p::kFrameUnderrun) ++underruns;
    if (fm.cycles > rt_max) rt_max = fm.cycles;
    rt_rx_errors = fm.rx_crc + fm.rx_framing;  // cumulative in the board
    ++rt_frames;
    if (next < 296) send(p::encode_samples, block(next++));
  }
  const double rt_period_ms = rt_frames > 1 ? (ts1 - ts0) / 1000.0 / (rt_frames - 1) : 0.0;
  std::printf(
      "realtime: %d frames, %d underruns (the last 4 drain the FIFO), %d NAKs, %u receive errors, "
      "period %.4f ms, max processing %u cycles\n",
      rt_frames, underruns, naks, rt_rx_errors, rt_period_ms, rt_max);
  check(rt_frames == 300 && naks == 0 && underruns == 4 && rt_period_ms > 9.99 &&
            rt_period_ms < 10.01,
        "realtime: 296 blocks without underrun at a 10 ms period");
  check(rt_rx_errors == 0, "realtime: no received byte lost (CRC and framing counters 0)");

  // Live: ADC0..5 at 1000..3500 mV.
  p::SetModeMsg lm{p::kModeLive, p::kSetModeReset};
  send(p::encode_set_mode, lm);
  run(in, 16000 * 30);
  g_msgs.clear();
  g_isr_cycles = 0;
  g_send_cycles = 0;
  g_send_calls = 0;
  std::fill(g_vector_cycles.begin(), g_vector_cycles.end(), 0);
  std::fill(g_vector_calls.begin(), g_vector_calls.end(), 0);
  const uint64_t l0 = g_avr->cycle;
  run(in, 16000000);
  const uint64_t lc = g_avr->cycle - l0;
  int live = 0;
  uint64_t sum_cycles = 0;
  uint32_t live_max = 0;
  uint32_t first_ts = 0;
  uint32_t last_ts = 0;
  uint32_t min_d = 0xFFFFFFFFu;
  uint32_t max_d = 0;
  bool codes_ok = true;
  for (const Msg& m : g_msgs) {
    p::FrameMsg fm;
    if (m.type != p::msg::kFrame ||
        !p::parse_frame(m.payload.data(), static_cast<uint16_t>(m.payload.size()), &fm))
      continue;
    if (live > 0) {
      const uint32_t d = fm.timestamp_us - last_ts;
      if (d < min_d) min_d = d;
      if (d > max_d) max_d = d;
    } else {
      first_ts = fm.timestamp_us;
    }
    last_ts = fm.timestamp_us;
    sum_cycles += fm.cycles;
    if (fm.cycles > live_max) live_max = fm.cycles;
    // simavr's ADC converts floor(mV 1023 / Vref) (not the datasheet's 1024): codes 204, 306,
    // 409 | 511, 613, 716, ten of each per frame; only the lock flag (no lock lines driven) may
    // be set.
    codes_ok = codes_ok &&
               fm.carrier[0].s_phi_q29 == fw::ratio_q29(10 * (306 - 204), 10 * (306 + 204)) &&
               fm.carrier[1].s_phi_q29 == fw::ratio_q29(10 * (613 - 511), 10 * (613 + 511)) &&
               fm.carrier[0].s_psi_q29 ==
                   fw::ratio_q29(10 * (2 * 409 - 204 - 306), 10 * (2 * 409 + 204 + 306)) &&
               fm.carrier[0].flags == fw::kFlagUnlocked && fm.carrier[1].flags == fw::kFlagUnlocked;
    ++live;
  }
  const double isr_load = 100.0 * static_cast<double>(g_isr_cycles) / static_cast<double>(lc);
  const double proc_load =
      live ? 100.0 * static_cast<double>(sum_cycles) / static_cast<double>(lc) : 0.0;
  std::printf(
      "live: %d frames in 1 s, period %.4f ms (min %u, max %u us), processing mean %.0f max %u "
      "cycles (%.1f %% CPU), "
      "interrupt handlers %.1f %% CPU\n",
      live, live > 1 ? (last_ts - first_ts) / 1000.0 / (live - 1) : 0.0, min_d, max_d,
      live ? static_cast<double>(sum_cycles) / live : 0.0, live_max, proc_load, isr_load);
  for (size_t i = 0; i < g_vectors.size(); ++i) {
    if (g_vector_calls[i] == 0) continue;
    std::printf("  %s: %llu calls/s, %.1f cycles each, %.2f %% CPU\n", g_vector_names[i].c_str(),
                static_cast<unsigned long long>(g_vector_calls[i]),
                static_cast<double>(g_vector_cycles[i]) / static_cast<double>(g_vector_calls[i]),
                100.0 * static_cast<double>(g_vector_cycles[i]) / static_cast<double>(lc));
  }
  // Total CPU load: every interrupt handler plus the main loop's per-frame work outside them
  // (the budget: 25 %, docs/performance.md; the gate: the measured load plus a margin).
  const double send_load = 100.0 * static_cast<double>(g_send_cycles) / static_cast<double>(lc);
  std::printf(
      "live: CPU load %.1f %% = interrupt handlers %.1f %% + send_frame outside them %.1f %% "
      "(%llu calls, %.0f cycles each: processing, FRAME encoding, transmit ring)\n",
      isr_load + send_load, isr_load, send_load, static_cast<unsigned long long>(g_send_calls),
      g_send_calls ? static_cast<double>(g_send_cycles) / static_cast<double>(g_send_calls) : 0.0);
  check(g_send_addr != 0 && g_send_calls >= 99, "live: BoardApp::send_frame found and timed");
  check(isr_load + send_load <= 19.5, "live: total CPU load within the 19.5 % gate");
  check(live >= 99 && live <= 101 && codes_ok,
        "live: 100 frames/s of the injected millivolts' codes");
  check(min_d >= 9990 && max_d <= 10010, "live: frame period 10 ms +- 10 us");
  // A full-scale input on ADC4 (carrier 1's Ph_r): its code 1023 reaches sat_code through the
  // channel's maximum (the slot handler's max_code), so carrier 1 is flagged saturated and
  // carrier 0 is not.
  avr_raise_irq(avr_io_getirq(g_avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC0 + 4), 5000);
  run(in, 16000 * 25);  // the frame under way when the input changed
  g_msgs.clear();
  run(in, 16000 * 40);
  int sat_seen = 0;
  int sat_right = 0;
  for (const Msg& m : g_msgs) {
    p::FrameMsg fm;
    if (m.type != p::msg::kFrame ||
        !p::parse_frame(m.payload.data(), static_cast<uint16_t>(m.payload.size()), &fm))
      continue;
    ++sat_seen;
    if ((fm.carrier[1].flags & fw::kFlagSaturated) && !(fm.carrier[0].flags & fw::kFlagSaturated))
      ++sat_right;
  }
  std::printf("live: full scale on ADC4: %d of %d frames flag carrier 1 (only) saturated\n",
              sat_right, sat_seen);
  check(sat_seen >= 3 && sat_right == sat_seen, "live: a full-scale input flags its carrier");

  // Configuration through EEPROM and a reset, then a corrupted EEPROM.
  p::SetModeMsg idle{p::kModeIdle, 0};
  send(p::encode_set_mode, idle);
  wait_msg(in, 16000 * 50);
  p::DeviceConfig c = p::default_device_config();
  c.pipeline.z_um = 2345678;
  c.pipeline.cal[1].psi.b = -4242;
  c.adc_input[3] = 11;
  p::ConfigResultMsg cr{};
  check(upload_config(in, c, &cr) && cr.result == fw::kCheckOk,
        "SET_CONFIG parts ACKed, COMMIT_CONFIG answered with the configuration's CRC");
  send_empty(p::msg::kSaveConfig);
  check(wait_msg(in, 16000000) && g_msgs.back().type == p::msg::kAck, "SAVE_CONFIG acknowledged");
  auto after_reset = [&](uint8_t want_status, int32_t want_z, const char* what) {
    avr_reset(g_avr);
    run(in, 16000 * 20);
    g_dec = p::Decoder(p::kSideHost);
    p::HelloReq hh{p::kProtocolVersion, 77};
    send(p::encode_hello, hh);
    p::HelloResp r{};
    const bool got = wait_msg(in, 16000 * 50) && g_msgs.back().type == p::msg::kHelloResp &&
                     p::parse_hello_resp(g_msgs.back().payload.data(),
                                         static_cast<uint16_t>(g_msgs.back().payload.size()), &r);
    send_empty(p::msg::kGetConfig);
    p::ConfigMsg cm{};
    const bool got_cfg = wait_msg(in, 16000 * 50) && g_msgs.back().type == p::msg::kConfig &&
                         p::parse_config(g_msgs.back().payload.data(),
                                         static_cast<uint16_t>(g_msgs.back().payload.size()), &cm);
    std::printf("after reset: eeprom status %u, z_um %d, reset flags %u\n", r.eeprom_status,
                cm.config.pipeline.z_um, r.reset_flags);
    check(got && got_cfg && r.eeprom_status == want_status && cm.config.pipeline.z_um == want_z,
          what);
  };
  after_reset(p::kEepromOk, 2345678, "saved configuration back after a reset");
  avr_eeprom_desc_t ee = {nullptr, 0, 128};
  avr_ioctl(g_avr, AVR_IOCTL_EEPROM_GET, &ee);
  if (ee.ee) ee.ee[40] = static_cast<uint8_t>(ee.ee[40] ^ 0x01);  // one bit of slot 0's image
  after_reset(p::kEepromBadCrc, p::default_device_config().pipeline.z_um,
              "a corrupted image gives the defaults and says bad CRC");

  // The watchdog runs: WDTCSR (0x60) has WDE and the 250 ms prescaler (WDP2).
  const uint8_t wdtcsr = g_avr->data[0x60];
  std::printf("watchdog: WDTCSR 0x%02x\n", wdtcsr);
  check((wdtcsr & 0x08u) != 0 && (wdtcsr & 0x27u) == 0x04u, "watchdog enabled at 250 ms");

  // RAMEND = 0x21FF: the stack grows down from it.
  std::printf("stack: deepest %u bytes below RAMEND over the whole run\n", 0x21FFu - g_min_sp);
  return g_failures == 0 ? 0 : 1;
}
