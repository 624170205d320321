// The EEPROM configuration store (firmware/app/config_store.hpp): two slots with version,
// sequence number and CRC. A blank or corrupt EEPROM gives the defaults and says why; a save
// interrupted at any byte keeps the previous image; the newest valid image wins.
#include "firmware/app/config_store.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

namespace {

namespace fw = hc::fw;
namespace p = hc::proto;

// A 4 KiB EEPROM; writes stop (as at a reset) once g_write_budget reaches 0.
std::vector<uint8_t> g_eeprom(4096, 0xFF);
long g_write_budget = -1;  // < 0: unlimited
uint8_t rd(uint16_t a) {
  return g_eeprom.at(a);
}
void wr(uint16_t a, uint8_t v) {
  if (g_write_budget == 0) return;
  if (g_write_budget > 0) --g_write_budget;
  g_eeprom.at(a) = v;
}

p::DeviceConfig sample_config(int32_t z_um) {
  p::DeviceConfig c = p::default_device_config();
  c.pipeline.z_um = z_um;
  c.pipeline.cal[1].psi.a3 = -123456;
  c.pipeline.cal[0].phi.b = 7654321;
  c.pipeline.min_sum = 321;
  c.pipeline.sat_code = 1000;
  c.pipeline.expected_count = 9;
  c.boot_mode = p::kModeLive;
  c.adc_input[4] = 13;
  c.lock_pin[1] = p::kLockPinNone;
  c.lock_active_high = 0x01;
  c.heading_source = p::kHeadingFromHost;
  c.heading_fixed_turns = 0xDEADBEEFu;
  return c;
}

void expect_same(const p::DeviceConfig& a, const p::DeviceConfig& b) {
  uint8_t ea[p::kDeviceConfigLen];
  uint8_t eb[p::kDeviceConfigLen];
  p::put_device_config(a, ea);
  p::put_device_config(b, eb);
  EXPECT_EQ(std::vector<uint8_t>(ea, ea + sizeof ea), std::vector<uint8_t>(eb, eb + sizeof eb));
}

class ConfigStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::fill(g_eeprom.begin(), g_eeprom.end(), uint8_t{0xFF});
    g_write_budget = -1;
  }
};

TEST_F(ConfigStoreTest, PayloadIsTheProtocolsDeviceConfigLayout) {
  const p::DeviceConfig c = sample_config(2000000);
  uint8_t bytes[p::kDeviceConfigLen];
  p::put_device_config(c, bytes);
  p::DeviceConfig back;
  p::read_device_config(bytes, &back);
  expect_same(c, back);
  EXPECT_EQ(back.pipeline.cal[1].psi.a3, -123456);
  EXPECT_EQ(back.heading_fixed_turns, 0xDEADBEEFu);
}

TEST_F(ConfigStoreTest, BlankEepromGivesDefaultsAndSaysBlank) {
  fw::ConfigStore s(rd, wr);
  p::DeviceConfig c = sample_config(1);
  EXPECT_EQ(s.load(&c), p::kEepromBlank);
  expect_same(c, p::default_device_config());
  EXPECT_EQ(s.slot(), fw::ConfigStore::kNoSlot);
}

TEST_F(ConfigStoreTest, SavedImageLoadsBackAfterRestart) {
  const p::DeviceConfig c = sample_config(2500000);
  {
    fw::ConfigStore s(rd, wr);
    p::DeviceConfig tmp;
    s.load(&tmp);
    ASSERT_TRUE(s.save(c));
  }
  fw::ConfigStore s2(rd, wr);
  p::DeviceConfig got;
  EXPECT_EQ(s2.load(&got), p::kEepromOk);
  expect_same(got, c);
}

TEST_F(ConfigStoreTest, SavesAlternateSlotsAndTheNewestWinsAcrossSequenceWrap) {
  fw::ConfigStore s(rd, wr);
  p::DeviceConfig tmp;
  s.load(&tmp);
  for (int i = 0; i < 300; ++i) {  // the uint8 sequence number wraps
    ASSERT_TRUE(s.save(sample_config(1000000 + i)));
    EXPECT_EQ(s.slot(), i % 2) << i;  // slot 0 first, then alternating
    fw::ConfigStore fresh(rd, wr);
    p::DeviceConfig got;
    ASSERT_EQ(fresh.load(&got), p::kEepromOk) << i;
    EXPECT_EQ(got.pipeline.z_um, 1000000 + i) << i;
  }
}

