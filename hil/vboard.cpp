#include "hil/vboard.hpp"

#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

extern "C" {
#include <avr_adc.h>
#include <avr_eeprom.h>
#include <avr_ioport.h>
#include <avr_uart.h>
#include <sim_avr.h>
#include <sim_elf.h>
#include <sim_hex.h>
#include <sim_io.h>
}

// simavr 1.6's avr_terminate() does not free its irq pool (names, hooks, the iomem irqs): a
// fixed few kB per board, which LeakSanitizer (HC_SANITIZE builds) would report at exit.
extern "C" const char* __lsan_default_suppressions() {
  return "leak:libsimavr.so\n";
}

namespace hc::hil {

namespace {

// ATmega2560 data-space addresses of USART0 (datasheet, register summary).
constexpr uint16_t kUcsr0a = 0xC0, kUbrr0l = 0xC4, kUbrr0h = 0xC5;
constexpr uint8_t kU2x0 = 1u << 1;
// ADC registers (data space) and bits.
constexpr uint16_t kAdcl = 0x78, kAdch = 0x79, kAdcsrb = 0x7B, kAdmux = 0x7C;
constexpr uint8_t kMux5 = 1u << 3, kAdlar = 1u << 5;
constexpr uint8_t kAdcChannels = mega::kAdcInputs;
constexpr uint8_t kSimavrAdcChannels = 8;  // simavr 1.6: adc_values[8], ADC_IRQ_ADC0..7 only
constexpr size_t kRxHold = 256;            // host bytes read ahead of the UART FIFO
constexpr size_t kTxCap = 1u << 20;        // board bytes waiting for a slow client
// Data-space address of PINx for port index 0..10 (A..L, no I; datasheet register summary).
constexpr uint16_t kPinAddr[mega::kPorts] = {0x20, 0x23,  0x26,  0x29,  0x2C, 0x2F,
                                             0x32, 0x100, 0x103, 0x106, 0x109};
std::atomic<int> g_log_level{LOG_ERROR};

void simavr_logger(avr_t*, const int level, const char* format, va_list ap) {
  if (level > g_log_level.load()) return;
  std::fputs("vboard: simavr: ", stderr);
  std::vfprintf(stderr, format, ap);
}

// The emulation never waits for the host in the AVR's sleep: it fast-forwards to the next
// timer event (simavr's own sleep callback would usleep for the emulated duration).
void no_sleep(avr_t*, avr_cycle_count_t) {}

const char* state_name(int s) {
  switch (s) {
    case cpu_Limbo:
      return "limbo";
    case cpu_Stopped:
      return "stopped";
    case cpu_Running:
      return "running";
    case cpu_Sleeping:
      return "sleeping";
    case cpu_Step:
      return "step";
    case cpu_StepDone:
      return "step done";
    case cpu_Done:
      return "done";
    case cpu_Crashed:
      return "crashed";
    default:
      return "not started";
  }
}

void check_drive_pin(uint8_t pin) {
  if (pin >= mega::kPins)
    throw VBoardError("pin " + std::to_string(pin) + " out of range (the Mega has pins 0..69)");
  if (pin < mega::kUartPins)
    throw VBoardError("pin " + std::to_string(pin) +
                      " is UART0 (the link): digital inputs can be driven on pins 2..69");
}

void check_adc_events(const std::vector<AdcEvent>& events) {
  for (const auto& e : events)
    if (e.channel >= kAdcChannels)
      throw VBoardError("ADC schedule: channel " + std::to_string(e.channel) +
                        " out of range (the ATmega2560 has ADC0..ADC15)");
}

void check_pin_events(const std::vector<PinEvent>& events) {
  for (const auto& e : events) check_drive_pin(e.pin);
}

// Names of the signatures (avr-libc's SIGNATURE_0..2) of the AVRs an ELF for a Mega is most
// often confused with.
std::string mcu_of_signature(const uint8_t sig[3]) {
  static const struct {
    uint8_t s[3];
    const char* name;
  } kKnown[] = {{{0x1E, 0x98, 0x01}, "ATmega2560"}, {{0x1E, 0x98, 0x02}, "ATmega2561"},
                {{0x1E, 0x97, 0x03}, "ATmega1280"}, {{0x1E, 0x97, 0x05}, "ATmega1284P"},
                {{0x1E, 0x95, 0x0F}, "ATmega328P"}, {{0x1E, 0x95, 0x14}, "ATmega328"},
                {{0x1E, 0x95, 0x87}, "ATmega32U4"}, {{0x1E, 0x94, 0x0B}, "ATmega168P"},
                {{0x1E, 0x94, 0x06}, "ATmega168"},  {{0x1E, 0x93, 0x0F}, "ATmega88P"}};
  for (const auto& k : kKnown)
    if (std::memcmp(k.s, sig, 3) == 0) return k.name;
  return "an unknown AVR";
}

std::string hex3(const uint8_t b[3]) {
  char t[16];
  std::snprintf(t, sizeof t, "%02X %02X %02X", b[0], b[1], b[2]);
  return t;
}

// avr-gcc's architecture in e_flags (EF_AVR_ARCH_MASK): the ATmega2560 is avr6.
std::string avr_arch_name(unsigned arch) {
  if (arch >= 100) return arch == 100 ? "avrtiny" : "avrxmega" + std::to_string(arch - 100);
  return "avr" + std::to_string(arch);
}

// Checks that `path` is an AVR ELF built for the board simavr emulates (the ATmega2560), before
// anything is loaded: an ELF for another AVR would run in the emulated Mega with the wrong
// registers and vectors and only time out later. The MCU is read from the ELF's own record:
// simavr's .mmcu section (AVR_MCU(), its name tag) or avr-libc's .signature section
// (<avr/signature.h>: SIGNATURE_2, SIGNATURE_1, SIGNATURE_0); without either, from the
// architecture avr-gcc writes into e_flags (avr6 for the ATmega2560; avr5 is the ATmega328P's).
void check_elf(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    throw VBoardError("firmware ELF " + path + ": no such file (build the firmware first)");
  if (!std::filesystem::is_regular_file(path, ec))
    throw VBoardError("firmware ELF " + path + ": not a regular file");
  const auto size = std::filesystem::file_size(path, ec);
  if (ec || size > (uint64_t{64} << 20))
    throw VBoardError("firmware ELF " + path + ": over 64 MiB, not an AVR firmware ELF");
  std::ifstream f(path, std::ios::binary);
  std::vector<uint8_t> e(static_cast<size_t>(size));
  f.read(reinterpret_cast<char*>(e.data()), static_cast<std::streamsize>(e.size()));
  if (static_cast<uint64_t>(f.gcount()) != size)
    throw VBoardError("firmware ELF " + path + ": read error");
  if (e.size() < 4 || !(e[0] == 0x7F && e[1] == 'E' && e[2] == 'L' && e[3] == 'F'))
    throw VBoardError("firmware ELF " + path +
                      ": not an ELF file (no ELF magic; give the .elf, not the .hex)");
  if (e.size() < 52) throw VBoardError("firmware ELF " + path + ": truncated ELF header");
  const bool le = e[5] == 1;  // EI_DATA
  const auto u16 = [&](size_t o) -> unsigned {
    const unsigned a = e[o], b = e[o + 1];
    return le ? (a | (b << 8u)) : (b | (a << 8u));
  };
  const auto u32 = [&](size_t o) -> uint32_t {
    return le ? (uint32_t{e[o]} | (uint32_t{e[o + 1]} << 8) | (uint32_t{e[o + 2]} << 16) |
                 (uint32_t{e[o + 3]} << 24))
              : (uint32_t{e[o + 3]} | (uint32_t{e[o + 2]} << 8) | (uint32_t{e[o + 1]} << 16) |
                 (uint32_t{e[o]} << 24));
  };
  const unsigned machine = u16(18);
  if (e[4] != 1 || machine != 83)  // ELFCLASS32, EM_AVR
    throw VBoardError("firmware ELF " + path + ": not an AVR ELF (e_machine " +
                      std::to_string(machine) + ", expected 83 = AVR; built with avr-gcc?)");
  const std::string arch = avr_arch_name(u32(36) & 0x7Fu);  // e_flags & EF_AVR_ARCH_MASK

  // Sections: find .mmcu and .signature.
  const uint32_t shoff = u32(32);
  const unsigned shentsize = u16(46), shnum = u16(48), shstrndx = u16(50);
  std::string mmcu_name;
  bool have_sig = false;
  uint8_t sig[3] = {0, 0, 0};
  const auto in_file = [&](uint64_t off, uint64_t len) { return off + len <= e.size(); };
  if (shoff != 0 && shentsize >= 40 && shstrndx < shnum &&
      in_file(shoff, uint64_t{shnum} * shentsize)) {
    const size_t str_hdr = shoff + size_t{shstrndx} * shentsize;
    const uint32_t str_off = u32(str_hdr + 16), str_size = u32(str_hdr + 20);
    for (unsigned i = 0; i < shnum && in_file(str_off, str_size); ++i) {
      const size_t h = shoff + size_t{i} * shentsize;
      const uint32_t name = u32(h), off = u32(h + 16), len = u32(h + 20);
      if (name >= str_size || !in_file(off, len)) continue;
      const char* n = reinterpret_cast<const char*>(&e[str_off + name]);
      const std::string sname(n, strnlen(n, str_size - name));
      if (sname == ".signature" && len >= 3) {
        // avr-libc stores SIGNATURE_2, SIGNATURE_1, SIGNATURE_0.
        sig[0] = e[off + 2];
        sig[1] = e[off + 1];
        sig[2] = e[off];
        have_sig = true;
      } else if (sname == ".mmcu") {
        // Tags {tag, len, data[len]}; tag 1 (AVR_MMCU_TAG_NAME) is the MCU's name.
        for (size_t p = off; p + 2 <= size_t{off} + len;) {
          const uint8_t tag = e[p], tl = e[p + 1];
          if (tag == 0 || p + 2 + tl > size_t{off} + len) break;
          if (tag == 1) {
            const char* s = reinterpret_cast<const char*>(&e[p + 2]);
            mmcu_name.assign(s, strnlen(s, tl));
          }
          p += 2u + tl;
        }
      }
    }
  }
  const std::string rebuild = ": rebuild it with avr-gcc -mmcu=atmega2560";
  if (!mmcu_name.empty()) {
    std::string lower = mmcu_name;
    for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (lower != "atmega2560")
      throw VBoardError("firmware ELF " + path + ": built for the " + mmcu_name + " (.mmcu, " +
                        arch + "), not the ATmega2560 the virtual board emulates" + rebuild);
    return;
  }
  static const uint8_t kMega[3] = {0x1E, 0x98, 0x01};
  if (have_sig) {
    if (std::memcmp(sig, kMega, 3) != 0)
      throw VBoardError("firmware ELF " + path + ": built for the " + mcu_of_signature(sig) +
                        " (.signature " + hex3(sig) + ", " + arch +
                        "), not the ATmega2560 the virtual board emulates (" + hex3(kMega) + ")" +
                        rebuild);
    return;
  }
  if (arch != "avr6")
    throw VBoardError("firmware ELF " + path + ": built for " + arch +
                      " (no .mmcu or .signature section names the MCU), not the ATmega2560's "
                      "avr6" +
                      rebuild);
}

}  // namespace

AdcEvent adc_event_at_time(double seconds, uint8_t channel, uint32_t millivolts,
                           uint32_t frequency_hz) {
  if (!(seconds >= 0.0) || !std::isfinite(seconds))
    throw VBoardError("ADC event time must be a finite number of seconds >= 0");
  return AdcEvent{static_cast<uint64_t>(std::llround(seconds * frequency_hz)), channel, millivolts};
}

MegaPin mega_pin(uint8_t pin) {
  if (pin >= mega::kPins)
    throw VBoardError("pin " + std::to_string(pin) + " out of range (the Mega has pins 0..69)");
  return MegaPin{mega::kPortLetter[mega::pin_port(pin)], mega::pin_bit(pin)};
}

std::string default_bootloader_hex() {
  static const char* kCandidates[] = {
      "/usr/share/arduino/hardware/arduino/avr/bootloaders/stk500v2/stk500boot_v2_mega2560.hex",
      "/usr/share/arduino/hardware/arduino/bootloaders/stk500v2/stk500boot_v2_mega2560.hex",
  };
  for (const char* c : kCandidates) {
    std::error_code ec;
    if (std::filesystem::is_regular_file(c, ec)) return c;
  }
  return "";
}

void VBoard::set_simavr_log_level(int level) {
  g_log_level.store(level);
}

struct VBoard::Sim {
  VBoard* owner = nullptr;
  avr_t* avr = nullptr;
  avr_irq_t* uart_in = nullptr;
  avr_irq_t* adc[kSimavrAdcChannels] = {};
  // ADC8..ADC15, which simavr 1.6 does not model: their millivolts, and simavr's own ADCL/ADCH
  // read handlers, which still serve ADC0..7 and the internal inputs.
  uint32_t high_mv[kAdcChannels - kSimavrAdcChannels] = {};
  bool high_latched = false;
  avr_io_read_t simavr_read_l = nullptr, simavr_read_h = nullptr;
  void *simavr_read_l_param = nullptr, *simavr_read_h_param = nullptr;
  bool xoff = true;  // no room until the UART says so (RXEN with an empty FIFO raises XON)
  bool baud_written = false;
  std::deque<uint8_t> rx;   // host -> board
  std::vector<uint8_t> tx;  // board -> host
  // One scheduled change: an ADC input's millivolts or a pin's level.
  struct Ev {
    uint64_t cycle = 0;
    bool pin = false;    // else ADC
    uint8_t target = 0;  // ADC input or Mega pin
    uint32_t value = 0;  // millivolts or level
  };
  std::vector<Ev> schedule;  // sorted by cycle; [next, end) still to apply
  size_t next = 0;
  uint32_t cur_mv[kAdcChannels] = {};  // every input's millivolts now (for the trace)
  avr_irq_t* pin_irq[mega::kPins] = {};
  // The armed trigger: its events wait here (cycles relative) until the register write.
  bool trigger_armed = false;
  ScheduleTrigger trigger{};
  std::vector<Ev> trigger_events;
  struct WriteHook {
    Sim* sim;
    uint16_t addr;
  };
  std::deque<WriteHook> hooks;  // stable addresses for the irq callbacks' params

