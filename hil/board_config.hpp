// The board's stored configuration (docs/board.md): what `hypercube board` reads, writes and
// checks, over one BoardLink (a real Mega, a pty, or the in-process virtual board).
//
// * The configuration in effect after a reset is the one the firmware's two-slot EEPROM store
//   loaded (firmware/app/config_store.hpp) when the HELLO_RESP's EEPROM status is "loaded";
//   otherwise the defaults run and nothing valid is stored. A serial port's open resets a Mega
//   (DTR), and an in-process virtual board boots from its EEPROM file, so a fresh BoardSession's
//   GET_CONFIG is the stored configuration; a pty of `hypercube vboard` is not reset by opening
//   it (reboot() says so).
// * store(): SET_CONFIG parts + COMMIT_CONFIG, SAVE_CONFIG (the board writes the slot not in use
//   and verifies it), then a reset and GET_CONFIG, compared field by field with what was meant.
// * A calibration file (docs/calibration.md) maps to the image's Eq. 1 coefficients of each
//   carrier it has and its z_um; everything else (thresholds, channel map, lock pins, heading,
//   boot mode) keeps the board's values.
#ifndef HC_HIL_BOARD_CONFIG_HPP
#define HC_HIL_BOARD_CONFIG_HPP

#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "firmware/core/protocol.hpp"
#include "hil/board_link.hpp"
#include "hil/session.hpp"
#include "sim/calibrate.hpp"

namespace hc::hil {

class BoardConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Every field of the configuration image in image order (docs/protocol.md "Device configuration
// image"), named as "carrier 0 phi a2", "z_um", "lock_pin[1]", with its value as text.
std::vector<std::pair<std::string, std::string>> config_fields(const proto::DeviceConfig& c);

struct ConfigDifference {
  std::string field, want, got;
};
// The fields whose values differ (empty: the two images are the same byte for byte).
std::vector<ConfigDifference> compare_configs(const proto::DeviceConfig& want,
                                              const proto::DeviceConfig& got);

// CRC-16 of the configuration's 104-byte image (the CRC CONFIG_RESULT reports).
uint16_t config_crc(const proto::DeviceConfig& c);

// `base` with the file's coefficients for each of its carriers and its z_um. Throws
// BoardConfigError when the firmware's check would refuse the result (naming the check).
proto::DeviceConfig with_calibration(const proto::DeviceConfig& base,
                                     const sim::CalibrationFile& cal);
// The calibration file of a configuration: both carriers' Q7.24 coefficients (the doubles are
// their exact values, q24 / 2^24) and z_um, no fit statistics; `source` describes the board.
sim::CalibrationFile calibration_of(const proto::DeviceConfig& c, const nlohmann::json& source);

// A board opened for configuration work: its link, a session and the handshake's answer.
class BoardSession {
 public:
  explicit BoardSession(const BoardLinkOptions& o);
  ~BoardSession();
  Session& session() { return *session_; }
  const BoardInfo& info() const { return info_; }
  BoardLink& link() { return link_; }
  const std::string& name() const { return link_.name; }

  // Resets the board and handshakes again: the virtual board's reset, or a serial port closed
  // and opened again (a Mega resets on DTR). False (nothing done) for a pty path, which has no
  // way to reset the board behind it.
  bool reboot();

 private:
  void connect();
  BoardLinkOptions opts_;
  BoardLink link_;
  std::unique_ptr<Session> session_;
  BoardInfo info_;
};

// What `board status` shows.
struct BoardReport {
  BoardInfo info;
  proto::ConfigMsg config{};  // in effect
  uint16_t crc = 0;           // of config.config's image
  proto::StatusMsg status{};
  LinkCounters link;
};
BoardReport read_board(BoardSession& b);
nlohmann::json report_json(const BoardReport& r);

struct StoreResult {
  bool rebooted = false;  // the read-back came after a reset (false: pty, no reset)
  BoardInfo after;        // the handshake after the reset
  proto::DeviceConfig read_back{};
  uint16_t crc = 0;                           // of the read-back image
  std::vector<ConfigDifference> differences;  // want vs read back (empty: stored as meant)
  bool ok() const {
    return differences.empty() && (!rebooted || after.hello.eeprom_status == proto::kEepromOk);
  }
};
// Puts the board in idle, applies `c` (throws SessionError Refused if the board's check refuses
// it), saves it, resets the board where it can and reads the configuration back.
StoreResult store_config(BoardSession& b, const proto::DeviceConfig& c);

}  // namespace hc::hil

#endif  // HC_HIL_BOARD_CONFIG_HPP
