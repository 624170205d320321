// Virtual board (hil/vboard.hpp) against its own AVR test program, tests/hil/avr/uart_echo.c
// (built by tests/cmake/hil.cmake): boot, UART echo through the pty, UART flow control, the baud
// rate the firmware set, ADC millivolt injection (direct and scheduled in emulated cycles),
// simavr's ADC scaling, the ADC trace, digital inputs on Mega pins, schedules armed on a register
// write, parallel instances, reset on open, and errors for bad input.
#include "hil/vboard.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "hil/fault_transport.hpp"
#include "hil/pty_transport.hpp"

namespace hc::hil {
namespace {

using namespace std::chrono_literals;

#ifndef HC_UART_ECHO_ELF
#define HC_UART_ECHO_ELF ""  // tests/cmake/hil.cmake found no avr-gcc
#endif
const std::string kEcho = HC_UART_ECHO_ELF;

class VBoardTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (kEcho.empty()) GTEST_SKIP() << "uart_echo.elf not built: avr-gcc missing (tools/setup.sh)";
  }
};

VBoardConfig echo_config() {
  VBoardConfig c;
  c.elf = kEcho;
  c.wait_for_client = true;  // nothing is lost before the test opens the pty
  return c;
}

std::string as_text(const std::vector<uint8_t>& b) {
  return std::string(b.begin(), b.end());
}

// Bytes that uart_echo echoes (0xE0..0xF8 are its commands).
std::vector<uint8_t> echo_payload(size_t n, uint32_t seed) {
  std::vector<uint8_t> out(n);
  for (size_t i = 0; i < n; ++i) {
    seed = seed * 1664525u + 1013904223u;
    uint8_t b = static_cast<uint8_t>(seed >> 24);
    if (b >= 0xE0 && b <= 0xF8) b = static_cast<uint8_t>(b - 0x80);
    out[i] = b;
  }
  return out;
}

uint16_t query_adc(PtyTransport& t, uint8_t ch) {
  t.write({static_cast<uint8_t>(0xF0 | ch)});
  const auto r = t.read_bytes(3, 2000ms);
  EXPECT_EQ(r.size(), 3u);
  if (r.size() != 3) return 0xFFFF;
  EXPECT_EQ(r[0], 0xF0 | ch);
  return static_cast<uint16_t>(r[1] | (r[2] << 8));
}

TEST_F(VBoardTest, BootsTheElfAndEchoesBytesThroughItsPty) {
  VBoard board(echo_config());
  board.start();
  PtyTransport t(board.pty_path());
  EXPECT_EQ(as_text(t.read_bytes(5, 3000ms)), "ECHO\n");
  const auto payload = echo_payload(300, 1);
  t.write(payload);
  EXPECT_EQ(t.read_bytes(payload.size(), 3000ms), payload);
  const VBoardStats st = board.stats();
  EXPECT_EQ(st.bytes_to_board, 300u);
  EXPECT_EQ(st.bytes_from_board, 305u);
  EXPECT_EQ(st.bytes_dropped_no_client, 0u);
}

TEST_F(VBoardTest, ReportsTheBaudRateTheFirmwareSet) {
  VBoard board(echo_config());
  EXPECT_EQ(board.uart_baud(), 0u);  // before the firmware wrote UBRR0L
  board.start();
  PtyTransport t(board.pty_path());
  ASSERT_EQ(as_text(t.read_bytes(5, 3000ms)), "ECHO\n");
  // U2X0 = 1, UBRR0 = 16: 16 MHz / 8 / 17.
  EXPECT_EQ(board.uart_baud(), 117647u);
}

TEST_F(VBoardTest, HoldsHostBytesUntilTheFirmwareEnablesItsReceiverAndTheFifoHasRoom) {
  VBoard board(echo_config());
  board.start();
  PtyTransport t(board.pty_path());
  // Sent while the firmware is still sampling its boot ADC run (receiver off), and far more
  // than simavr's 64-byte RX FIFO: every byte must arrive, in order.
  const auto payload = echo_payload(3000, 2);
  t.write(payload);
  EXPECT_EQ(as_text(t.read_bytes(5, 3000ms)), "ECHO\n");
  EXPECT_EQ(t.read_bytes(payload.size(), 5000ms), payload);
}

