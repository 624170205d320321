// Firmware identity, reported in the HELLO/STATUS message (docs/protocol.md). The build id is
// passed by firmware/CMakeLists.txt (git short hash of the source tree, "-dirty" if it had
// uncommitted changes; HC_FW_BUILD_ID on the CMake command line overrides it).
#ifndef HC_FIRMWARE_VERSION_HPP
#define HC_FIRMWARE_VERSION_HPP

#include <stdint.h>

#ifndef HC_FW_BUILD_ID
#define HC_FW_BUILD_ID "unknown"
#endif

namespace hc {
namespace fw {

static const uint8_t kFirmwareVersionMajor = 1;
static const uint8_t kFirmwareVersionMinor = 0;
static const uint8_t kFirmwareVersionPatch = 0;
// At most 15 characters (the HELLO message's field).
static const char kFirmwareBuildId[] = HC_FW_BUILD_ID;

}  // namespace fw
}  // namespace hc

#endif  // HC_FIRMWARE_VERSION_HPP