TEST_F(ConfigStoreTest, ResetAtAnyByteOfASaveKeepsThePreviousImage) {
  const p::DeviceConfig old_cfg = sample_config(1111111);
  const p::DeviceConfig new_cfg = sample_config(2222222);
  for (long budget = 0; budget <= static_cast<long>(fw::kImageSize) + 1; ++budget) {
    std::fill(g_eeprom.begin(), g_eeprom.end(), uint8_t{0xFF});
    g_write_budget = -1;
    fw::ConfigStore s(rd, wr);
    p::DeviceConfig tmp;
    s.load(&tmp);
    ASSERT_TRUE(s.save(old_cfg));
    g_write_budget = budget;  // the reset comes after `budget` byte writes
    s.save(new_cfg);
    g_write_budget = -1;
    fw::ConfigStore after(rd, wr);
    p::DeviceConfig got;
    ASSERT_EQ(after.load(&got), p::kEepromOk) << "budget " << budget;
    // Complete writes (spoil + body + 2 CRC bytes) give the new image, anything less the old one.
    const int32_t want = budget >= static_cast<long>(fw::kImageSize) + 1 ? 2222222 : 1111111;
    EXPECT_EQ(got.pipeline.z_um, want) << "budget " << budget;
  }
}

TEST_F(ConfigStoreTest, CorruptOnlyImageFallsBackToDefaultsAndSaysBadCrc) {
  fw::ConfigStore s(rd, wr);
  p::DeviceConfig tmp;
  s.load(&tmp);
  ASSERT_TRUE(s.save(sample_config(3000000)));
  const uint16_t at = static_cast<uint16_t>(s.slot() * fw::kSlotStride + 40);
  g_eeprom[at] ^= 0x10;
  fw::ConfigStore s2(rd, wr);
  p::DeviceConfig got;
  EXPECT_EQ(s2.load(&got), p::kEepromBadCrc);
  expect_same(got, p::default_device_config());
}

TEST_F(ConfigStoreTest, CorruptNewerImageFallsBackToTheOlderOne) {
  fw::ConfigStore s(rd, wr);
  p::DeviceConfig tmp;
  s.load(&tmp);
  ASSERT_TRUE(s.save(sample_config(1000001)));
  ASSERT_TRUE(s.save(sample_config(1000002)));
  g_eeprom[static_cast<size_t>(s.slot() * fw::kSlotStride + 7)] ^= 0xFF;
  fw::ConfigStore s2(rd, wr);
  p::DeviceConfig got;
  EXPECT_EQ(s2.load(&got), p::kEepromOk);
  EXPECT_EQ(got.pipeline.z_um, 1000001);
}

// Writes an image with a correct CRC but the given header byte / payload patch.
void write_image(uint16_t base, uint8_t version, const p::DeviceConfig& c) {
  uint8_t img[fw::kImageSize];
  img[0] = 'H';
  img[1] = 'C';
  img[2] = version;
  img[3] = 1;
  img[4] = p::kDeviceConfigLen;
  p::put_device_config(c, img + fw::kImageHeader);
  const uint16_t n = static_cast<uint16_t>(fw::kImageSize - 2);
  const uint16_t crc = p::crc16(img, n);
  img[n] = static_cast<uint8_t>(crc & 0xFF);
  img[n + 1] = static_cast<uint8_t>(crc >> 8);
  for (uint16_t i = 0; i < fw::kImageSize; ++i) g_eeprom[base + i] = img[i];
}

TEST_F(ConfigStoreTest, ImageOfAnotherVersionGivesDefaultsAndSaysBadVersion) {
  write_image(0, fw::kConfigFormatVersion + 1, sample_config(1500000));
  fw::ConfigStore s(rd, wr);
  p::DeviceConfig got;
  EXPECT_EQ(s.load(&got), p::kEepromBadVersion);
  expect_same(got, p::default_device_config());
}

TEST_F(ConfigStoreTest, ImageWithGoodCrcButInvalidConfigGivesDefaultsAndSaysBadConfig) {
  p::DeviceConfig bad = sample_config(1500000);
  bad.pipeline.z_um = 0;  // fw::check_config: kCheckBadHeight
  write_image(fw::kSlotStride, fw::kConfigFormatVersion, bad);
  fw::ConfigStore s(rd, wr);
  p::DeviceConfig got;
  EXPECT_EQ(s.load(&got), p::kEepromBadConfig);
  expect_same(got, p::default_device_config());
}

}  // namespace