  void feed() {
    while (!xoff && !rx.empty()) {
      const uint8_t b = rx.front();
      rx.pop_front();
      owner->bytes_to_board_.fetch_add(1);
      avr_raise_irq(uart_in, b);  // may raise XOFF (FIFO full) before returning
    }
  }

  void apply(const AdcEvent& e) {
    if (e.channel < kSimavrAdcChannels)
      avr_raise_irq(adc[e.channel], e.millivolts);
    else
      high_mv[e.channel - kSimavrAdcChannels] = e.millivolts;
    cur_mv[e.channel] = e.millivolts;
    owner->adc_applied_.fetch_add(1);
  }
  void apply_pin(const PinEvent& e) { avr_raise_irq(pin_irq[e.pin], e.high ? 1 : 0); }
  void apply(const Ev& e) {
    if (e.pin)
      apply_pin(PinEvent{e.cycle, e.target, e.value != 0});
    else
      apply(AdcEvent{e.cycle, e.target, e.value});
  }
  static Ev ev(const AdcEvent& e) { return Ev{e.cycle, false, e.channel, e.millivolts}; }
  static Ev ev(const PinEvent& e) { return Ev{e.cycle, true, e.pin, e.high ? 1u : 0u}; }
  void snapshot_pins() {
    for (uint8_t p = 0; p < mega::kPorts; ++p) owner->pin_regs_[p].store(avr->data[kPinAddr[p]]);
  }

