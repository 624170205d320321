#include "hil/serial_transport.hpp"

#include <libserialport.h>

#include <thread>

#include "hil/pty_transport.hpp"

namespace hc::hil {

namespace {

std::string sp_reason(sp_return r) {
  if (r == SP_ERR_FAIL) {
    char* m = sp_last_error_message();
    std::string s = m ? m : "unknown failure";
    sp_free_error_message(m);
    return s;
  }
  switch (r) {
    case SP_ERR_ARG:
      return "invalid argument";
    case SP_ERR_MEM:
      return "out of memory";
    case SP_ERR_SUPP:
      return "not supported by this port";
    default:
      return "error " + std::to_string(static_cast<int>(r));
  }
}

void check(sp_return r, const std::string& port, const std::string& what) {
  if (r < 0) throw TransportError("serial " + port + ": " + what + ": " + sp_reason(r));
}

}  // namespace

std::string known_board_for(uint16_t vid, uint16_t pid) {
  struct Known {
    uint16_t vid, pid;
    const char* name;
  };
  static const Known kKnown[] = {
      {0x2341, 0x0010, "Arduino Mega 2560"},
      {0x2341, 0x0042, "Arduino Mega 2560 R3"},
      {0x2A03, 0x0010, "Arduino Mega 2560 (arduino.org)"},
      {0x2A03, 0x0042, "Arduino Mega 2560 R3 (arduino.org)"},
      {0x1A86, 0x7523, "CH340 USB serial (Mega clones)"},
      {0x0403, 0x6001, "FTDI FT232R USB serial"},
      {0x10C4, 0xEA60, "CP210x USB serial"},
  };
  for (const auto& k : kKnown)
    if (k.vid == vid && k.pid == pid) return k.name;
  return "";
}

SerialTransport::SerialTransport(const std::string& name, const SerialOptions& options)
    : name_(name), options_(options) {
  if (is_pty_path(name))
    throw TransportError("serial " + name +
                         ": is a pseudo-terminal, which libserialport refuses; open it with the "
                         "pty transport (open_transport() chooses it automatically)");
  sp_return r = sp_get_port_by_name(name.c_str(), &port_);
  if (r < 0) {
    port_ = nullptr;
    throw TransportError("serial " + name + ": no such port (" + sp_reason(r) +
                         "); `hypercube ports` lists the ports this machine has");
  }
  r = sp_open(port_, SP_MODE_READ_WRITE);
  if (r < 0) {
    const std::string why = sp_reason(r);
    sp_free_port(port_);
    port_ = nullptr;
    std::string hint;
    if (why.find("ermission") != std::string::npos)
      hint =
          " (add yourself to the dialout group: sudo usermod -aG dialout $USER, then log in again)";
    throw TransportError("serial " + name + ": cannot open: " + why + hint);
  }
  try {
    check(sp_set_baudrate(port_, static_cast<int>(options.baud)), name, "set baud rate");
    check(sp_set_bits(port_, 8), name, "set 8 data bits");
    check(sp_set_parity(port_, SP_PARITY_NONE), name, "set no parity");
    check(sp_set_stopbits(port_, 1), name, "set 1 stop bit");
    check(sp_set_flowcontrol(port_, SP_FLOWCONTROL_NONE), name, "disable flow control");
    if (options.reset == SerialOptions::Reset::Pulse) reset_board(options.boot_wait);
  } catch (...) {
    close();
    throw;
  }
}

SerialTransport::~SerialTransport() {
  close();
}

void SerialTransport::reset_board(std::chrono::milliseconds boot_wait) {
  if (!port_) throw TransportClosed("serial " + name_ + ": reset on a closed transport");
  check(sp_set_dtr(port_, SP_DTR_OFF), name_, "DTR off");
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  check(sp_set_dtr(port_, SP_DTR_ON), name_, "DTR on (board reset)");
  std::this_thread::sleep_for(boot_wait);
  check(sp_flush(port_, SP_BUF_BOTH), name_, "flush after reset");
}

void SerialTransport::write(const uint8_t* data, size_t n) {
  if (!port_) throw TransportClosed("serial " + name_ + ": write on a closed transport");
  const sp_return r = sp_blocking_write(port_, data, n, 5000);
  if (r < 0) throw TransportClosed("serial " + name_ + ": write failed: " + sp_reason(r));
  if (static_cast<size_t>(r) != n)
    throw TransportError("serial " + name_ + ": write timed out after 5 s (" + std::to_string(r) +
                         " of " + std::to_string(n) + " bytes sent)");
}

size_t SerialTransport::read(uint8_t* buf, size_t max, std::chrono::milliseconds timeout) {
  if (!port_) throw TransportClosed("serial " + name_ + ": read on a closed transport");
  if (max == 0) return 0;
  // sp_blocking_read_next returns as soon as one byte or more arrived; a timeout of 0 would
  // mean "wait forever" to libserialport, so at least 1 ms.
  const auto ms = static_cast<unsigned>(std::max<int64_t>(1, timeout.count()));
  const sp_return r = sp_blocking_read_next(port_, buf, max, ms);
  // A USB serial adapter that was unplugged makes reads fail (EIO): that is a disconnect.
  if (r < 0) throw TransportClosed("serial " + name_ + ": read failed: " + sp_reason(r));
  return static_cast<size_t>(r);
}

void SerialTransport::flush() {
  if (!port_) throw TransportClosed("serial " + name_ + ": flush on a closed transport");
  check(sp_flush(port_, SP_BUF_BOTH), name_, "flush");
}

void SerialTransport::drain() {
  if (!port_) throw TransportClosed("serial " + name_ + ": drain on a closed transport");
  check(sp_drain(port_), name_, "drain");
}

void SerialTransport::close() {
  if (port_) {
    sp_close(port_);
    sp_free_port(port_);
    port_ = nullptr;
  }
}

std::string SerialTransport::description() const {
  return "serial " + name_ + " " + std::to_string(options_.baud) + " 8N1";
}

std::vector<PortInfo> list_serial_ports() {
  sp_port** list = nullptr;
  const sp_return r = sp_list_ports(&list);
  if (r < 0) throw TransportError("cannot list serial ports: " + sp_reason(r));
  std::vector<PortInfo> out;
  for (sp_port** p = list; p && *p; ++p) {
    PortInfo info;
    const char* s = sp_get_port_name(*p);
    info.name = s ? s : "";
    s = sp_get_port_description(*p);
    info.description = s ? s : "";
    switch (sp_get_port_transport(*p)) {
      case SP_TRANSPORT_USB: {
        info.transport = "usb";
        int vid = 0, pid = 0;
        if (sp_get_port_usb_vid_pid(*p, &vid, &pid) == SP_OK) {
          info.usb_vid = static_cast<uint16_t>(vid);
          info.usb_pid = static_cast<uint16_t>(pid);
          info.known_board = known_board_for(*info.usb_vid, *info.usb_pid);
        }
        s = sp_get_port_usb_manufacturer(*p);
        info.manufacturer = s ? s : "";
        s = sp_get_port_usb_product(*p);
        info.product = s ? s : "";
        s = sp_get_port_usb_serial(*p);
        info.serial_number = s ? s : "";
        break;
      }
      case SP_TRANSPORT_BLUETOOTH:
        info.transport = "bluetooth";
        break;
      default:
        info.transport = "native";
        break;
    }
    out.push_back(std::move(info));
  }
  sp_free_port_list(list);
  return out;
}

}  // namespace hc::hil