TEST_F(VBoardTest, AdcReadsInjectedMillivoltsWithSimavrScaling) {
  VBoard board(echo_config());
  board.start();
  PtyTransport t(board.pty_path());
  ASSERT_EQ(as_text(t.read_bytes(5, 3000ms)), "ECHO\n");
  // simavr 1.6: code = mV * 1023 / Vref (truncated), clipped to 1023; Vref = AVcc = 5000 mV.
  const struct {
    uint8_t ch;
    uint32_t mv;
    uint16_t code;
  } cases[] = {{0, 0, 0},       {1, 1, 0},       {2, 5, 1},       {3, 2500, 511},
               {4, 4995, 1021}, {5, 5000, 1023}, {6, 4996, 1022}, {7, 6000, 1023}};
  for (const auto& c : cases) {
    board.set_adc_mv(c.ch, c.mv);
    EXPECT_EQ(query_adc(t, c.ch), c.code) << "channel " << int(c.ch) << " at " << c.mv << " mV";
  }
}

TEST_F(VBoardTest, SimavrMillivoltsForACodeConvertBackToThatCode) {
  for (uint32_t vref : {5000u, 3300u, 1100u}) {
    for (uint32_t code = 0; code <= 1023; ++code) {
      const uint32_t mv = simavr_mv_for_code(static_cast<uint16_t>(code), vref);
      EXPECT_EQ(simavr_adc_code(mv, vref), code) << vref << " mV ref";
      if (mv > 0) {
        EXPECT_EQ(simavr_adc_code(mv - 1, vref), code - 1) << vref << " mV ref";
      }
    }
  }
  // Against the real ATmega2560's ideal transfer floor(mV * 1024 / Vref): same or 1 lower.
  for (uint32_t mv = 0; mv <= 5000; ++mv) {
    const uint32_t real = std::min<uint32_t>(1023, mv * 1024 / 5000);
    const uint32_t sim = simavr_adc_code(mv, 5000);
    EXPECT_TRUE(sim == real || sim + 1 == real) << mv << " mV";
  }
}

TEST_F(VBoardTest, EmulatedAdcReturnsExactlyTheCodeChosenThroughSimavrMvForCode) {
  VBoard board(echo_config());
  board.start();
  PtyTransport t(board.pty_path());
  ASSERT_EQ(as_text(t.read_bytes(5, 3000ms)), "ECHO\n");
  for (const uint16_t code : std::vector<uint16_t>{0, 1, 2, 100, 511, 512, 777, 1000, 1022, 1023}) {
    board.set_adc_mv(2, simavr_mv_for_code(code, 5000));
    EXPECT_EQ(query_adc(t, 2), code);
  }
}

TEST_F(VBoardTest, AdcScheduleIsAppliedAtEmulatedCyclesNotWallClock) {
  // uart_echo samples ADC0 at 1, 2, ..., 20 ms after reset (+ one conversion). The schedule
  // switches 1000 mV -> 3000 mV at 10.5 ms: samples 0..9 see 1000 mV, 10..19 see 3000 mV,
  // however fast or slow the host runs the emulation.
  VBoardConfig c = echo_config();
  c.adc_schedule = {adc_event_at_time(0.0, 0, 1000), adc_event_at_time(0.0105, 0, 3000)};
  VBoard board(c);
  board.start();
  PtyTransport t(board.pty_path());
  ASSERT_EQ(as_text(t.read_bytes(5, 3000ms)), "ECHO\n");
  t.write({0xF8});
  const auto r = t.read_bytes(41, 3000ms);
  ASSERT_EQ(r.size(), 41u);
  EXPECT_EQ(r[0], 0xF8);
  for (size_t i = 0; i < 20; ++i) {
    const uint16_t code = static_cast<uint16_t>(r[1 + 2 * i] | (r[2 + 2 * i] << 8));
    EXPECT_EQ(code, i < 10 ? 204 : 613) << "boot sample " << i;  // 1000*1023/5000, 3000*1023/5000
  }
  EXPECT_EQ(board.stats().adc_events_applied, 2u);
}