  // Trigger: hook the register's writes once (iomem irq, unfiltered so a repeated value is seen).
  void arm_trigger(const ScheduleTrigger& t, std::vector<Ev> events) {
    const bool hooked = std::any_of(hooks.begin(), hooks.end(),
                                    [&](const WriteHook& h) { return h.addr == t.data_addr; });
    if (!hooked) {
      hooks.push_back(WriteHook{this, t.data_addr});
      avr_irq_t* irq = avr_iomem_getirq(avr, t.data_addr, nullptr, AVR_IOMEM_IRQ_ALL);
      avr_irq_set_flags(irq, static_cast<uint8_t>(avr_irq_get_flags(irq) & ~IRQ_FLAG_FILTERED));
      avr_irq_register_notify(irq, on_write, &hooks.back());
    }
    trigger = t;
    trigger_events = std::move(events);
    trigger_armed = true;
  }
  static void on_write(avr_irq_t*, uint32_t value, void* param) {
    auto* h = static_cast<WriteHook*>(param);
    Sim* s = h->sim;
    if (!s->trigger_armed || s->trigger.data_addr != h->addr || !(value & s->trigger.mask)) return;
    s->trigger_armed = false;
    const uint64_t c0 = s->avr->cycle;
    s->owner->trigger_cycle_.store(static_cast<int64_t>(c0));
    for (auto& e : s->trigger_events) e.cycle += c0;
    s->add_schedule(std::move(s->trigger_events));
    s->trigger_events.clear();
    s->arm_timer();
  }

