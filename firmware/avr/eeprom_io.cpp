#include "firmware/avr/eeprom_io.hpp"

#include <avr/eeprom.h>
#include <avr/wdt.h>

namespace hc {
namespace fw {
namespace hw {

uint8_t eeprom_read(uint16_t addr) {
  return eeprom_read_byte(reinterpret_cast<const uint8_t*>(addr));
}

void eeprom_write(uint16_t addr, uint8_t value) {
  wdt_reset();
  eeprom_update_byte(reinterpret_cast<uint8_t*>(addr), value);
}

}  // namespace hw
}  // namespace fw
}  // namespace hc