TEST_F(VBoardTest, InjectedLinkFaultsReachTheFirmwareExactlyAsRecorded) {
  // Host -> board faults on the way into the emulated UART; uart_echo returns what it got, which
  // must equal the fault record replayed on the original bytes. Bytes below 0x60 stay below
  // uart_echo's command range 0xE0.. even with bit 7 flipped; random inserts are off for the
  // same reason.
  VBoard board(echo_config());
  board.start();
  FaultConfig fc;
  fc.seed = 99;
  fc.direction = FaultConfig::Direction::Write;
  fc.p_drop = fc.p_flip = fc.p_duplicate = 0.01;
  FaultTransport f(std::make_unique<PtyTransport>(board.pty_path()), fc);
  ASSERT_EQ(as_text(f.read_bytes(5, 3000ms)), "ECHO\n");
  std::vector<uint8_t> data = echo_payload(4000, 5);
  for (auto& b : data) b = static_cast<uint8_t>(b % 0x60);
  f.write(data);
  const auto expected = FaultTransport::replay(data, f.events(), true);
  EXPECT_EQ(f.read_bytes(expected.size(), 5000ms), expected);
  const FaultCounts c = f.counts();
  EXPECT_GT(c.byte_faults(), 0u);
  EXPECT_EQ(board.stats().bytes_to_board, expected.size());
}

TEST_F(VBoardTest, ParallelBoardsGetTheirOwnPtys) {
  VBoard a(echo_config()), b(echo_config());
  ASSERT_NE(a.pty_path(), b.pty_path());
  a.start();
  b.start();
  PtyTransport ta(a.pty_path()), tb(b.pty_path());
  ASSERT_EQ(as_text(ta.read_bytes(5, 3000ms)), "ECHO\n");
  ASSERT_EQ(as_text(tb.read_bytes(5, 3000ms)), "ECHO\n");
  const auto pa = echo_payload(100, 3), pb = echo_payload(100, 4);
  ta.write(pa);
  tb.write(pb);
  EXPECT_EQ(ta.read_bytes(100, 3000ms), pa);
  EXPECT_EQ(tb.read_bytes(100, 3000ms), pb);
}

TEST_F(VBoardTest, OutputWithoutAClientIsCountedAsDroppedAndResetOnOpenRebootsTheBoard) {
  VBoardConfig c;
  c.elf = kEcho;
  c.reset_on_open = true;
  VBoard board(c);
  board.start();
  ASSERT_TRUE(board.wait_for_cycle(16000 * 40, 5000ms));  // 40 ms: the banner went out
  EXPECT_EQ(board.stats().bytes_dropped_no_client, 5u);
  PtyTransport t(board.pty_path());  // the open resets the board, like a Mega's DTR
  EXPECT_EQ(as_text(t.read_bytes(5, 3000ms)), "ECHO\n");
  EXPECT_EQ(board.stats().resets, 1u);
}

TEST_F(VBoardTest, SymlinkPointsAtThePtyAndIsRemovedOnDestruction) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("hc_vboard_" + std::to_string(::getpid()) + "_link");
  std::filesystem::create_directories(dir);
  const std::string link = (dir / "ttyVB0").string();
  {
    VBoardConfig c = echo_config();
    c.link_path = link;
    VBoard board(c);
    EXPECT_EQ(board.port_path(), link);
    EXPECT_EQ(std::filesystem::read_symlink(link).string(), board.pty_path());
    EXPECT_TRUE(is_pty_path(link));
    board.start();
    PtyTransport t(link);
    EXPECT_EQ(as_text(t.read_bytes(5, 3000ms)), "ECHO\n");
  }
  EXPECT_FALSE(std::filesystem::exists(std::filesystem::symlink_status(link)));
  std::filesystem::remove_all(dir);
}