  // The trace: every ADCL read (called after the read handler latched ADCL/ADCH).
  void trace_read() {
    if (!owner->trace_on_.load(std::memory_order_relaxed)) return;
    const uint8_t admux = avr->data[kAdmux];
    const uint8_t mux = admux & 0x1Fu;
    AdcRead r;
    r.cycle = avr->cycle;
    r.input = mux < 8 ? static_cast<uint8_t>(mux | ((avr->data[kAdcsrb] & kMux5) ? 8u : 0u))
                      : kAdcReadNotSingleEnded;
    r.millivolts = r.input < kAdcChannels ? cur_mv[r.input] : 0;
    r.vref_mv = vref();
    uint32_t code = avr->data[kAdcl] | (static_cast<uint32_t>(avr->data[kAdch]) << 8);
    if (admux & kAdlar) code >>= 6;
    r.code = static_cast<uint16_t>(code & 0x3FFu);
    std::lock_guard<std::mutex> l(owner->trace_mu_);
    if (owner->trace_.size() >= VBoard::kAdcTraceCap)
      owner->trace_dropped_.fetch_add(1);
    else
      owner->trace_.push_back(r);
  }

  static avr_cycle_count_t on_timer(avr_t* avr, avr_cycle_count_t, void* param) {
    // Applies every event due at or before now; returns the next event's cycle (0 = none).
    auto* s = static_cast<Sim*>(param);
    while (s->next < s->schedule.size() && s->schedule[s->next].cycle <= avr->cycle)
      s->apply(s->schedule[s->next++]);
    if (s->next == s->schedule.size()) return 0;
    return std::max<avr_cycle_count_t>(s->schedule[s->next].cycle, avr->cycle + 1);
  }

  void arm_timer() {
    avr_cycle_timer_cancel(avr, on_timer, this);
    on_timer(avr, avr->cycle, this);  // applies what is due now
    if (next < schedule.size())
      avr_cycle_timer_register(avr, std::max<uint64_t>(1, schedule[next].cycle - avr->cycle),
                               on_timer, this);
  }

  void add_schedule(std::vector<Ev> ev) {
    // Keep what was applied; merge the rest with the new events, stable by cycle.
    std::vector<Ev> rest(schedule.begin() + static_cast<std::ptrdiff_t>(next), schedule.end());
    rest.insert(rest.end(), ev.begin(), ev.end());
    std::stable_sort(rest.begin(), rest.end(),
                     [](const Ev& a, const Ev& b) { return a.cycle < b.cycle; });
    schedule = std::move(rest);
    next = 0;
  }

  // Single-ended ADC8..15 (ADCSRB.MUX5 = 1, MUX4:0 = 0..7), else -1.
  int high_channel() const {
    const uint8_t mux = avr->data[kAdmux] & 0x1Fu;
    if (!(avr->data[kAdcsrb] & kMux5) || mux >= 8) return -1;
    return 8 + mux;
  }
  // The same transfer as simavr's for ADC0..7 (simavr_adc_code), the same reference choice
  // (REFS1:0 = AREF, AVCC, 1.1 V, 2.56 V) and ADLAR, latched on the ADCL read like simavr.
  // The reference REFS1:0 selects: AREF, AVCC, 1.1 V, 2.56 V (simavr's 3300 mV if unset).
  uint32_t vref() const {
    static const uint32_t kInternal[4] = {0, 0, 1100, 2560};
    const uint8_t refs = static_cast<uint8_t>(avr->data[kAdmux] >> 6);
    const uint32_t v = refs == 0 ? avr->aref : refs == 1 ? avr->avcc : kInternal[refs];
    return v ? v : 3300;
  }
  void latch_high(int ch) {
    uint32_t code = simavr_adc_code(high_mv[ch - kSimavrAdcChannels], vref());
    if (avr->data[kAdmux] & kAdlar) code <<= 6;
    avr->data[kAdcl] = static_cast<uint8_t>(code & 0xFFu);
    avr->data[kAdch] = static_cast<uint8_t>(code >> 8);
    high_latched = true;
  }
  static uint8_t read_adcl(avr_t* avr, avr_io_addr_t addr, void* param) {
    auto* s = static_cast<Sim*>(param);
    const int ch = s->high_channel();
    uint8_t v = 0;
    if (ch < 0) {
      v = s->simavr_read_l(avr, addr, s->simavr_read_l_param);
    } else {
      s->latch_high(ch);
      v = avr->data[addr];
    }
    s->trace_read();
    return v;
  }
  static uint8_t read_adch(avr_t* avr, avr_io_addr_t addr, void* param) {
    auto* s = static_cast<Sim*>(param);
    const int ch = s->high_channel();
    if (ch < 0) return s->simavr_read_h(avr, addr, s->simavr_read_h_param);
    if (!s->high_latched) s->latch_high(ch);  // ADCH read alone (ADLAR, 8-bit use)
    s->high_latched = false;
    return avr->data[addr];
  }

