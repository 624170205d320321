// The board's stored configuration on the virtual board running the project firmware
// (hil/board_config.hpp, docs/board.md): push and pull, persistence in the EEPROM file across
// virtual-board restarts, and a reset in the middle of the EEPROM write.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include "hil/analog.hpp"
#include "hil/board_config.hpp"
#include "hil/open_transport.hpp"
#include "hil/stimulus.hpp"
#include "sim/vector_set.hpp"

namespace hc::hil {
namespace {

namespace fs = std::filesystem;

fs::path fresh_dir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("hc_board_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

BoardLinkOptions vboard(const fs::path& eeprom) {
  VBoard::set_simavr_log_level(0);
  BoardLinkOptions o;
  o.vboard_elf = HC_FIRMWARE_ELF;
  o.eeprom_file = eeprom.string();
  return o;
}

// A configuration unlike the defaults in every Eq. 1 coefficient, Z and a threshold.
proto::DeviceConfig config_a() {
  proto::DeviceConfig c = proto::default_device_config();
  for (int k = 0; k < fw::kCarriers; ++k) {
    c.pipeline.cal[k].phi = {1000 + k, (1 << 24) + 12345, -777, 4242, -99999};
    c.pipeline.cal[k].psi = {-3000, 5555, 31, (1 << 24) - 54321, 88888 + k};
  }
  c.pipeline.z_um = 1234567;
  c.pipeline.min_sum = 150;
  return c;
}

proto::DeviceConfig config_b() {
  proto::DeviceConfig c = config_a();
  c.pipeline.cal[1].psi.b = -424242;
  c.pipeline.z_um = 2000000;
  c.boot_mode = proto::kModeLive;
  return c;
}

void expect_same(const proto::DeviceConfig& want, const proto::DeviceConfig& got) {
  for (const auto& d : compare_configs(want, got))
    ADD_FAILURE() << d.field << ": want " << d.want << ", got " << d.got;
  EXPECT_EQ(config_crc(want), config_crc(got));
}

TEST(BoardConfigTest, PulledCalibrationFileReadsBackToTheSameImage) {
  const proto::DeviceConfig a = config_a();
  const nlohmann::json j = sim::calibration_to_json(calibration_of(a, {{"input", "board"}}));
  const sim::CalibrationFile f = sim::calibration_from_json(j, "pulled");
  ASSERT_EQ(f.carriers.size(), 2u);
  // Onto the defaults: the coefficients and Z come back, the other fields are the base's.
  proto::DeviceConfig want = proto::default_device_config();
  want.pipeline.cal[0] = a.pipeline.cal[0];
  want.pipeline.cal[1] = a.pipeline.cal[1];
  want.pipeline.z_um = a.pipeline.z_um;
  expect_same(want, with_calibration(proto::default_device_config(), f));
}

TEST(BoardConfigTest, PushedConfigurationIsReadBackAfterAResetAndAVirtualBoardRestart) {
  const fs::path dir = fresh_dir("persist");
  const fs::path ee = dir / "eeprom.bin";
  {
    BoardSession b(vboard(ee));
    EXPECT_EQ(b.info().hello.eeprom_status, proto::kEepromBlank);
    const StoreResult r = store_config(b, config_a());
    EXPECT_TRUE(r.rebooted);
    EXPECT_EQ(r.after.hello.eeprom_status, proto::kEepromOk);
    EXPECT_TRUE(r.differences.empty());
    EXPECT_TRUE(r.ok());
  }
  ASSERT_EQ(fs::file_size(ee), 4096u);
  BoardSession again(vboard(ee));  // a new virtual board on the same EEPROM file: power cycle
  EXPECT_EQ(again.info().hello.eeprom_status, proto::kEepromOk);
  expect_same(config_a(), again.session().get_config().config);
  fs::remove_all(dir);
}

TEST(BoardConfigTest, ResetInTheMiddleOfTheSaveLeavesTheOldConfigurationInForce) {
  const fs::path dir = fresh_dir("midsave");
  const fs::path ee = dir / "eeprom.bin";
  {
    BoardSession b(vboard(ee));
    ASSERT_TRUE(store_config(b, config_a()).ok());
    VBoard& vb = *b.link().vboard;
    Session& s = b.session();
    s.set_config(config_b());  // in effect, not yet saved
    const std::vector<uint8_t> before = vb.eeprom();
    const uint64_t w0 = vb.eeprom_writes();
    // The power cut: 40 byte writes into the save of the image's 111 bytes.
    const uint64_t resets = vb.stats().resets;
    vb.reset_at_eeprom_write(w0 + 40);
    s.set_reply_policy(std::chrono::milliseconds(300), 0);  // no resend after the reset
    EXPECT_THROW(s.save_config(), SessionError);
    EXPECT_EQ(vb.stats().resets, resets + 1);
    EXPECT_EQ(vb.eeprom_writes() - w0, 40u);
    EXPECT_NE(vb.eeprom(), before) << "nothing was written before the reset";
    ASSERT_TRUE(b.reboot());
    EXPECT_EQ(b.info().hello.eeprom_status, proto::kEepromOk);
    expect_same(config_a(), b.session().get_config().config);
  }
  {
    BoardSession b(vboard(ee));  // and after a power cycle from the file
    EXPECT_EQ(b.info().hello.eeprom_status, proto::kEepromOk);
    expect_same(config_a(), b.session().get_config().config);
    // A whole save then replaces it.
    ASSERT_TRUE(store_config(b, config_b()).ok());
  }
  BoardSession b(vboard(ee));
  expect_same(config_b(), b.session().get_config().config);
  EXPECT_EQ(b.info().hello.mode, proto::kModeLive);  // boot mode live: frames without a host
  fs::remove_all(dir);
}

TEST(BoardConfigTest, EepromFileOfAnotherSizeIsRefusedNamingIt) {
  const fs::path dir = fresh_dir("badfile");
  const fs::path ee = dir / "eeprom.bin";
  std::ofstream(ee) << "not an eeprom";
  try {
    BoardSession b(vboard(ee));
    FAIL() << "a 13-byte EEPROM file was accepted";
  } catch (const VBoardError& e) {
    EXPECT_NE(std::string(e.what()).find(ee.string()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("4096"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

// After `board push`, the board alone produces what `gen --set firmware.calibration=CAL.json`
// predicts: the fixture (tests/hil/board_live_set.sh) fits CAL.json on vectors/sets/xy_table
// and generates 1 s of the xy_table scenario with it. The calibration is pushed with boot mode
// live; then a new virtual board starts from that EEPROM with the set's ADC codes on its pins
// (the analog mode's schedule with the golden codes, armed on the Timer1 start of its boot), and
// the host only listens: no byte is sent to the board. Every frame equals the set's.
TEST(BoardConfigTest, AfterPushTheBoardAloneProducesTheFramesGenPredictsForTheCalibration) {
  const std::string dir = HC_BOARD_LIVE_DIR;
  const sim::CalibrationFile cal = sim::load_calibration_file(dir + "/cal.json");
  const Stimulus st = load_stimulus(dir + "/set");
  const fs::path ee = fs::path(dir) / "live_eeprom.bin";
  fs::remove(ee);
  proto::DeviceConfig pushed{};
  {
    BoardSession b(vboard(ee));
    pushed = with_calibration(b.session().get_config().config, cal);  // as `board push` does
    pushed.boot_mode = proto::kModeLive;
    ASSERT_TRUE(store_config(b, pushed).ok());
  }
  const vec::VectorSet set(st.dir);
  AnalogOptions ao;
  ao.source = AnalogSource::GoldenCode;
  const AnalogSchedule sched =
      analog_schedule(st.dir, pushed, st.setup, set.load("lockin"), set.load("adc"),
                      set.load("pll"), st.golden, set.manifest(), ao);
  ASSERT_TRUE(sched.heading_fixed);
  ASSERT_EQ(sched.heading_turns[0], pushed.heading_fixed_turns);

  VBoardConfig vc;
  vc.elf = HC_FIRMWARE_ELF;
  vc.eeprom_file = ee.string();
  VBoard board(vc);
  board.schedule_at_trigger(kTimer1StartTrigger, sched.adc, sched.pins);  // before power-up
  auto link = open_transport(board.pty_path());
  Session listen(*link, "virtual board " + board.pty_path());
  board.start();
  size_t n = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (n < sched.frames && std::chrono::steady_clock::now() < deadline) {
    const auto m = listen.receive(std::chrono::milliseconds(200));
    proto::FrameMsg f{};
    if (!m || m->type != proto::msg::kFrame ||
        !proto::parse_frame(m->payload.data(), static_cast<uint16_t>(m->payload.size()), &f))
      continue;
    ASSERT_EQ(f.frame_index, n);
    ASSERT_EQ(f.mode, proto::kModeLive);
    for (int k = 0; k < fw::kCarriers; ++k) {
      const proto::CarrierResult g = golden_carrier(st, n, k);
      const proto::CarrierResult& c = f.carrier[k];
      EXPECT_EQ(c.flags, g.flags) << "frame " << n << " carrier " << k;
      EXPECT_EQ(c.s_phi_q29, g.s_phi_q29) << "frame " << n << " carrier " << k;
      EXPECT_EQ(c.s_psi_q29, g.s_psi_q29) << "frame " << n << " carrier " << k;
      EXPECT_EQ(c.x_um, g.x_um) << "frame " << n << " carrier " << k;
      EXPECT_EQ(c.y_um, g.y_um) << "frame " << n << " carrier " << k;
    }
    ++n;
  }
  board.stop();
  EXPECT_EQ(n, sched.frames);
  EXPECT_EQ(board.stats().bytes_to_board, 0u) << "the host sent something";
  EXPECT_NE(pushed.pipeline.cal[0].phi.a2, proto::default_device_config().pipeline.cal[0].phi.a2);
}

}  // namespace
}  // namespace hc::hil
