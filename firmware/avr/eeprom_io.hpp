// EEPROM byte access for fw::ConfigStore (firmware/app/config_store.hpp) through avr-libc's
// <avr/eeprom.h>. Writes use eeprom_update_byte (only changed bytes are written: 3.4 ms each,
// datasheet §8.6, endurance 100 000 cycles per cell), and the watchdog is kicked between bytes,
// since a whole image takes up to ~0.7 s.
#ifndef HC_FIRMWARE_AVR_EEPROM_IO_HPP
#define HC_FIRMWARE_AVR_EEPROM_IO_HPP

#include <stdint.h>

namespace hc {
namespace fw {
namespace hw {

uint8_t eeprom_read(uint16_t addr);
void eeprom_write(uint16_t addr, uint8_t value);

}  // namespace hw
}  // namespace fw
}  // namespace hc

#endif  // HC_FIRMWARE_AVR_EEPROM_IO_HPP