  uint32_t baud() const {
    if (!baud_written) return 0;
    const uint32_t ubrr = avr->data[kUbrr0l] | ((avr->data[kUbrr0h] & 0x0Fu) << 8);
    const uint32_t div = (avr->data[kUcsr0a] & kU2x0) ? 8u : 16u;
    return avr->frequency / div / (ubrr + 1);
  }

  static void on_output(avr_irq_t*, uint32_t value, void* param) {
    auto* s = static_cast<Sim*>(param);
    s->tx.push_back(static_cast<uint8_t>(value & 0xFFu));
    s->owner->bytes_from_board_.fetch_add(1);
  }
  static void on_xoff(avr_irq_t*, uint32_t value, void* param) {
    static_cast<Sim*>(param)->xoff = value != 0;
  }
  static void on_xon(avr_irq_t*, uint32_t, void* param) {
    auto* s = static_cast<Sim*>(param);
    s->xoff = false;
    s->feed();
  }
  static void on_ubrr(avr_irq_t*, uint32_t, void* param) {
    static_cast<Sim*>(param)->baud_written = true;
  }
  // EECR written with EEPE (bit 1) set: the chip starts one EEPROM byte write.
  static void on_eecr(avr_irq_t*, uint32_t value, void* param) {
    if (!(value & 0x02u)) return;
    Sim* s = static_cast<Sim*>(param);
    const uint64_t n = s->owner->eeprom_writes_.fetch_add(1) + 1;
    if (n == s->owner->eeprom_cut_at_.load()) s->eeprom_cut = true;
  }
  bool eeprom_cut = false;  // reset_at_eeprom_write's write happened: reset after this instruction
};

namespace {

constexpr uint16_t kEecr = 0x3F;  // data-space address of EECR (ATmega2560 datasheet §8.8)

// The ATmega2560's EEPROM inside simavr (avr->eeprom is not public: the eeprom module's ioctl
// hands out its buffer).
uint8_t* eeprom_bytes(avr_t* avr, uint32_t* size) {
  // With ee = nullptr the ioctl points ee at the buffer (some simavr versions return -1 even
  // then, so the pointer is what tells).
  avr_eeprom_desc_t d{};
  d.size = avr->e2end + 1u;
  avr_ioctl(avr, AVR_IOCTL_EEPROM_GET, &d);
  if (!d.ee) return nullptr;
  *size = d.size;
  return d.ee;
}

}  // namespace

VBoard::VBoard(VBoardConfig config) : config_(std::move(config)), sim_(std::make_unique<Sim>()) {
  static std::once_flag once;
  std::call_once(once, [] { avr_global_logger_set(simavr_logger); });
  if (config_.elf.empty() && config_.bootloader_hex.empty())
    throw VBoardError("virtual board: no firmware ELF given (and no bootloader to flash one)");
  if (!config_.elf.empty()) check_elf(config_.elf);
  if (!config_.bootloader_hex.empty()) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(config_.bootloader_hex, ec))
      throw VBoardError("bootloader " + config_.bootloader_hex +
                        ": no such file (Debian: apt-get install arduino-core-avr)");
  }
  if (config_.frequency_hz == 0) throw VBoardError("virtual board: frequency must be > 0 Hz");
  check_adc_events(config_.adc_schedule);
  realtime_.store(config_.realtime);
  reset_on_open_.store(config_.reset_on_open);

  Sim& s = *sim_;
  s.owner = this;
  s.avr = avr_make_mcu_by_name("atmega2560");
  if (!s.avr) throw VBoardError("libsimavr has no atmega2560 core");
  avr_t* avr = s.avr;
  if (avr_init(avr) != 0) {
    std::free(avr);
    throw VBoardError("libsimavr: avr_init failed for atmega2560");
  }
  auto fail = [&](const std::string& msg) {
    avr_terminate(avr);
    std::free(avr);
    s.avr = nullptr;
    throw VBoardError(msg);
  };
  if (!config_.elf.empty()) {
    elf_firmware_t fw;
    std::memset(&fw, 0, sizeof fw);
    if (elf_read_firmware(config_.elf.c_str(), &fw) != 0)
      fail("firmware ELF " + config_.elf + ": libsimavr cannot load it (corrupt ELF?)");
    if (fw.flashsize == 0) fail("firmware ELF " + config_.elf + ": has no code (.text is empty)");
    if (fw.flashsize > avr->flashend + 1)
      fail("firmware ELF " + config_.elf + ": " + std::to_string(fw.flashsize) +
           " bytes of code do not fit the ATmega2560's flash");
    fw.frequency = config_.frequency_hz;
    fw.vcc = config_.vcc_mv;
    fw.avcc = config_.avcc_mv;
    fw.aref = config_.aref_mv;
    avr_load_firmware(avr, &fw);
    std::free(fw.flash);
    std::free(fw.eeprom);
#if ELF_SYMBOLS
    for (uint32_t i = 0; i < fw.symbolcount; ++i) std::free(fw.symbol[i]);
    std::free(fw.symbol);
#endif
  }
  if (!config_.bootloader_hex.empty()) {
    ihex_chunk_p chunks = nullptr;
    const int n = read_ihex_chunks(config_.bootloader_hex.c_str(), &chunks);
    if (n <= 0) fail("bootloader " + config_.bootloader_hex + ": not a readable Intel HEX file");
    uint32_t lowest = UINT32_MAX;
    for (int i = 0; i < n; ++i) {
      if (chunks[i].baseaddr + chunks[i].size > avr->flashend + 1) {
        free_ihex_chunks(chunks);
        fail("bootloader " + config_.bootloader_hex + ": data beyond the ATmega2560's flash");
      }
      avr_loadcode(avr, chunks[i].data, chunks[i].size, chunks[i].baseaddr);
      lowest = std::min(lowest, chunks[i].baseaddr);
    }
    free_ihex_chunks(chunks);
    avr->reset_pc = lowest;  // BOOTRST: reset into the boot section
    avr->pc = lowest;
    avr->codeend = avr->flashend;  // the application is flashed later
  }
  avr->frequency = config_.frequency_hz;
  avr->vcc = config_.vcc_mv;
  avr->avcc = config_.avcc_mv;
  avr->aref = config_.aref_mv;
  avr->sleep = no_sleep;
  avr->log = LOG_TRACE;  // filtering happens in simavr_logger (g_log_level)

  uint32_t flags = 0;
  avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
  flags &= ~static_cast<uint32_t>(AVR_UART_FLAG_STDIO | AVR_UART_FLAG_POLL_SLEEP);
  avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
  s.uart_in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT),
                          Sim::on_output, &s);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON),
                          Sim::on_xon, &s);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF),
                          Sim::on_xoff, &s);
  avr_irq_t* ubrr = avr_iomem_getirq(avr, kUbrr0l, nullptr, AVR_IOMEM_IRQ_ALL);
  avr_irq_set_flags(ubrr, static_cast<uint8_t>(avr_irq_get_flags(ubrr) & ~IRQ_FLAG_FILTERED));
  avr_irq_register_notify(ubrr, Sim::on_ubrr, &s);
  avr_irq_t* eecr = avr_iomem_getirq(avr, kEecr, nullptr, AVR_IOMEM_IRQ_ALL);
  avr_irq_set_flags(eecr, static_cast<uint8_t>(avr_irq_get_flags(eecr) & ~IRQ_FLAG_FILTERED));
  avr_irq_register_notify(eecr, Sim::on_eecr, &s);
  if (!config_.eeprom_file.empty()) {
    uint32_t size = 0;
    uint8_t* ee = eeprom_bytes(avr, &size);
    if (!ee) fail("libsimavr: the atmega2560 core has no EEPROM");
    std::error_code ec;
    if (std::filesystem::exists(config_.eeprom_file, ec)) {
      std::ifstream in(config_.eeprom_file, std::ios::binary);
      std::vector<char> bytes((std::istreambuf_iterator<char>(in)),
                              std::istreambuf_iterator<char>());
      if (!in.good() && !in.eof()) fail("EEPROM file " + config_.eeprom_file + ": unreadable");
      if (bytes.size() != size)
        fail("EEPROM file " + config_.eeprom_file + ": " + std::to_string(bytes.size()) +
             " bytes, the ATmega2560's EEPROM has " + std::to_string(size) +
             " (not a virtual board's EEPROM file?)");
      std::memcpy(ee, bytes.data(), size);
    }
  }
  for (uint8_t c = 0; c < kSimavrAdcChannels; ++c)
    s.adc[c] = avr_io_getirq(avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC0 + c);
  if (!s.uart_in || !s.adc[0]) fail("libsimavr: the atmega2560 core lacks UART0 or ADC irqs");
  for (uint8_t pin = mega::kUartPins; pin < mega::kPins; ++pin) {
    const MegaPin mp = mega_pin(pin);
    s.pin_irq[pin] = avr_io_getirq(avr, static_cast<uint32_t>(AVR_IOCTL_IOPORT_GETIRQ(mp.port)),
                                   IOPORT_IRQ_PIN0 + mp.bit);
    if (!s.pin_irq[pin])
      fail(std::string("libsimavr: the atmega2560 core lacks I/O port ") + mp.port);
  }
  // ADC8..15: wrap simavr's ADCL/ADCH read handlers (replaced in place, as avr_register_io_read
  // would, without its "already registered" warning).
  auto& io_l = avr->io[AVR_DATA_TO_IO(kAdcl)].r;
  auto& io_h = avr->io[AVR_DATA_TO_IO(kAdch)].r;
  if (!io_l.c || !io_h.c) fail("libsimavr: the atmega2560 core has no ADCL/ADCH read handlers");
  s.simavr_read_l = io_l.c;
  s.simavr_read_l_param = io_l.param;
  s.simavr_read_h = io_h.c;
  s.simavr_read_h_param = io_h.param;
  io_l.c = Sim::read_adcl;
  io_l.param = &s;
  io_h.c = Sim::read_adch;
  io_h.param = &s;
  {
    std::vector<Sim::Ev> ev;
    for (const auto& e : config_.adc_schedule) ev.push_back(Sim::ev(e));
    s.add_schedule(std::move(ev));
  }

  // The pty: raw, so the line discipline never echoes or translates the link's bytes. The
  // slave is closed again at once: the master then reports POLLHUP exactly while no client has
  // the pty open, which is how a client's open (a Mega's DTR reset) is seen.
  termios raw{};
  ::cfmakeraw(&raw);
  int slave = -1;
  char name[256] = {};
  if (::openpty(&master_fd_, &slave, name, &raw, nullptr) != 0)
    fail(std::string("openpty failed: ") + std::strerror(errno));
  ::close(slave);
  ::fcntl(master_fd_, F_SETFL, ::fcntl(master_fd_, F_GETFL) | O_NONBLOCK);
  ::fcntl(master_fd_, F_SETFD, FD_CLOEXEC);
  pty_path_ = name;
  if (!config_.link_path.empty()) {
    std::error_code ec;
    if (std::filesystem::is_symlink(config_.link_path, ec))
      std::filesystem::remove(config_.link_path, ec);
    std::filesystem::create_symlink(pty_path_, config_.link_path, ec);
    if (ec) {
      ::close(master_fd_);
      master_fd_ = -1;
      fail("cannot create the symlink " + config_.link_path + " -> " + pty_path_ + ": " +
           ec.message());
    }
  }
}

