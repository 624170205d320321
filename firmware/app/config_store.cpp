#include "firmware/app/config_store.hpp"

namespace hc {
namespace fw {

const uint8_t ConfigStore::kNoSlot;

namespace {
// Worse problems win when both slots are bad: the report names the most telling one.
uint8_t severity(uint8_t status) {
  switch (status) {
    case proto::kEepromBadConfig:
      return 4;
    case proto::kEepromBadVersion:
      return 3;
    case proto::kEepromBadCrc:
      return 2;
    default:
      return 1;
  }
}
}  // namespace

uint8_t ConfigStore::read_slot(uint8_t slot, uint8_t* seq, proto::DeviceConfig* c) {
  const uint16_t base = static_cast<uint16_t>(slot * kSlotStride);
  uint8_t img[kImageSize];
  bool blank = true;
  for (uint16_t i = 0; i < kImageSize; ++i) {
    img[i] = rd_(static_cast<uint16_t>(base + i));
    if (img[i] != 0xFFu) blank = false;
  }
  if (blank) return proto::kEepromBlank;
  const uint16_t n = static_cast<uint16_t>(kImageSize - 2u);
  if (proto::crc16(img, n) != proto::get_u16(img + n)) return proto::kEepromBadCrc;
  if (img[0] != 'H' || img[1] != 'C' || img[2] != kConfigFormatVersion ||
      img[4] != proto::kDeviceConfigLen) {
    return proto::kEepromBadVersion;
  }
  proto::DeviceConfig tmp;
  proto::read_device_config(img + kImageHeader, &tmp);
  uint8_t bad = 0;
  if (proto::check_device_config(tmp, &bad) != kCheckOk) return proto::kEepromBadConfig;
  *seq = img[3];
  *c = tmp;
  return proto::kEepromOk;
}

uint8_t ConfigStore::load(proto::DeviceConfig* c) {
  uint8_t seq[2] = {0, 0};
  uint8_t st[2];
  proto::DeviceConfig cfg;
  st[1] = read_slot(1, &seq[1], &cfg);
  st[0] = read_slot(0, &seq[0], c);  // slot 0's config, if valid, lands in *c directly
  uint8_t pick = kNoSlot;
  if (st[0] == proto::kEepromOk && st[1] == proto::kEepromOk) {
    const uint8_t d = static_cast<uint8_t>(seq[1] - seq[0]);
    pick = (d != 0 && d < 128u) ? 1 : 0;
  } else if (st[0] == proto::kEepromOk) {
    pick = 0;
  } else if (st[1] == proto::kEepromOk) {
    pick = 1;
  }
  if (pick == kNoSlot) {
    slot_ = kNoSlot;
    seq_ = 0;
    *c = proto::default_device_config();
    return severity(st[0]) >= severity(st[1]) ? st[0] : st[1];
  }
  if (pick == 1) *c = cfg;
  slot_ = pick;
  seq_ = seq[pick];
  return proto::kEepromOk;
}

bool ConfigStore::save(const proto::DeviceConfig& c) {
  const uint8_t slot = slot_ == 0 ? 1 : 0;
  const uint8_t seq = static_cast<uint8_t>(seq_ + 1u);
  uint8_t img[kImageSize];
  img[0] = 'H';
  img[1] = 'C';
  img[2] = kConfigFormatVersion;
  img[3] = seq;
  img[4] = proto::kDeviceConfigLen;
  proto::put_device_config(c, img + kImageHeader);
  const uint16_t n = static_cast<uint16_t>(kImageSize - 2u);
  const uint16_t crc = proto::crc16(img, n);
  img[n] = static_cast<uint8_t>(crc & 0xFFu);
  img[n + 1u] = static_cast<uint8_t>(crc >> 8);
  const uint16_t base = static_cast<uint16_t>(slot * kSlotStride);
  // Spoil the old CRC first: a reset during the body then leaves a slot that fails its CRC
  // (barring a 2^-16 coincidence), never a half-new image that passes.
  wr_(static_cast<uint16_t>(base + n),
      static_cast<uint8_t>(rd_(static_cast<uint16_t>(base + n)) ^ 0xFFu));
  for (uint16_t i = 0; i < n; ++i) wr_(static_cast<uint16_t>(base + i), img[i]);
  wr_(static_cast<uint16_t>(base + n), img[n]);
  wr_(static_cast<uint16_t>(base + n + 1u), img[n + 1u]);
  for (uint16_t i = 0; i < kImageSize; ++i) {
    if (rd_(static_cast<uint16_t>(base + i)) != img[i]) return false;
  }
  slot_ = slot;
  seq_ = seq;
  return true;
}

}  // namespace fw
}  // namespace hc
