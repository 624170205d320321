// The EEPROM store of the board's configuration (proto::DeviceConfig: calibration, height,
// thresholds, channel map, lock-detect pins, boot mode, heading source). Two image slots, each
// with a format version, a sequence number and a CRC, so that a reset in the middle of a write
// leaves the previous valid image in the other slot. Pure C++ (gnu++11, no C++ library): the
// EEPROM is reached through two function pointers (firmware/avr/eeprom_io.hpp on the board, an
// array in the host tests).
//
// Image layout (at EEPROM offset 0 for slot 0, kSlotStride for slot 1; integers little-endian):
//   0    'H' 'C'          magic
//   2    format version   kConfigFormatVersion
//   3    sequence         uint8, +1 per save (mod 256)
//   4    payload length   proto::kDeviceConfigLen (104)
//   5    payload          the DeviceConfig image (proto::put_device_config, docs/protocol.md)
//   109  CRC-16           CRC-16/CCITT-FALSE (firmware/core/crc16.hpp) of bytes 0 .. 108
// save() writes the slot that does not hold the current image: first it spoils that slot's CRC,
// then writes the body, then the CRC, so an interrupted write is never taken for valid. load()
// takes the valid slot with the newer sequence number (serial-number arithmetic: (b - a) mod 256
// in 1..127 means b is newer). Valid = magic, version and length right, CRC matching, and
// proto::check_device_config() accepting the content. If neither slot is valid the defaults are
// used and the reason is reported (proto::kEeprom*, worst of the two slots: bad config, then bad
// version, then bad CRC, then blank).
#ifndef HC_FIRMWARE_APP_CONFIG_STORE_HPP
#define HC_FIRMWARE_APP_CONFIG_STORE_HPP

#include <stdint.h>

#include "firmware/core/protocol.hpp"

namespace hc {
namespace fw {

static const uint8_t kConfigFormatVersion = 1;
static const uint16_t kSlotStride = 128;
static const uint8_t kImageHeader = 5;
static const uint16_t kImageSize = kImageHeader + proto::kDeviceConfigLen + 2;  // 111

class ConfigStore {
 public:
  typedef uint8_t (*ReadFn)(uint16_t addr);
  typedef void (*WriteFn)(uint16_t addr, uint8_t value);

  ConfigStore(ReadFn rd, WriteFn wr) : rd_(rd), wr_(wr), slot_(kNoSlot), seq_(0) {}

  // The newest valid image into *c and proto::kEepromOk, or proto::default_device_config() into
  // *c and the reason (kEepromBlank, kEepromBadCrc, kEepromBadVersion, kEepromBadConfig).
  uint8_t load(proto::DeviceConfig* c);
  // Writes c into the other slot with the next sequence number and reads it back: true if the
  // image verifies (then it is the current one). The caller has checked c.
  bool save(const proto::DeviceConfig& c);
  // Slot of the current image (0, 1) or kNoSlot.
  uint8_t slot() const { return slot_; }
  static const uint8_t kNoSlot = 0xFF;

 private:
  // proto::kEepromOk (and *seq, *c set) or the slot's problem.
  uint8_t read_slot(uint8_t slot, uint8_t* seq, proto::DeviceConfig* c);

  ReadFn rd_;
  WriteFn wr_;
  uint8_t slot_;
  uint8_t seq_;
};

}  // namespace fw
}  // namespace hc

#endif  // HC_FIRMWARE_APP_CONFIG_STORE_HPP