VBoard::~VBoard() {
  stop();
  if (!config_.link_path.empty()) {
    std::error_code ec;
    if (std::filesystem::is_symlink(config_.link_path, ec))
      std::filesystem::remove(config_.link_path, ec);
  }
  if (master_fd_ >= 0) ::close(master_fd_);
  if (sim_ && sim_->avr) {
    avr_terminate(sim_->avr);
    std::free(sim_->avr);
  }
}

void VBoard::start() {
  if (started_.exchange(true)) return;
  running_.store(true);
  thread_ = std::thread([this] { run(); });
}

void VBoard::stop() {
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
}

void VBoard::set_adc_mv(uint8_t channel, uint32_t millivolts) {
  if (channel >= kAdcChannels)
    throw VBoardError("ADC channel " + std::to_string(channel) +
                      " out of range (the ATmega2560 has ADC0..ADC15)");
  std::lock_guard<std::mutex> l(mu_);
  pending_now_.push_back(AdcEvent{0, channel, millivolts});
}

void VBoard::schedule_adc(const std::vector<AdcEvent>& events) {
  check_adc_events(events);
  std::lock_guard<std::mutex> l(mu_);
  pending_schedule_.insert(pending_schedule_.end(), events.begin(), events.end());
}

std::vector<AdcRead> VBoard::drain_adc_trace() {
  std::vector<AdcRead> out;
  std::lock_guard<std::mutex> l(trace_mu_);
  out.swap(trace_);
  return out;
}

