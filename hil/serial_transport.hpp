// SerialTransport: a Transport over a real serial port (an Arduino Mega's USB serial) through
// libserialport, and the list of the machine's serial ports.
//
// Opening sets the line explicitly, whatever the port was left at: the requested baud rate,
// 8 data bits, no parity, 1 stop bit (8N1), no flow control (neither RTS/CTS, DTR/DSR nor
// XON/XOFF). An Arduino Mega resets when DTR is asserted (its USB chip pulls RESET through a
// capacitor), and Linux asserts DTR on every open. With `Reset::Pulse` (the default) the
// transport makes that reset deliberate: DTR off for 50 ms, then on (the falling edge on RESET),
// then waits `boot_wait` for the bootloader to time out and the firmware to start, and flushes
// whatever the bootloader sent. `Reset::None` leaves DTR as the open left it (a Mega still
// resets once, from the open itself; boards without auto-reset do not).
#ifndef HC_HIL_SERIAL_TRANSPORT_HPP
#define HC_HIL_SERIAL_TRANSPORT_HPP

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "hil/transport.hpp"

struct sp_port;

namespace hc::hil {

struct SerialOptions {
  uint32_t baud = 115200;
  enum class Reset { Pulse, None } reset = Reset::Pulse;
  // After the reset: the Mega's stk500v2 bootloader waits for a programmer before it starts the
  // firmware; 2 s covers it with margin.
  std::chrono::milliseconds boot_wait{2000};
};

class SerialTransport final : public Transport {
 public:
  // Throws TransportError naming the port and libserialport's reason (missing port, permission
  // denied: "add yourself to the dialout group", a pty: "use the pty transport").
  SerialTransport(const std::string& name, const SerialOptions& options = {});
  ~SerialTransport() override;
  SerialTransport(const SerialTransport&) = delete;
  SerialTransport& operator=(const SerialTransport&) = delete;

  void write(const uint8_t* data, size_t n) override;
  size_t read(uint8_t* buf, size_t max, std::chrono::milliseconds timeout) override;
  void flush() override;
  void drain() override;
  void close() override;
  bool is_open() const override { return port_ != nullptr; }
  std::string description() const override;

  // Pulses DTR (off 50 ms, on), waits `boot_wait`, flushes: a board reset on demand.
  void reset_board(std::chrono::milliseconds boot_wait);

  using Transport::write;

 private:
  sp_port* port_ = nullptr;
  std::string name_;
  SerialOptions options_;
};

struct PortInfo {
  std::string name;         // /dev/ttyACM0
  std::string description;  // libserialport's one-line description
  std::string transport;    // "usb", "native", "bluetooth"
  std::optional<uint16_t> usb_vid, usb_pid;
  std::string manufacturer, product, serial_number;
  // A board this project knows by its USB ID (Arduino Mega 2560 and common clones' USB chips).
  std::string known_board;
};

// Every serial port libserialport sees (pseudo-terminals are not among them). Throws
// TransportError if the enumeration itself fails.
std::vector<PortInfo> list_serial_ports();

// The name of a known board for a USB VID:PID ("" if unknown).
std::string known_board_for(uint16_t vid, uint16_t pid);

}  // namespace hc::hil

#endif  // HC_HIL_SERIAL_TRANSPORT_HPP