TEST_F(VBoardTest, StopsCleanlyAndClientsSeeTheDisconnect) {
  auto board = std::make_unique<VBoard>(echo_config());
  board->start();
  PtyTransport t(board->pty_path());
  ASSERT_EQ(as_text(t.read_bytes(5, 3000ms)), "ECHO\n");
  board->stop();
  EXPECT_FALSE(board->running());
  const uint64_t c = board->cycles();
  EXPECT_EQ(board->cycles(), c);  // the clock no longer moves
  EXPECT_EQ(board->failure(), "");
  board.reset();  // closes the pty master
  uint8_t b = 0;
  EXPECT_THROW(t.read(&b, 1, 1000ms), TransportClosed);
}

TEST_F(VBoardTest, StopsAtMaxCycles) {
  VBoardConfig c;
  c.elf = kEcho;
  c.max_cycles = 160000;  // 10 ms
  VBoard board(c);
  board.start();
  for (int i = 0; i < 5000 && board.running(); ++i) std::this_thread::sleep_for(1ms);
  EXPECT_FALSE(board.running());
  EXPECT_GE(board.cycles(), 160000u);
  EXPECT_LT(board.cycles(), 160000u + 8);  // stopped within one instruction
}

TEST_F(VBoardTest, RejectsMissingNonElfAndNonAvrFilesWithClearErrors) {
  auto error_of = [](const std::string& elf) {
    VBoardConfig c;
    c.elf = elf;
    try {
      VBoard b(c);
    } catch (const VBoardError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(error_of("/nonexistent/fw.elf").find("no such file"), std::string::npos);
  const auto txt =
      std::filesystem::temp_directory_path() / ("hc_vboard_" + std::to_string(::getpid()) + ".hex");
  std::ofstream(txt) << ":00000001FF\n";
  EXPECT_NE(error_of(txt.string()).find("not an ELF file"), std::string::npos);
  std::filesystem::remove(txt);
  EXPECT_NE(error_of("/bin/sh").find("not an AVR ELF"), std::string::npos);
  EXPECT_NE(error_of("").find("no firmware ELF"), std::string::npos);
}

TEST_F(VBoardTest, AdcChannels8To15WhichSimavrLacksReadTheirOwnMillivolts) {
  VBoardConfig c = echo_config();
  c.adc_schedule = {AdcEvent{0, 9, 1000}};
  VBoard board(c);
  board.start();
  PtyTransport t(board.pty_path());
  ASSERT_EQ(as_text(t.read_bytes(5, 3000ms)), "ECHO\n");
  auto query = [&](uint8_t ch) {
    t.write({static_cast<uint8_t>(0xE0 | ch)});
    const auto r = t.read_bytes(3, 2000ms);
    EXPECT_EQ(r.size(), 3u);
    if (r.size() != 3) return -1;
    EXPECT_EQ(r[0], 0xE0 | ch);
    return r[1] | (r[2] << 8);
  };
  EXPECT_EQ(query(9), 204);  // from the schedule: 1000 * 1023 / 5000
  for (uint8_t ch = 8; ch < 16; ++ch) board.set_adc_mv(ch, 300u * ch);
  board.set_adc_mv(1, 4000);
  for (uint8_t ch = 8; ch < 16; ++ch)
    EXPECT_EQ(query(ch), simavr_adc_code(300u * ch, 5000)) << "ADC" << int(ch);
  EXPECT_EQ(query(1), 818);  // ADC1 (simavr's own path) is not disturbed: 4000 * 1023 / 5000
  EXPECT_EQ(query(0), 0);    // nor ADC0, never set
  EXPECT_EQ(query(9), 552);  // 2700 mV
}

TEST_F(VBoardTest, RefusesAdcChannelsTheAtmega2560DoesNotHave) {
  VBoard board(echo_config());
  EXPECT_THROW(board.set_adc_mv(16, 1000), VBoardError);
  EXPECT_THROW(board.schedule_adc({AdcEvent{0, 255, 1000}}), VBoardError);
  VBoardConfig c = echo_config();
  c.adc_schedule = {AdcEvent{0, 16, 1}};
  EXPECT_THROW(VBoard b(c), VBoardError);
  EXPECT_THROW(adc_event_at_time(-1.0, 0, 0), VBoardError);
}

TEST_F(VBoardTest, AdcTraceRecordsEveryConversionTheFirmwareReads) {
  // uart_echo's 20 boot samples of ADC0 (1 ms apart on Timer1), then one query of ADC9 (the
  // board's own ADC8..15 path): each read with its cycle, input, millivolts in effect and code.
  VBoardConfig c = echo_config();
  c.adc_schedule = {adc_event_at_time(0.0, 0, 1000), adc_event_at_time(0.0105, 0, 3000),
                    AdcEvent{0, 9, 2222}};
  VBoard board(c);
  board.set_adc_trace(true);
  board.start();
  PtyTransport t(board.pty_path());
  ASSERT_EQ(as_text(t.read_bytes(5, 3000ms)), "ECHO\n");
  t.write({0xE9});
  ASSERT_EQ(t.read_bytes(3, 2000ms).size(), 3u);
  const std::vector<AdcRead> tr = board.drain_adc_trace();
  ASSERT_EQ(tr.size(), 21u);
  for (size_t i = 0; i < 20; ++i) {
    EXPECT_EQ(tr[i].input, 0) << "read " << i;
    EXPECT_EQ(tr[i].millivolts, i < 10 ? 1000u : 3000u) << "read " << i;
    EXPECT_EQ(tr[i].vref_mv, 5000u);
    EXPECT_EQ(tr[i].code, simavr_adc_code(tr[i].millivolts, 5000)) << "read " << i;
    if (i > 1) {  // the first conversion after ADEN takes 25 ADC clocks instead of 13
      // Timer1 ticks every 16000 cycles; the program's polling loops add a few cycles of jitter.
      const int64_t dt = static_cast<int64_t>(tr[i].cycle - tr[i - 1].cycle);
      EXPECT_LE(std::llabs(dt - 16000), 16) << "read " << i << ": " << dt << " cycles";
    }
  }
  EXPECT_EQ(tr[20].input, 9);
  EXPECT_EQ(tr[20].millivolts, 2222u);
  EXPECT_EQ(tr[20].code, simavr_adc_code(2222, 5000));
  EXPECT_TRUE(board.drain_adc_trace().empty());  // drained
  board.set_adc_trace(false);
  t.write({0xF1});
  ASSERT_EQ(t.read_bytes(3, 2000ms).size(), 3u);
  EXPECT_TRUE(board.drain_adc_trace().empty());  // off: nothing recorded
  EXPECT_EQ(board.adc_trace_dropped(), 0u);
}

TEST_F(VBoardTest, ScheduleArmedOnTimer1StartCountsCyclesFromThatWrite) {
  // uart_echo starts Timer1 (TCCR1B = WGM12 | CS11) first thing after reset: the same 10.5 ms
  // split as the absolute schedule, now counted from that write.
  VBoard board(echo_config());
  board.schedule_at_trigger(kTimer1StartTrigger, {AdcEvent{0, 0, 1000}, AdcEvent{168000, 0, 3000}},
                            {PinEvent{0, 2, true}});
  board.set_adc_trace(true);
  board.start();
  PtyTransport t(board.pty_path());
  ASSERT_EQ(as_text(t.read_bytes(5, 3000ms)), "ECHO\n");
  ASSERT_TRUE(board.trigger_cycle().has_value());
  EXPECT_LT(*board.trigger_cycle(), 5000u);  // right after the C start-up code
  const std::vector<AdcRead> tr = board.drain_adc_trace();
  ASSERT_EQ(tr.size(), 20u);
  for (size_t i = 0; i < 20; ++i) EXPECT_EQ(tr[i].code, i < 10 ? 204 : 613) << "boot sample " << i;
  EXPECT_TRUE(board.pin_level(2));
  EXPECT_THROW(board.schedule_at_trigger(ScheduleTrigger{0x81, 0}, {}, {}), VBoardError);
  EXPECT_THROW(board.schedule_at_trigger(ScheduleTrigger{0x10, 1}, {}, {}), VBoardError);
}

TEST_F(VBoardTest, MegaPinsMapToTheAtmega2560PortsOfTheBoardSchematic) {
  auto is = [](uint8_t pin, char port, uint8_t bit) {
    const MegaPin m = mega_pin(pin);
    return m.port == port && m.bit == bit;
  };
  EXPECT_TRUE(is(0, 'E', 0));  // RX0
  EXPECT_TRUE(is(1, 'E', 1));  // TX0
  EXPECT_TRUE(is(2, 'E', 4));  // lock detect, carrier 0 (default)
  EXPECT_TRUE(is(3, 'E', 5));  // lock detect, carrier 1 (default)
  EXPECT_TRUE(is(4, 'G', 5));
  EXPECT_TRUE(is(13, 'B', 7));  // the LED
  EXPECT_TRUE(is(14, 'J', 1));
  EXPECT_TRUE(is(21, 'D', 0));
  EXPECT_TRUE(is(22, 'A', 0));
  EXPECT_TRUE(is(37, 'C', 0));
  EXPECT_TRUE(is(49, 'L', 0));
  EXPECT_TRUE(is(53, 'B', 0));
  EXPECT_TRUE(is(54, 'F', 0));  // A0
  EXPECT_TRUE(is(62, 'K', 0));  // A8
  EXPECT_TRUE(is(69, 'K', 7));  // A15
  EXPECT_THROW(mega_pin(70), VBoardError);
}

TEST_F(VBoardTest, DigitalInputsFollowSetPinAndTheCycleSchedule) {
  // Real time: the "not yet" check below must not race a board that sleeps (free-running, the
  // sleeping uart_echo runs ~140 times faster than the wall clock).
  VBoardConfig c = echo_config();
  c.realtime = true;
  VBoard board(c);
  board.start();
  PtyTransport t(board.pty_path());
  ASSERT_EQ(as_text(t.read_bytes(5, 3000ms)), "ECHO\n");
  auto settle = [&] {  // two 1 ms chunk boundaries: the change applied, then snapshot
    const uint64_t c0 = board.cycles();
    ASSERT_TRUE(board.wait_for_cycle(c0 + 40000, 5000ms));
  };
  board.set_pin(2, true);
  board.set_pin(69, true);
  settle();
  EXPECT_TRUE(board.pin_level(2));
  EXPECT_FALSE(board.pin_level(3));
  EXPECT_TRUE(board.pin_level(69));
  const uint64_t now = board.cycles();
  board.schedule_pins({PinEvent{now + 1600000, 3, true}, PinEvent{now + 1600000, 2, false}});
  ASSERT_TRUE(board.wait_for_cycle(now + 400000, 5000ms));
  EXPECT_TRUE(board.pin_level(2));  // not yet (75 ms of margin)
  EXPECT_FALSE(board.pin_level(3));
  ASSERT_TRUE(board.wait_for_cycle(now + 1640000, 5000ms));
  EXPECT_FALSE(board.pin_level(2));
  EXPECT_TRUE(board.pin_level(3));
  EXPECT_THROW(board.set_pin(0, true), VBoardError);  // UART0
  EXPECT_THROW(board.set_pin(1, true), VBoardError);
  EXPECT_THROW(board.set_pin(70, true), VBoardError);
  EXPECT_THROW(board.schedule_pins({PinEvent{0, 1, true}}), VBoardError);
}

}  // namespace
}  // namespace hc::hil