void VBoard::set_pin(uint8_t pin, bool high) {
  check_drive_pin(pin);
  std::lock_guard<std::mutex> l(mu_);
  pending_pins_now_.push_back(PinEvent{0, pin, high});
}

void VBoard::schedule_pins(const std::vector<PinEvent>& events) {
  check_pin_events(events);
  std::lock_guard<std::mutex> l(mu_);
  pending_pins_.insert(pending_pins_.end(), events.begin(), events.end());
}

bool VBoard::pin_level(uint8_t pin) const {
  mega_pin(pin);  // range check
  return (pin_regs_[mega::pin_port(pin)].load() >> mega::pin_bit(pin)) & 1u;
}

void VBoard::schedule_at_trigger(const ScheduleTrigger& trigger, const std::vector<AdcEvent>& adc,
                                 const std::vector<PinEvent>& pins) {
  check_adc_events(adc);
  check_pin_events(pins);
  if (trigger.mask == 0)
    throw VBoardError("schedule trigger: the mask is 0 (no write could ever fire it)");
  if (trigger.data_addr < 0x20 || trigger.data_addr >= 0x200)
    throw VBoardError("schedule trigger: data address " + std::to_string(trigger.data_addr) +
                      " is not an I/O register (0x20..0x1FF)");
  std::lock_guard<std::mutex> l(mu_);
  pending_trigger_ = PendingTrigger{trigger, adc, pins};
}

void VBoard::reset() {
  reset_request_.store(true);
}

VBoardStats VBoard::stats() const {
  VBoardStats st;
  st.cycles = cycles_.load();
  st.bytes_to_board = bytes_to_board_.load();
  st.bytes_from_board = bytes_from_board_.load();
  st.bytes_dropped_no_client = dropped_.load();
  st.resets = resets_.load();
  st.adc_events_applied = adc_applied_.load();
  st.uart_baud = baud_.load();
  st.cpu_state = state_name(cpu_state_.load());
  return st;
}

std::string VBoard::failure() const {
  std::lock_guard<std::mutex> l(mu_);
  return failure_;
}

bool VBoard::wait_for_cycle(uint64_t cycle, std::chrono::milliseconds timeout) const {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (cycles_.load() < cycle) {
    if (!running_.load() || std::chrono::steady_clock::now() >= deadline)
      return cycles_.load() >= cycle;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return true;
}

void VBoard::run() {
  using clock = std::chrono::steady_clock;
  Sim& s = *sim_;
  avr_t* avr = s.avr;
  const uint64_t chunk = std::max<uint64_t>(1, config_.frequency_hz / 1000);  // 1 ms emulated
  bool connected = false, ever_connected = false, throttled = realtime_.load();
  auto wall0 = clock::now();
  uint64_t cyc0 = avr->cycle;
  std::string why;

  auto do_reset = [&] {
    avr_reset(avr);
    avr->pc = avr->reset_pc;
    avr->sleep = no_sleep;
    s.xoff = true;
    s.rx.clear();
    s.baud_written = false;
    s.arm_timer();  // avr_reset dropped every cycle timer
    resets_.fetch_add(1);
  };

  s.arm_timer();
  while (!stop_.load()) {
    // 1. The pty: who is there, what they sent, what the board sent them.
    pollfd p{master_fd_, POLLIN, 0};
    ::poll(&p, 1, 0);
    const bool now_connected = !(p.revents & POLLHUP);
    if (now_connected && !connected && avr->cycle > 0 && reset_on_open_.load()) do_reset();
    if (now_connected && !connected) ever_connected = true;
    connected = now_connected;
    if (config_.wait_for_client && !ever_connected) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      wall0 = clock::now();
      continue;
    }
    if (connected && (p.revents & POLLIN) && s.rx.size() < kRxHold) {
      uint8_t buf[kRxHold];
      const ssize_t n = ::read(master_fd_, buf, kRxHold - s.rx.size());
      if (n > 0) s.rx.insert(s.rx.end(), buf, buf + n);
    }
    if (!connected) {
      dropped_.fetch_add(s.tx.size());
      s.tx.clear();
    } else if (!s.tx.empty()) {
      const ssize_t w = ::write(master_fd_, s.tx.data(), s.tx.size());
      if (w > 0) s.tx.erase(s.tx.begin(), s.tx.begin() + w);
      if (s.tx.size() > kTxCap) {  // the client stopped reading: keep the newest bytes
        dropped_.fetch_add(s.tx.size() - kTxCap);
        s.tx.erase(s.tx.begin(), s.tx.end() - static_cast<std::ptrdiff_t>(kTxCap));
      }
    }

    // 2. Requests from other threads.
    {
      std::lock_guard<std::mutex> l(mu_);
      for (const auto& e : pending_now_) s.apply(e);
      pending_now_.clear();
      for (const auto& e : pending_pins_now_) s.apply_pin(e);
      pending_pins_now_.clear();
      if (!pending_schedule_.empty() || !pending_pins_.empty()) {
        std::vector<Sim::Ev> ev;
        for (const auto& e : pending_schedule_) ev.push_back(Sim::ev(e));
        for (const auto& e : pending_pins_) ev.push_back(Sim::ev(e));
        s.add_schedule(std::move(ev));
        pending_schedule_.clear();
        pending_pins_.clear();
        s.arm_timer();
      }
      if (pending_trigger_) {
        std::vector<Sim::Ev> ev;
        for (const auto& e : pending_trigger_->adc) ev.push_back(Sim::ev(e));
        for (const auto& e : pending_trigger_->pins) ev.push_back(Sim::ev(e));
        trigger_cycle_.store(-1);
        s.arm_trigger(pending_trigger_->trigger, std::move(ev));
        pending_trigger_.reset();
      }
    }
    if (reset_request_.exchange(false)) do_reset();

    // 3. Feed the UART, then run 1 ms of emulated time.
    s.feed();
    uint64_t end = avr->cycle + chunk;
    if (config_.max_cycles) end = std::min<uint64_t>(end, config_.max_cycles);
    const int64_t hold = hold_offset_.load(), trig = trigger_cycle_.load();
    if (hold >= 0 && trig >= 0) {
      const uint64_t at = static_cast<uint64_t>(trig) + static_cast<uint64_t>(hold);
      if (avr->cycle >= at) {
        held_.store(true);
        holds_.fetch_add(1);
        std::this_thread::sleep_for(std::chrono::microseconds(200));
        continue;  // serve the pty, wait for the hold to move
      }
      end = std::min(end, at);
    }
    held_.store(false);
    int state = avr->state;
    while (avr->cycle < end) {
      state = avr_run(avr);
      if (state == cpu_Done || state == cpu_Crashed) break;
      if (s.eeprom_cut) {
        s.eeprom_cut = false;
        eeprom_cut_at_.store(0);
        do_reset();
        state = avr->state;
        break;
      }
    }
    s.snapshot_pins();  // before the cycle count: a waiter on the cycle sees these levels
    cycles_.store(avr->cycle);
    cpu_state_.store(state);
    baud_.store(s.baud());
    if (state == cpu_Done) {
      why =
          "the firmware stopped (sleep with interrupts disabled, or returned from main) at cycle " +
          std::to_string(avr->cycle);
      break;
    }
    if (state == cpu_Crashed) {
      char pc[32];
      std::snprintf(pc, sizeof pc, "0x%05X", static_cast<unsigned>(avr->pc));
      why = std::string("the firmware crashed (invalid opcode or jump outside the code) at PC ") +
            pc + ", cycle " + std::to_string(avr->cycle);
      break;
    }
    if (config_.max_cycles && avr->cycle >= config_.max_cycles) break;

    // 4. Real time: never more than the chunk ahead of the wall clock.
    const bool rt = realtime_.load();
    if (rt && !throttled) {
      wall0 = clock::now();
      cyc0 = avr->cycle;
    }
    throttled = rt;
    if (rt) {
      const auto target =
          wall0 + std::chrono::nanoseconds(static_cast<int64_t>(
                      static_cast<double>(avr->cycle - cyc0) * 1e9 / config_.frequency_hz));
      const auto now = clock::now();
      if (target > now) {
        std::this_thread::sleep_until(target);
      } else if (now - target > std::chrono::milliseconds(100)) {
        wall0 = now;  // the host fell behind: do not burst to catch up
        cyc0 = avr->cycle;
      }
    }
  }
  // Hand over what the board sent last.
  if (connected && !s.tx.empty()) {
    const ssize_t w = ::write(master_fd_, s.tx.data(), s.tx.size());
    (void)w;
  }
  if (!config_.eeprom_file.empty()) {
    // As a real board keeps its EEPROM unpowered: written whole, then renamed over the old file.
    const std::vector<uint8_t> ee = eeprom();
    const std::string tmp = config_.eeprom_file + ".tmp";
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(ee.data()), static_cast<std::streamsize>(ee.size()));
    out.close();
    std::error_code ec;
    if (out.good()) std::filesystem::rename(tmp, config_.eeprom_file, ec);
    if (!out.good() || ec) {
      if (why.empty()) why = "cannot write the EEPROM file " + config_.eeprom_file;
      std::filesystem::remove(tmp, ec);
    }
  }
  if (!why.empty()) {
    std::lock_guard<std::mutex> l(mu_);
    failure_ = why;
  }
  running_.store(false);
}

std::vector<uint8_t> VBoard::eeprom() const {
  uint32_t size = 0;
  const uint8_t* ee = eeprom_bytes(sim_->avr, &size);
  return ee ? std::vector<uint8_t>(ee, ee + size) : std::vector<uint8_t>();
}

}  // namespace hc::hil
