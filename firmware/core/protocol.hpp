// The serial link between the host (HIL harness, hil/) and the Arduino Mega 2560 firmware
// (firmware/app, firmware/avr): message layouts, encoders, the streaming decoder and the
// parsers. One source for both sides: avr-g++ 5.4 (gnu++11, no C++ library, no exceptions, no
// heap, 16-bit int) and the host (C++20). docs/protocol.md documents every byte, so that a client
// in any language can be written from it; this comment is the contract in short.
//
// Wire format
// -----------
// * 8N1 UART, 500000 baud (16 MHz Mega: U2X0 = 1, UBRR0 = 3, exact). Full duplex.
// * Message (before framing): type (u8) | seq (u16) | payload (0..kMaxPayload bytes) |
//   crc (u16), all multi-byte fields little-endian. crc = CRC-16/CCITT-FALSE (crc16.hpp: poly
//   0x1021, init 0xFFFF, no reflection, no xorout; "123456789" -> 0x29B1) over type, seq and
//   payload; stored little-endian.
// * Frame on the wire: 0x00 | COBS(message) | 0x00 (cobs.hpp). The leading 0x00 makes garbage
//   received before a frame (line noise, a reset's boot bytes) a frame of its own, dropped
//   without costing the next one; a receiver ignores empty frames (0x00 0x00). Largest message
//   kMaxMessage = 135 bytes, so COBS adds exactly one byte: at most kMaxWireFrame = 138 bytes.
// * seq: each side numbers every message it sends, 0, 1, 2, ... modulo 2^16, independently of
//   the other side; the receiver counts the messages it missed (SeqGapCounter). The board's
//   first message after a reset has seq 0.
// * Types: host -> board 0x01..0x09, board -> host 0x81..0x87 (namespace msg). Every layout is
//   fixed except SAMPLES, whose length follows from its count field; its ADC codes are packed
//   10 bits each into a little-endian bit stream (code i = bits 10i..10i+9; 60 codes: 75 bytes). A
//   frame is dropped and counted (RxCounters) if it is truncated, too short for type + seq + crc,
//   oversized, has a bad CRC, an unknown type (for the receiving side) or the wrong payload length
//   for its type, each in its own counter; the decoder is in step again at the next 0x00.
//
// Behaviour the board implements (docs/protocol.md §6)
// ----------------------------------------------------
// HELLO -> HELLO_RESP (echoing the nonce); GET_CONFIG -> CONFIG (check result and the whole
// configuration in effect); SET_CONFIG (one of kConfigParts parts of the configuration image,
// staged) -> ACK; COMMIT_CONFIG (the image's CRC) -> CONFIG_RESULT (check result and the CRC of
// the configuration in effect; a rejected one changes nothing) or NAK kNakConfigCrc if the staged
// image is not the one the host means; SAVE_CONFIG -> ACK once the EEPROM write is verified (or
// NAK); SET_MODE -> ACK (or NAK); GET_STATUS (part) -> STATUS (that half of the counters);
// SAMPLES -> one FRAME per block (lockstep) or FIFO (real time), NAK only on refusal; HEADING:
// no reply. A request the board cannot honour gets NAK(reason, type and seq of the request).
// FRAME: one per 100 Hz frame in live and HIL real-time mode, one per block in lockstep mode.
//
// API
// ---
// encode_xxx(msg, seq, out, cap) writes the whole wire frame (both delimiters) and returns its
// length, or 0 if it does not fit in cap (kMaxWireFrame always fits) or a field cannot be
// represented (a SAMPLES code > 1023, count > kMaxBlockCodes). Decoder::push(byte) returns true
// when a complete valid message is available: type(), seq(), payload(), payload_len() are valid
// until the next push(). parse_xxx(payload, len, &msg) checks the length (and SAMPLES's
// structure) and fills msg; value ranges are checked apart (check_device_config, mode_valid).
// All packing is byte by byte (no casts of structs, no alignment, no dependence on int width).
#ifndef HC_FIRMWARE_CORE_PROTOCOL_HPP
#define HC_FIRMWARE_CORE_PROTOCOL_HPP

#include <stdint.h>

#include "firmware/core/cobs.hpp"
#include "firmware/core/crc16.hpp"
#include "firmware/core/frame_pipeline.hpp"
#include "firmware/core/mega_pins.hpp"

// The frame-end work stays out of line so that Decoder::push's per-byte path is a few
// instructions on the AVR (GCC and clang; other compilers just decide for themselves).
#if defined(__GNUC__) || defined(__clang__)
#define HC_PROTO_NOINLINE __attribute__((noinline))
#define HC_PROTO_ALWAYS_INLINE inline __attribute__((always_inline))
#else
#define HC_PROTO_NOINLINE
#define HC_PROTO_ALWAYS_INLINE inline
#endif

namespace hc {
namespace proto {

// Bumped on any change of a layout or of a message's meaning.
static const uint16_t kProtocolVersion = 3;

static const uint32_t kBaudRate = 500000;
static const uint8_t kHeaderBytes = 3;  // type, seq
static const uint8_t kCrcBytes = 2;
static const uint8_t kMaxBlockCodes = 96;  // SAMPLES: codes per block (60 in the default schedule)
static const uint8_t kSamplesHeaderBytes = 10;
static const uint8_t kMaxPayload = 130;  // SAMPLES with 96 codes: 10 + 120
static const uint8_t kMaxMessage = kHeaderBytes + kMaxPayload + kCrcBytes;  // 135
static const uint8_t kMaxWireFrame = kMaxMessage + 1 + 2;  // COBS code byte + two 0x00: 138
static const uint8_t kBuildIdBytes = 16;

// Handshake after a port open (docs/protocol.md §7): opening a real Mega's port resets it (DTR)
// and its stk500v2 bootloader listens for about 1 s (0.75-0.8 s measured in simavr); a byte
// received meanwhile keeps it in the bootloader until 4.5-6 s pass without any byte (and "!!!"
// among the first 10 bytes enters its monitor). So: wait kBootWaitMs without sending, discard
// the input, send HELLO every kHelloRetryMs with a fresh hello_nonce() for kHelloBurstMs; if no
// reply, send nothing for kBootloaderQuietMs (the bootloader times out and starts the
// application), then HELLO again; give up after kHandshakeTimeoutMs.
static const uint16_t kBootWaitMs = 1500;
static const uint16_t kHelloRetryMs = 250;
static const uint16_t kHelloBurstMs = 1000;
static const uint16_t kBootloaderQuietMs = 7000;
static const uint16_t kHandshakeTimeoutMs = 11000;
// A nonce from any counter with no 0x21 byte ('!'), so that no HELLO frame contains "!!!".
inline uint32_t hello_nonce(uint32_t counter) {
  uint32_t n = 0;
  for (uint8_t i = 0; i < 4; ++i) {
    uint8_t b = static_cast<uint8_t>(counter >> (8u * i));
    if (b == 0x21u) b = 0x22u;
    n |= static_cast<uint32_t>(b) << (8u * i);
  }
  return n;
}

// The wire types of the field lists (little-endian; i32 two's complement) and their sizes.
typedef uint8_t wire_u8;
typedef uint16_t wire_u16;
typedef uint32_t wire_u32;
typedef int32_t wire_i32;
static const uint8_t kWireBytes_u8 = 1;
static const uint8_t kWireBytes_u16 = 2;
static const uint8_t kWireBytes_u32 = 4;
static const uint8_t kWireBytes_i32 = 4;

// Message types. Host -> board: 0x01..0x7F; board -> host: 0x81..0xFF.
namespace msg {
static const uint8_t kHello = 0x01;         // HelloReq
static const uint8_t kGetConfig = 0x02;     // empty
static const uint8_t kSetConfig = 0x03;     // SetConfigPart
static const uint8_t kSaveConfig = 0x04;    // empty
static const uint8_t kSetMode = 0x05;       // SetModeMsg
static const uint8_t kSamples = 0x06;       // SamplesMsg
static const uint8_t kHeading = 0x07;       // HeadingMsg
static const uint8_t kGetStatus = 0x08;     // GetStatusMsg
static const uint8_t kCommitConfig = 0x09;  // CommitConfigMsg
static const uint8_t kHelloResp = 0x81;     // HelloResp
static const uint8_t kConfig = 0x82;        // ConfigMsg
static const uint8_t kAck = 0x83;           // AckMsg
static const uint8_t kNak = 0x84;           // NakMsg
static const uint8_t kStatus = 0x85;        // StatusPart (of the StatusMsg record)
static const uint8_t kFrame = 0x86;         // FrameMsg
static const uint8_t kConfigResult = 0x87;  // ConfigResultMsg
}  // namespace msg

// Fixed payload lengths (SAMPLES: samples_payload_len(count)).
static const uint8_t kHelloReqLen = 6;
static const uint8_t kHelloRespLen = 31;
static const uint8_t kDeviceConfigLen = 104;
static const uint8_t kConfigMsgLen = 2 + kDeviceConfigLen;  // 106
static const uint8_t kSetModeLen = 2;
static const uint8_t kHeadingLen = 4;
static const uint8_t kAckLen = 3;
static const uint8_t kNakLen = 5;
// Configuration upload (docs/protocol.md §5, §11): the 104-byte image in kConfigParts parts of
// kConfigPartBytes, each a short request with a short ACK, so that each survives byte faults.
static const uint8_t kConfigParts = 4;
static const uint8_t kConfigPartBytes = kDeviceConfigLen / kConfigParts;  // 26
static const uint8_t kSetConfigLen = 1 + kConfigPartBytes;                // 27
static const uint8_t kCommitConfigLen = 2;
static const uint8_t kConfigResultLen = 6;
// STATUS: a record of counters (StatusMsg, docs/protocol.md section 5), X(wire type, name) in
// wire order: the struct, put_status_record(), read_status_record() and kStatusRecordLen are
// generated from the list. Read in kStatusParts halves.
#define HC_PROTO_STATUS_FIELDS(X)                                                          \
  X(u32, uptime_ms)                                                                        \
  X(u8, mode)                                                                              \
  X(u8, eeprom_status)                                                                     \
  X(u16, fifo_level) /* codes */                                                           \
  X(u32, frames_sent)                                                                      \
  X(u32, blocks_received)                                                                  \
  X(u32, max_cycles) /* worst frame processing time since reset, CPU cycles */             \
  X(u32, rx_ok)      /* rx_ok .. rx_bad_length: the board's Decoder counters */            \
  X(u32, rx_crc)                                                                           \
  X(u32, rx_truncated)                                                                     \
  X(u32, rx_malformed)                                                                     \
  X(u32, rx_oversized)                                                                     \
  X(u32, rx_unknown_type)                                                                  \
  X(u32, rx_bad_length)                                                                    \
  X(u32, block_gaps) /* SAMPLES frame_index gaps (missing blocks) */                       \
  X(u32, fifo_underruns)                                                                   \
  X(u32, fifo_overflows)                                                                   \
  X(u32, tx_drops)        /* board messages not sent: the transmit buffer was full */      \
  X(u32, rx_overruns)     /* received bytes lost: receive ring full or hardware overrun */ \
  X(u32, heading_ignored) /* frames whose host heading differed from the fixed one used */
#define HC_PROTO_DECLARE_FIELD(T, name) wire_##T name;
#define HC_PROTO_FIELD_BYTES(T, name) +kWireBytes_##T
static const uint8_t kStatusRecordLen = 0 HC_PROTO_STATUS_FIELDS(HC_PROTO_FIELD_BYTES);
static_assert(kStatusRecordLen == 72, "the STATUS record is 72 bytes (docs/protocol.md)");
static const uint8_t kStatusParts = 2;
static const uint8_t kStatusPartBytes = kStatusRecordLen / kStatusParts;  // 36
static const uint8_t kGetStatusLen = 1;
static const uint8_t kStatusLen = 3 + kStatusPartBytes;  // 39

// Which side a Decoder receives for: the board accepts host -> board types and vice versa.
static const uint8_t kSideBoard = 0;
static const uint8_t kSideHost = 1;

// Modes (docs/firmware.md).
static const uint8_t kModeIdle = 0;         // nothing sampled, no FRAME
static const uint8_t kModeLive = 1;         // timer-driven ADC, FRAME at the board's 100 Hz
static const uint8_t kModeHilRealtime = 2;  // same schedule, codes from the FIFO, board's 100 Hz
static const uint8_t kModeHilLockstep = 3;  // one SAMPLES block in, one FRAME out
inline bool mode_valid(uint8_t m) {
  return m <= kModeHilLockstep;
}

// Heading source of Eq. 19.
static const uint8_t kHeadingFixed = 0;     // DeviceConfig::heading_fixed_turns
static const uint8_t kHeadingFromHost = 1;  // the last SAMPLES or HEADING message's heading

// EEPROM status (HELLO_RESP, STATUS). Anything but kEepromOk means the defaults are in use.
static const uint8_t kEepromOk = 0;          // configuration loaded from EEPROM
static const uint8_t kEepromBlank = 1;       // erased (never saved): defaults
static const uint8_t kEepromBadCrc = 2;      // image CRC wrong (e.g. reset mid-write): defaults
static const uint8_t kEepromBadVersion = 3;  // image of another layout version: defaults
static const uint8_t kEepromBadConfig = 4;   // CRC fine but check_device_config fails: defaults

// NAK reasons.
static const uint8_t kNakBadLength = 1;    // a known type with the wrong payload length
static const uint8_t kNakUnknownType = 2;  // type not known to the board
static const uint8_t kNakBadValue = 3;     // a field out of range; detail = its payload offset
static const uint8_t kNakWrongMode = 4;    // not allowed in the current mode; detail = mode
static const uint8_t kNakFifoFull = 5;     // SAMPLES block dropped: FIFO full; detail = 0
static const uint8_t kNakEeprom = 6;       // EEPROM write did not verify
static const uint8_t kNakBadBlock = 7;     // SAMPLES count does not match the schedule; detail = it
// Bytes were lost in the board's receive ring (the host sent faster than the board reads, e.g.
// more than lockstep_window() blocks in flight): ref_type 0, ref_seq 0 (the lost message's are
// unknown), detail = bytes lost since the last such NAK, saturated at 255.
static const uint8_t kNakRxOverrun = 8;
// COMMIT_CONFIG's CRC is not the staged image's (a part missing, e.g. after a reset): nothing
// changed; detail = the parts staged since the last commit (bit i: part i).
static const uint8_t kNakConfigCrc = 9;

// FRAME frame_flags (per frame; per-carrier flags are fw::kFlag*).
static const uint8_t kFrameUnderrun = 0x01;   // real time: the FIFO ran dry during this frame
static const uint8_t kFrameBlockGap = 0x02;   // this block's frame_index skipped some
static const uint8_t kFrameDefaults = 0x04;   // running on defaults (EEPROM status != ok)
static const uint8_t kFrameTxDrop = 0x08;     // a board message was dropped since the last FRAME
static const uint8_t kFrameRxOverrun = 0x10;  // received bytes were lost since the last FRAME
// The heading the host sent (this frame's SAMPLES block; live: a HEADING since the last FRAME)
// differs from the one used: heading_source is kHeadingFixed.
static const uint8_t kFrameHeadingIgnored = 0x20;

// The board's receive and transmit rings (firmware/avr/uart0.hpp), bytes: the lockstep window.
static const uint16_t kBoardRxRing = 256;
static const uint16_t kBoardTxRing = 256;

// Configuration check codes beyond fw::check_config's 0..5 (CONFIG result).
static const uint8_t kCheckBadMode = 16;           // boot_mode not a mode
static const uint8_t kCheckBadAdcInput = 17;       // adc_input[first_bad] > 15
static const uint8_t kCheckBadLockPin = 18;        // lock_pin[first_bad] not 2..69 or 0xFF
static const uint8_t kCheckBadHeadingSource = 19;  // heading_source not kHeading*

static const uint8_t kMegaAdcInputs = mega::kAdcInputs;  // ADC0..ADC15
static const uint8_t kMegaMaxPin = mega::kPins - 1;      // digital pins 0..69
static const uint8_t kLockPinNone = 0xFF;  // no lock-detect line: the carrier counts as locked

// ---------------------------------------------------------------------------------------------
// Messages
// ---------------------------------------------------------------------------------------------
struct HelloReq {             // host -> board
  uint16_t protocol_version;  // the host's kProtocolVersion (informative)
  uint32_t nonce;             // echoed in HelloResp: matches a reply to its request
};

struct HelloResp {  // board -> host
  uint32_t nonce;
  uint16_t protocol_version;
  uint8_t fw_major, fw_minor, fw_patch;
  uint8_t build_id[kBuildIdBytes];  // ASCII, NUL-padded (git hash / date from the build)
  uint8_t eeprom_status;            // kEeprom*
  uint8_t mode;                     // kMode*, current
  uint8_t reset_flags;              // MCUSR at boot: 1 power-on, 2 external, 4 brown-out, 8 WDT
  uint8_t max_block_codes;          // largest SAMPLES count accepted
  uint16_t fifo_capacity;           // codes the real-time FIFO holds
};

// Everything the board is configured with (SET_CONFIG, CONFIG, the EEPROM image's body).
struct DeviceConfig {
  fw::PipelineConfig pipeline;       // calibration (Q7.24), z_um, min_sum, sat_code, count
  uint8_t boot_mode;                 // mode entered at power-up
  uint8_t adc_input[fw::kChannels];  // ADC input (0..15) of channel ch = 3 carrier + photodiode
  uint8_t lock_pin[fw::kCarriers];   // Mega pin of carrier k's lock-detect line, or kLockPinNone
  uint8_t lock_active_high;          // bit k: carrier k's line is high when locked
  uint8_t heading_source;            // kHeadingFixed / kHeadingFromHost
  uint32_t heading_fixed_turns;      // Q0.32 turns, used with kHeadingFixed
};

struct ConfigMsg {      // board -> host: reply to GET_CONFIG and SET_CONFIG
  uint8_t result;       // check_device_config's code for the request (GET_CONFIG: of the active)
  uint8_t first_bad;    // its first_bad
  DeviceConfig config;  // the configuration in effect after the request
};

struct SetConfigPart {  // host -> board: bytes [26 part, 26 part + 26) of the image
  uint8_t part;         // 0 .. kConfigParts - 1
  uint8_t bytes[kConfigPartBytes];
};

// Part `part` of a configuration image (put_device_config's kDeviceConfigLen bytes): what the
// host sends as SET_CONFIG number `part`.
inline SetConfigPart config_part(const uint8_t* image, uint8_t part) {
  SetConfigPart m;
  m.part = part;
  for (uint8_t i = 0; i < kConfigPartBytes; ++i) m.bytes[i] = image[part * kConfigPartBytes + i];
  return m;
}

struct CommitConfigMsg {  // host -> board: apply the staged image if its CRC is this one
  uint16_t crc;           // crc16 of the 104-byte image (put_device_config)
};

struct ConfigResultMsg {  // board -> host: reply to COMMIT_CONFIG
  uint16_t ref_seq;       // the COMMIT_CONFIG's seq
  uint8_t result;         // check_device_config's code for the staged image
  uint8_t first_bad;      // its first_bad
  uint16_t crc;           // crc16 of the image of the configuration in effect after the commit
};

struct SetModeMsg {
  uint8_t mode;   // kMode*
  uint8_t flags;  // kSetModeReset*
};
// Reset the error counters, the frame index and the block-gap tracking, flush the FIFO.
static const uint8_t kSetModeReset = 0x01;

struct SamplesHeader {
  uint32_t frame_index;    // block sequence: consecutive within a run; echoed by its FRAME
  uint32_t heading_turns;  // Q0.32 turns (used with kHeadingFromHost)
  uint8_t lock_bits;       // bit k: carrier k locked (replaces the lock-detect pins in HIL)
  uint8_t count;           // codes in the block, 0..kMaxBlockCodes
};
struct SamplesMsg {
  SamplesHeader h;
  uint16_t codes[kMaxBlockCodes];  // the frame's ADC codes in the firmware's schedule order
};

struct HeadingMsg {
  uint32_t heading_turns;  // Q0.32 turns, for kHeadingFromHost in live mode
};

struct AckMsg {
  uint8_t ref_type;  // type of the acknowledged request
  uint16_t ref_seq;  // its seq
};

struct NakMsg {
  uint8_t ref_type;
  uint16_t ref_seq;
  uint8_t reason;  // kNak*
  uint8_t detail;  // reason-specific (see kNak*)
};

struct StatusMsg {  // counters are saturating, never wrap
  HC_PROTO_STATUS_FIELDS(HC_PROTO_DECLARE_FIELD)
};

struct GetStatusMsg {
  uint8_t part;  // 0: record bytes 0..35, 1: bytes 36..71
};

struct StatusPart {  // board -> host: one half of the STATUS record
  uint16_t ref_seq;  // the GET_STATUS's seq
  uint8_t part;
  uint8_t bytes[kStatusPartBytes];
};

// FRAME's layout as field lists, X(wire type, name) in wire order: the one place it is written.
// The structs below, kFrameLen, encode_frame(), encode_frame_writer() and parse_frame() are
// generated from them, and the host's frame comparison (hil/frame_compare) takes the carrier
// fields' names from them (each a frames.csv column c<k>_<name>). A new field goes here, and
// into docs/protocol.md §5 (docs/architecture.md, "Adding a FRAME field").
//
// On the wire: the frame's own fields, then fw::kCarriers times the carrier's.
#define HC_PROTO_FRAME_FIELDS(X)                                                               \
  X(u32, frame_index)  /* HIL: the block's frame_index; live: frames since the mode started */ \
  X(u32, timestamp_us) /* board clock at the frame's end (wraps after 71.6 min) */             \
  X(u32, cycles)       /* CPU cycles spent processing the frame */                             \
  X(u16, fifo_level)   /* codes left in the FIFO */                                            \
  X(u8, mode)                                                                                  \
  X(u8, frame_flags)    /* kFrame* */                                                          \
  X(u32, heading_turns) /* heading used for Eq. 19 */                                          \
  /* Saturating uint16 snapshots: rx_crc; rx_framing = truncated + malformed + oversized; */   \
  /* rx_rejected = unknown type + bad length; block_gaps; fifo_underruns; tx_drops. */         \
  X(u16, rx_crc)                                                                               \
  X(u16, rx_framing)                                                                           \
  X(u16, rx_rejected)                                                                          \
  X(u16, block_gaps)                                                                           \
  X(u16, fifo_underruns)                                                                       \
  X(u16, tx_drops)
// One carrier's results (the names of fw::CarrierOutput's fields).
#define HC_PROTO_CARRIER_FIELDS(X) \
  X(u8, flags) /* fw::kFlag* */    \
  X(i32, s_phi_q29)                \
  X(i32, s_psi_q29)                \
  X(i32, x_um) /* after Eq. 19 */  \
  X(i32, y_um)

struct CarrierResult {
  HC_PROTO_CARRIER_FIELDS(HC_PROTO_DECLARE_FIELD)
};

struct FrameMsg {  // board -> host, every frame
  HC_PROTO_FRAME_FIELDS(HC_PROTO_DECLARE_FIELD)
  CarrierResult carrier[fw::kCarriers];
};

static const uint8_t kCarrierResultLen = 0 HC_PROTO_CARRIER_FIELDS(HC_PROTO_FIELD_BYTES);  // 17
static const uint8_t kFrameHeadLen = 0 HC_PROTO_FRAME_FIELDS(HC_PROTO_FIELD_BYTES);        // 32
static const uint8_t kFrameLen = kFrameHeadLen + fw::kCarriers * kCarrierResultLen;
static_assert(kFrameLen == 66, "FRAME's payload is 66 bytes (docs/protocol.md section 5)");

// ---------------------------------------------------------------------------------------------
// Little-endian byte access
// ---------------------------------------------------------------------------------------------
inline uint8_t get_u8(const uint8_t* p) {
  return p[0];
}
inline uint16_t get_u16(const uint8_t* p) {
  return static_cast<uint16_t>(static_cast<unsigned>(p[0]) | (static_cast<unsigned>(p[1]) << 8));
}
inline uint32_t get_u32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) |
         (static_cast<uint32_t>(p[2]) << 16) | (static_cast<uint32_t>(p[3]) << 24);
}
// Two's complement without implementation-defined conversion: values >= 2^31 map to negatives.
inline int32_t get_i32(const uint8_t* p) {
  const uint32_t u = get_u32(p);
  if (u <= UINT32_C(0x7FFFFFFF)) return static_cast<int32_t>(u);
  return -static_cast<int32_t>(UINT32_C(0xFFFFFFFF) - u) - 1;
}
inline uint32_t i32_bits(int32_t v) {
  return v >= 0 ? static_cast<uint32_t>(v) : UINT32_C(0xFFFFFFFF) - static_cast<uint32_t>(-(v + 1));
}
inline uint16_t sat_u16(uint32_t v) {
  return v > 0xFFFFu ? static_cast<uint16_t>(0xFFFFu) : static_cast<uint16_t>(v);
}
inline void sat_inc(uint32_t* c) {
  if (*c != UINT32_C(0xFFFFFFFF)) *c = *c + 1u;
}

// Little-endian stores by pointer (encode_frame's direct path, the raw images below).
inline uint8_t* put_u8(uint8_t* p, uint8_t v) {
  *p = v;
  return p + 1;
}
inline uint8_t* put_u16(uint8_t* p, uint16_t v) {
  p[0] = static_cast<uint8_t>(v & 0xFFu);
  p[1] = static_cast<uint8_t>(v >> 8);
  return p + 2;
}
inline uint8_t* put_u32(uint8_t* p, uint32_t v) {
  p[0] = static_cast<uint8_t>(v & 0xFFu);
  p[1] = static_cast<uint8_t>((v >> 8) & 0xFFu);
  p[2] = static_cast<uint8_t>((v >> 16) & 0xFFu);
  p[3] = static_cast<uint8_t>(v >> 24);
  return p + 4;
}
// Always inlined: the field lists' i32 fields go through it, and avr-gcc -Os would otherwise
// keep it out of line and call it from encode_frame()'s hot path.
HC_PROTO_ALWAYS_INLINE uint8_t* put_i32(uint8_t* p, int32_t v) {
  return put_u32(p, i32_bits(v));
}

// The configuration image: the 104 bytes of docs/protocol.md §5 (SET_CONFIG parts, CONFIG, the
// EEPROM image's body). The inverse of read_device_config.
inline void put_device_config(const DeviceConfig& c, uint8_t* p) {
  for (uint8_t k = 0; k < fw::kCarriers; ++k) {
    const fw::AxisCoeffs* ax[2] = {&c.pipeline.cal[k].phi, &c.pipeline.cal[k].psi};
    for (uint8_t a = 0; a < 2; ++a) {
      p = put_u32(p, i32_bits(ax[a]->a1));
      p = put_u32(p, i32_bits(ax[a]->a2));
      p = put_u32(p, i32_bits(ax[a]->a3));
      p = put_u32(p, i32_bits(ax[a]->a4));
      p = put_u32(p, i32_bits(ax[a]->b));
    }
  }
  p = put_u32(p, i32_bits(c.pipeline.z_um));
  p = put_u16(p, c.pipeline.min_sum);
  p = put_u16(p, c.pipeline.sat_code);
  p = put_u8(p, c.pipeline.expected_count);
  p = put_u8(p, c.boot_mode);
  for (uint8_t i = 0; i < fw::kChannels; ++i) p = put_u8(p, c.adc_input[i]);
  for (uint8_t k = 0; k < fw::kCarriers; ++k) p = put_u8(p, c.lock_pin[k]);
  p = put_u8(p, c.lock_active_high);
  p = put_u8(p, c.heading_source);
  put_u32(p, c.heading_fixed_turns);
}

// The STATUS record: the 72 bytes of docs/protocol.md §5, sent in two halves.
inline void put_status_record(const StatusMsg& m, uint8_t* p) {
#define HC_PROTO_PUT_FIELD(T, name) p = put_##T(p, m.name);
  HC_PROTO_STATUS_FIELDS(HC_PROTO_PUT_FIELD)
#undef HC_PROTO_PUT_FIELD
}

// SAMPLES payload length for count codes: 10 + ceil(10 count / 8).
inline uint16_t samples_payload_len(uint8_t count) {
  return static_cast<uint16_t>(kSamplesHeaderBytes + (10u * count + 7u) / 8u);
}

// Wire bytes of a message with this payload (COBS adds one byte below 254, plus two 0x00).
inline uint16_t wire_len(uint16_t payload) {
  return static_cast<uint16_t>(payload + kHeaderBytes + kCrcBytes + 3u);
}

// Lockstep flow control: the most SAMPLES blocks of `count` codes the host may have in flight
// (sent, their FRAME not yet received). While the board processes one block, the others may all
// sit in its receive ring (they must fit: (window - 1) wire frames <= ring - 1), and the FRAMEs
// not yet received all sit in its transmit ring (window FRAMEs <= ring - 1). 60 codes: 3. More
// overflow the receive ring once the board is slower than the link (NAK kNakRxOverrun).
inline uint8_t lockstep_window(uint8_t count) {
  const uint16_t rx =
      static_cast<uint16_t>(1u + (kBoardRxRing - 1u) / wire_len(samples_payload_len(count)));
  const uint16_t tx = static_cast<uint16_t>((kBoardTxRing - 1u) / wire_len(kFrameLen));
  return static_cast<uint8_t>(rx < tx ? rx : tx);
}

// Code i of a packed 10-bit little-endian bit stream: code i is bits 10i .. 10i+9, bit j of the
// stream is bit (j mod 8) of byte j / 8.
inline uint16_t unpack_code(const uint8_t* packed, uint8_t i) {
  const uint16_t bit = static_cast<uint16_t>(10u * i);
  const uint8_t* p = packed + bit / 8u;
  const unsigned shift = bit % 8u;  // 0, 2, 4 or 6: the code spans two bytes
  const unsigned two = static_cast<unsigned>(p[0]) | (static_cast<unsigned>(p[1]) << 8);
  return static_cast<uint16_t>((two >> shift) & 0x3FFu);
}

// All count codes at once (same result as unpack_code for each i): four codes from each five
// bytes with fixed shifts, about 4x faster than unpack_code on the AVR.
inline void unpack_codes(const uint8_t* packed, uint8_t count, uint16_t* out) {
  uint8_t i = 0;
  for (; static_cast<uint8_t>(i + 4u) <= count; i = static_cast<uint8_t>(i + 4u), packed += 5) {
    const unsigned b1 = packed[1], b2 = packed[2], b3 = packed[3];
    out[i] = static_cast<uint16_t>(packed[0] | ((b1 & 0x03u) << 8));
    out[i + 1] = static_cast<uint16_t>((b1 >> 2) | ((b2 & 0x0Fu) << 6));
    out[i + 2] = static_cast<uint16_t>((b2 >> 4) | ((b3 & 0x3Fu) << 4));
    out[i + 3] = static_cast<uint16_t>((b3 >> 6) | (static_cast<unsigned>(packed[4]) << 2));
  }
  for (uint8_t k = 0; i < count; ++i, ++k) out[i] = unpack_code(packed, k);
}

// ---------------------------------------------------------------------------------------------
// Encoding
// ---------------------------------------------------------------------------------------------
// Serialises one message straight into its wire frame in the caller's buffer, no second buffer
// (AVR RAM): the message goes to out[2..], finish() appends the CRC and COBS-encodes in place,
// both in one forward pass. In place works because every message is shorter than 254 bytes:
// each non-zero byte stays where it is, each 0x00 becomes the distance to the next 0x00 (or to
// the end), and out[1] the distance to the first; out[0] and the end get the 0x00 delimiters.
// Used by every encode_xxx; usable for new messages (payload <= kMaxPayload). A field that does
// not fit is written as far as it fits and makes finish() return 0.
class FrameWriter {
 public:
  FrameWriter(uint8_t* out, uint16_t cap, uint8_t type, uint16_t seq)
      : out_(out), cap_(cap), pos_(2), ok_(true) {
    if (cap_ > 0) out_[0] = 0;
    u8(type);
    u16(seq);
  }
  void u8(uint8_t b) {
    if (pos_ >= cap_) {
      ok_ = false;
      return;
    }
    out_[pos_] = b;
    pos_ = static_cast<uint16_t>(pos_ + 1u);
  }
  // Multi-byte fields: one capacity check when the whole field fits (the common case).
  void u16(uint16_t v) {
    if (cap_ >= 2u && pos_ <= cap_ - 2u) {
      uint8_t* d = out_ + pos_;
      d[0] = static_cast<uint8_t>(v & 0xFFu);
      d[1] = static_cast<uint8_t>(v >> 8);
      pos_ = static_cast<uint16_t>(pos_ + 2u);
      return;
    }
    u8(static_cast<uint8_t>(v & 0xFFu));
    u8(static_cast<uint8_t>(v >> 8));
  }
  void u32(uint32_t v) {
    if (cap_ >= 4u && pos_ <= cap_ - 4u) {
      uint8_t* d = out_ + pos_;
      d[0] = static_cast<uint8_t>(v & 0xFFu);
      d[1] = static_cast<uint8_t>((v >> 8) & 0xFFu);
      d[2] = static_cast<uint8_t>((v >> 16) & 0xFFu);
      d[3] = static_cast<uint8_t>(v >> 24);
      pos_ = static_cast<uint16_t>(pos_ + 4u);
      return;
    }
    u16(static_cast<uint16_t>(v & 0xFFFFu));
    u16(static_cast<uint16_t>(v >> 16));
  }
  void i32(int32_t v) { u32(i32_bits(v)); }
  void bytes(const uint8_t* p, uint8_t n) {
    for (uint8_t i = 0; i < n; ++i) u8(p[i]);
  }
  // n bytes to be filled in place, or 0 if they do not fit (finish() then returns 0).
  uint8_t* reserve(uint8_t n) {
    if (cap_ < n || pos_ > cap_ - n) {
      ok_ = false;
      return 0;
    }
    uint8_t* d = out_ + pos_;
    pos_ = static_cast<uint16_t>(pos_ + n);
    return d;
  }
  void fail() { ok_ = false; }
  // Appends the CRC, COBS-encodes, adds the trailing 0x00; the frame's length or 0 (a field did
  // not fit, no room for the CRC and the delimiter, or the message exceeds kMaxMessage).
  uint16_t finish() {
    if (!ok_ || cap_ < 3u || pos_ > cap_ - 3u || pos_ > kMaxMessage) return 0;
    return seal_frame(out_, pos_);
  }

  // The last step of every wire frame, for a message already at out[2..pos) (pos <= kMaxMessage,
  // room for pos + 3 bytes): the CRC appended, COBS in place, the trailing 0x00 (out[0] is the
  // leading one). Returns the frame's length, pos + 3. One forward pass: each message byte into
  // the CRC, each 0x00 replaced by the distance from the code position being patched (out[1],
  // then each zero in turn).
  static uint16_t seal_frame(uint8_t* out, uint16_t pos) {
    uint8_t* q = out + 2;
    uint8_t* const msg_end = out + pos;
    uint8_t* code = out + 1;
    uint16_t crc = kCrc16Init;
    for (; q != msg_end; ++q) {
      const uint8_t b = *q;
      crc = crc16_update(crc, b);
      if (b == 0) {
        *code = static_cast<uint8_t>(q - code);
        code = q;
      }
    }
    q[0] = static_cast<uint8_t>(crc & 0xFFu);
    q[1] = static_cast<uint8_t>(crc >> 8);
    for (uint8_t i = 0; i < 2; ++i, ++q) {
      if (*q == 0) {
        *code = static_cast<uint8_t>(q - code);
        code = q;
      }
    }
    *code = static_cast<uint8_t>(q - code);  // q: the trailing delimiter
    *q = 0;
    return static_cast<uint16_t>(pos + 3u);
  }

 private:
  uint8_t* out_;
  uint16_t cap_;
  uint16_t pos_;
  bool ok_;
};

inline void write_device_config(FrameWriter& w, const DeviceConfig& c) {
  uint8_t* d = w.reserve(kDeviceConfigLen);
  if (d) put_device_config(c, d);
}

// A message without payload (GET_CONFIG, SAVE_CONFIG).
inline uint16_t encode_empty(uint8_t type, uint16_t seq, uint8_t* out, uint16_t cap) {
  FrameWriter w(out, cap, type, seq);
  return w.finish();
}

inline uint16_t encode_hello(const HelloReq& m, uint16_t seq, uint8_t* out, uint16_t cap) {
  FrameWriter w(out, cap, msg::kHello, seq);
  w.u16(m.protocol_version);
  w.u32(m.nonce);
  return w.finish();
}

inline uint16_t encode_hello_resp(const HelloResp& m, uint16_t seq, uint8_t* out, uint16_t cap) {
  FrameWriter w(out, cap, msg::kHelloResp, seq);
  w.u32(m.nonce);
  w.u16(m.protocol_version);
  w.u8(m.fw_major);
  w.u8(m.fw_minor);
  w.u8(m.fw_patch);
  w.bytes(m.build_id, kBuildIdBytes);
  w.u8(m.eeprom_status);
  w.u8(m.mode);
  w.u8(m.reset_flags);
  w.u8(m.max_block_codes);
  w.u16(m.fifo_capacity);
  return w.finish();
}

inline uint16_t encode_set_config(const SetConfigPart& m, uint16_t seq, uint8_t* out,
                                  uint16_t cap) {
  FrameWriter w(out, cap, msg::kSetConfig, seq);
  w.u8(m.part);
  w.bytes(m.bytes, kConfigPartBytes);
  return w.finish();
}

inline uint16_t encode_commit_config(const CommitConfigMsg& m, uint16_t seq, uint8_t* out,
                                     uint16_t cap) {
  FrameWriter w(out, cap, msg::kCommitConfig, seq);
  w.u16(m.crc);
  return w.finish();
}

inline uint16_t encode_config_result(const ConfigResultMsg& m, uint16_t seq, uint8_t* out,
                                     uint16_t cap) {
  FrameWriter w(out, cap, msg::kConfigResult, seq);
  w.u16(m.ref_seq);
  w.u8(m.result);
  w.u8(m.first_bad);
  w.u16(m.crc);
  return w.finish();
}

inline uint16_t encode_config(const ConfigMsg& m, uint16_t seq, uint8_t* out, uint16_t cap) {
  FrameWriter w(out, cap, msg::kConfig, seq);
  w.u8(m.result);
  w.u8(m.first_bad);
  write_device_config(w, m.config);
  return w.finish();
}

inline uint16_t encode_set_mode(const SetModeMsg& m, uint16_t seq, uint8_t* out, uint16_t cap) {
  FrameWriter w(out, cap, msg::kSetMode, seq);
  w.u8(m.mode);
  w.u8(m.flags);
  return w.finish();
}

// 0 also if count > kMaxBlockCodes or a code > 1023. Pad bits of the last byte are 0.
inline uint16_t encode_samples(const SamplesMsg& m, uint16_t seq, uint8_t* out, uint16_t cap) {
  FrameWriter w(out, cap, msg::kSamples, seq);
  w.u32(m.h.frame_index);
  w.u32(m.h.heading_turns);
  w.u8(m.h.lock_bits);
  w.u8(m.h.count);
  if (m.h.count > kMaxBlockCodes) return 0;
  uint32_t acc = 0;  // bit accumulator, LSB first
  uint8_t bits = 0;
  for (uint8_t i = 0; i < m.h.count; ++i) {
    if (m.codes[i] > fw::kAdcMax) w.fail();
    acc |= static_cast<uint32_t>(m.codes[i] & 0x3FFu) << bits;
    bits = static_cast<uint8_t>(bits + 10u);
    while (bits >= 8) {
      w.u8(static_cast<uint8_t>(acc & 0xFFu));
      acc >>= 8;
      bits = static_cast<uint8_t>(bits - 8u);
    }
  }
  if (bits > 0) w.u8(static_cast<uint8_t>(acc & 0xFFu));
  return w.finish();
}

inline uint16_t encode_heading(const HeadingMsg& m, uint16_t seq, uint8_t* out, uint16_t cap) {
  FrameWriter w(out, cap, msg::kHeading, seq);
  w.u32(m.heading_turns);
  return w.finish();
}

inline uint16_t encode_ack(const AckMsg& m, uint16_t seq, uint8_t* out, uint16_t cap) {
  FrameWriter w(out, cap, msg::kAck, seq);
  w.u8(m.ref_type);
  w.u16(m.ref_seq);
  return w.finish();
}

inline uint16_t encode_nak(const NakMsg& m, uint16_t seq, uint8_t* out, uint16_t cap) {
  FrameWriter w(out, cap, msg::kNak, seq);
  w.u8(m.ref_type);
  w.u16(m.ref_seq);
  w.u8(m.reason);
  w.u8(m.detail);
  return w.finish();
}

inline uint16_t encode_get_status(const GetStatusMsg& m, uint16_t seq, uint8_t* out, uint16_t cap) {
  FrameWriter w(out, cap, msg::kGetStatus, seq);
  w.u8(m.part);
  return w.finish();
}

inline uint16_t encode_status(const StatusPart& m, uint16_t seq, uint8_t* out, uint16_t cap) {
  FrameWriter w(out, cap, msg::kStatus, seq);
  w.u16(m.ref_seq);
  w.u8(m.part);
  w.bytes(m.bytes, kStatusPartBytes);
  return w.finish();
}

// FRAME through FrameWriter: the reference encode_frame() is checked against (tests/avr/
// fixed_avr_check.cpp), and its path for a buffer too small for the frame.
inline uint16_t encode_frame_writer(const FrameMsg& m, uint16_t seq, uint8_t* out, uint16_t cap) {
  FrameWriter w(out, cap, msg::kFrame, seq);
#define HC_PROTO_WRITE_FIELD(T, name) w.T(m.name);
  HC_PROTO_FRAME_FIELDS(HC_PROTO_WRITE_FIELD)
#undef HC_PROTO_WRITE_FIELD
#define HC_PROTO_WRITE_FIELD(T, name) w.T(c.name);
  for (uint8_t k = 0; k < fw::kCarriers; ++k) {
    const CarrierResult& c = m.carrier[k];
    HC_PROTO_CARRIER_FIELDS(HC_PROTO_WRITE_FIELD)
  }
#undef HC_PROTO_WRITE_FIELD
  return w.finish();
}

// Bytes of a FRAME on the wire: 0x00, COBS code, type, seq, payload, CRC, 0x00.
static const uint8_t kFrameWireBytes = kHeaderBytes + kFrameLen + kCrcBytes + 3;  // 74

// FRAME, sent 100 times a second: the same bytes as encode_frame_writer(), written by pointer
// after one capacity check (FrameWriter checks every byte) and sealed by
// FrameWriter::seal_frame().
inline uint16_t encode_frame(const FrameMsg& m, uint16_t seq, uint8_t* out, uint16_t cap) {
  if (cap < kFrameWireBytes) return encode_frame_writer(m, seq, out, cap);  // 0
  out[0] = 0;
  uint8_t* p = out + 2;
  p = put_u8(p, msg::kFrame);
  p = put_u16(p, seq);
#define HC_PROTO_PUT_FIELD(T, name) p = put_##T(p, m.name);
  HC_PROTO_FRAME_FIELDS(HC_PROTO_PUT_FIELD)
#undef HC_PROTO_PUT_FIELD
#define HC_PROTO_PUT_FIELD(T, name) p = put_##T(p, c.name);
  for (uint8_t k = 0; k < fw::kCarriers; ++k) {
    const CarrierResult& c = m.carrier[k];
    HC_PROTO_CARRIER_FIELDS(HC_PROTO_PUT_FIELD)
  }
#undef HC_PROTO_PUT_FIELD
  return FrameWriter::seal_frame(out, static_cast<uint16_t>(p - out));
}

// ---------------------------------------------------------------------------------------------
// Decoding
// ---------------------------------------------------------------------------------------------
// Receive counters, saturating. Every frame ending in 0x00 (empty ones aside) lands in exactly
// one of them.
struct RxCounters {
  uint32_t ok;            // valid messages delivered
  uint32_t crc;           // CRC mismatch
  uint32_t truncated;     // the 0x00 came inside a COBS block (bytes lost or frame cut short)
  uint32_t malformed;     // valid COBS, but fewer than 5 bytes (no room for type, seq, CRC)
  uint32_t oversized;     // more than kMaxMessage bytes before the 0x00
  uint32_t unknown_type;  // CRC fine, type not one the receiving side accepts
  uint32_t bad_length;    // CRC fine, payload length wrong for the type
};

// Payload length a known type must have, given its payload (SAMPLES: from its count byte);
// -1 for a type the side does not receive, -2 if the length can not be right (SAMPLES count
// missing or > kMaxBlockCodes).
inline int16_t expected_payload_len(uint8_t side, uint8_t type, const uint8_t* payload,
                                    uint16_t len) {
  if (side == kSideBoard) {
    switch (type) {
      case msg::kHello:
        return kHelloReqLen;
      case msg::kGetConfig:
        return 0;
      case msg::kSetConfig:
        return kSetConfigLen;
      case msg::kSaveConfig:
        return 0;
      case msg::kSetMode:
        return kSetModeLen;
      case msg::kSamples:
        if (len < kSamplesHeaderBytes || payload[9] > kMaxBlockCodes) return -2;
        return static_cast<int16_t>(samples_payload_len(payload[9]));
      case msg::kHeading:
        return kHeadingLen;
      case msg::kGetStatus:
        return kGetStatusLen;
      case msg::kCommitConfig:
        return kCommitConfigLen;
      default:
        return -1;
    }
  }
  switch (type) {
    case msg::kHelloResp:
      return kHelloRespLen;
    case msg::kConfig:
      return kConfigMsgLen;
    case msg::kAck:
      return kAckLen;
    case msg::kNak:
      return kNakLen;
    case msg::kStatus:
      return kStatusLen;
    case msg::kFrame:
      return kFrameLen;
    case msg::kConfigResult:
      return kConfigResultLen;
    default:
      return -1;
  }
}

// Streaming decoder: push() every received byte; true means a valid message is available.
// RAM: kMaxMessage + 41 = 176 bytes (avr-nm of tests/avr/protocol_check.cpp).
class Decoder {
 public:
  explicit Decoder(uint8_t side) : side_(side), ready_(false), rej_type_(0), rej_seq_(0) {
    reset_counters();
  }

  bool push(uint8_t b) {
    ready_ = false;
    const uint8_t r = static_cast<uint8_t>(cobs_.push(b));
    if (r == Cobs::kNone) return false;  // the common case, kept small for the AVR
    return complete(r);
  }

  // The last message (valid after push() returned true, until the next push()).
  bool ready() const { return ready_; }
  uint8_t type() const { return cobs_.data()[0]; }
  uint16_t seq() const { return get_u16(cobs_.data() + 1); }
  const uint8_t* payload() const { return cobs_.data() + kHeaderBytes; }
  uint8_t payload_len() const {
    return static_cast<uint8_t>(cobs_.length() - kHeaderBytes - kCrcBytes);
  }

  const RxCounters& counters() const { return c_; }
  void reset_counters() {
    RxCounters z = {0, 0, 0, 0, 0, 0, 0};
    c_ = z;
  }
  // Type and seq of the last frame dropped as unknown type or bad length (its CRC was good, so
  // these are trustworthy): for the NAK the board answers it with.
  uint8_t rejected_type() const { return rej_type_; }
  uint16_t rejected_seq() const { return rej_seq_; }

 private:
  typedef CobsDecoder<kMaxMessage> Cobs;
  // The end of a frame: checks in the documented order, one counter per dropped frame.
  HC_PROTO_NOINLINE bool complete(uint8_t r) {
    if (r == Cobs::kTruncated) {
      sat_inc(&c_.truncated);
      return false;
    }
    if (r == Cobs::kOversized) {
      sat_inc(&c_.oversized);
      return false;
    }
    const uint8_t* d = cobs_.data();
    const uint16_t n = cobs_.length();
    if (n < kHeaderBytes + kCrcBytes) {
      sat_inc(&c_.malformed);
      return false;
    }
    const uint16_t body = static_cast<uint16_t>(n - kCrcBytes);
    if (crc16(d, body) != get_u16(d + body)) {
      sat_inc(&c_.crc);
      return false;
    }
    const uint16_t plen = static_cast<uint16_t>(body - kHeaderBytes);
    const int16_t want = expected_payload_len(side_, d[0], d + kHeaderBytes, plen);
    if (want < 0 && want != -2) {
      reject(d);
      sat_inc(&c_.unknown_type);
      return false;
    }
    if (want != static_cast<int16_t>(plen)) {
      reject(d);
      sat_inc(&c_.bad_length);
      return false;
    }
    sat_inc(&c_.ok);
    ready_ = true;
    return true;
  }
  void reject(const uint8_t* d) {
    rej_type_ = d[0];
    rej_seq_ = get_u16(d + 1);
  }

  Cobs cobs_;
  RxCounters c_;
  uint8_t side_;
  bool ready_;
  uint8_t rej_type_;
  uint16_t rej_seq_;
};

// Counts messages missing from a sequence (header seq: T = uint16_t; SAMPLES frame_index:
// T = uint32_t). observe() returns how many were skipped before this one (0 if it was the next
// expected, or the first, or a repeat / older one: those count in repeats()).
template <typename T>
class SeqGapCounter {
 public:
  SeqGapCounter() { reset(); }
  void reset() {
    started_ = false;
    next_ = 0;
    missing_ = 0;
    gaps_ = 0;
    repeats_ = 0;
  }
  T observe(T seq) {
    if (!started_) {
      started_ = true;
      next_ = static_cast<T>(seq + 1u);
      return 0;
    }
    const T skipped = static_cast<T>(seq - next_);  // modulo 2^bits
    const T half = static_cast<T>(static_cast<T>(~static_cast<T>(0)) / 2u);
    if (skipped > half) {  // behind the expected one: repeat or reordering
      sat_inc(&repeats_);
      return 0;
    }
    next_ = static_cast<T>(seq + 1u);
    if (skipped == 0) return 0;
    sat_inc(&gaps_);
    missing_ = missing_ + skipped < missing_ ? UINT32_C(0xFFFFFFFF)
                                             : static_cast<uint32_t>(missing_ + skipped);
    return skipped;
  }
  uint32_t missing() const { return missing_; }  // messages skipped in total
  uint32_t gaps() const { return gaps_; }        // times a skip was seen
  uint32_t repeats() const { return repeats_; }

 private:
  bool started_;
  T next_;
  uint32_t missing_;
  uint32_t gaps_;
  uint32_t repeats_;
};

// ---------------------------------------------------------------------------------------------
// Parsing (payload as delivered by Decoder). False if the length is wrong for the layout.
// ---------------------------------------------------------------------------------------------
inline const uint8_t* read_device_config(const uint8_t* p, DeviceConfig* c) {
  for (uint8_t k = 0; k < fw::kCarriers; ++k) {
    fw::AxisCoeffs* ax[2] = {&c->pipeline.cal[k].phi, &c->pipeline.cal[k].psi};
    for (uint8_t a = 0; a < 2; ++a) {
      ax[a]->a1 = get_i32(p);
      ax[a]->a2 = get_i32(p + 4);
      ax[a]->a3 = get_i32(p + 8);
      ax[a]->a4 = get_i32(p + 12);
      ax[a]->b = get_i32(p + 16);
      p += 20;
    }
  }
  c->pipeline.z_um = get_i32(p);
  c->pipeline.min_sum = get_u16(p + 4);
  c->pipeline.sat_code = get_u16(p + 6);
  c->pipeline.expected_count = p[8];
  c->boot_mode = p[9];
  for (uint8_t i = 0; i < fw::kChannels; ++i) c->adc_input[i] = p[10 + i];
  for (uint8_t k = 0; k < fw::kCarriers; ++k) c->lock_pin[k] = p[16 + k];
  c->lock_active_high = p[18];
  c->heading_source = p[19];
  c->heading_fixed_turns = get_u32(p + 20);
  return p + 24;
}

inline bool parse_hello(const uint8_t* p, uint16_t len, HelloReq* m) {
  if (len != kHelloReqLen) return false;
  m->protocol_version = get_u16(p);
  m->nonce = get_u32(p + 2);
  return true;
}

inline bool parse_hello_resp(const uint8_t* p, uint16_t len, HelloResp* m) {
  if (len != kHelloRespLen) return false;
  m->nonce = get_u32(p);
  m->protocol_version = get_u16(p + 4);
  m->fw_major = p[6];
  m->fw_minor = p[7];
  m->fw_patch = p[8];
  for (uint8_t i = 0; i < kBuildIdBytes; ++i) m->build_id[i] = p[9 + i];
  m->eeprom_status = p[25];
  m->mode = p[26];
  m->reset_flags = p[27];
  m->max_block_codes = p[28];
  m->fifo_capacity = get_u16(p + 29);
  return true;
}

inline bool parse_set_config(const uint8_t* p, uint16_t len, SetConfigPart* m) {
  if (len != kSetConfigLen) return false;
  m->part = p[0];
  for (uint8_t i = 0; i < kConfigPartBytes; ++i) m->bytes[i] = p[1 + i];
  return true;
}

inline bool parse_commit_config(const uint8_t* p, uint16_t len, CommitConfigMsg* m) {
  if (len != kCommitConfigLen) return false;
  m->crc = get_u16(p);
  return true;
}

inline bool parse_config_result(const uint8_t* p, uint16_t len, ConfigResultMsg* m) {
  if (len != kConfigResultLen) return false;
  m->ref_seq = get_u16(p);
  m->result = p[2];
  m->first_bad = p[3];
  m->crc = get_u16(p + 4);
  return true;
}

inline bool parse_config(const uint8_t* p, uint16_t len, ConfigMsg* m) {
  if (len != kConfigMsgLen) return false;
  m->result = p[0];
  m->first_bad = p[1];
  read_device_config(p + 2, &m->config);
  return true;
}

inline bool parse_set_mode(const uint8_t* p, uint16_t len, SetModeMsg* m) {
  if (len != kSetModeLen) return false;
  m->mode = p[0];
  m->flags = p[1];
  return true;
}

// Header only, codes left in place (read them with unpack_code(p + kSamplesHeaderBytes, i)):
// what the firmware uses to move codes straight into its FIFO. Checks count <= kMaxBlockCodes,
// the length, and that the pad bits of the last byte are 0.
inline bool parse_samples_header(const uint8_t* p, uint16_t len, SamplesHeader* h) {
  if (len < kSamplesHeaderBytes) return false;
  const uint8_t count = p[9];
  if (count > kMaxBlockCodes || len != samples_payload_len(count)) return false;
  const unsigned pad = (10u * count) % 8u;
  if (pad != 0 && (p[len - 1u] >> pad) != 0) return false;
  h->frame_index = get_u32(p);
  h->heading_turns = get_u32(p + 4);
  h->lock_bits = p[8];
  h->count = count;
  return true;
}

inline bool parse_samples(const uint8_t* p, uint16_t len, SamplesMsg* m) {
  if (!parse_samples_header(p, len, &m->h)) return false;
  unpack_codes(p + kSamplesHeaderBytes, m->h.count, m->codes);
  return true;
}

inline bool parse_heading(const uint8_t* p, uint16_t len, HeadingMsg* m) {
  if (len != kHeadingLen) return false;
  m->heading_turns = get_u32(p);
  return true;
}

inline bool parse_ack(const uint8_t* p, uint16_t len, AckMsg* m) {
  if (len != kAckLen) return false;
  m->ref_type = p[0];
  m->ref_seq = get_u16(p + 1);
  return true;
}

inline bool parse_nak(const uint8_t* p, uint16_t len, NakMsg* m) {
  if (len != kNakLen) return false;
  m->ref_type = p[0];
  m->ref_seq = get_u16(p + 1);
  m->reason = p[3];
  m->detail = p[4];
  return true;
}

inline bool parse_get_status(const uint8_t* p, uint16_t len, GetStatusMsg* m) {
  if (len != kGetStatusLen) return false;
  m->part = p[0];
  return true;
}

inline bool parse_status(const uint8_t* p, uint16_t len, StatusPart* m) {
  if (len != kStatusLen) return false;
  m->ref_seq = get_u16(p);
  m->part = p[2];
  for (uint8_t i = 0; i < kStatusPartBytes; ++i) m->bytes[i] = p[3 + i];
  return true;
}

// The whole 72-byte record (both parts put together) into its fields.
inline void read_status_record(const uint8_t* p, StatusMsg* m) {
#define HC_PROTO_GET_FIELD(T, name) \
  m->name = get_##T(p);             \
  p += kWireBytes_##T;
  HC_PROTO_STATUS_FIELDS(HC_PROTO_GET_FIELD)
#undef HC_PROTO_GET_FIELD
}

inline bool parse_frame(const uint8_t* p, uint16_t len, FrameMsg* m) {
  if (len != kFrameLen) return false;
#define HC_PROTO_GET_FIELD(T, name) \
  m->name = get_##T(p);             \
  p += kWireBytes_##T;
  HC_PROTO_FRAME_FIELDS(HC_PROTO_GET_FIELD)
#undef HC_PROTO_GET_FIELD
#define HC_PROTO_GET_FIELD(T, name) \
  c.name = get_##T(p);              \
  p += kWireBytes_##T;
  for (uint8_t k = 0; k < fw::kCarriers; ++k) {
    CarrierResult& c = m->carrier[k];
    HC_PROTO_CARRIER_FIELDS(HC_PROTO_GET_FIELD)
  }
#undef HC_PROTO_GET_FIELD
  return true;
}

// ---------------------------------------------------------------------------------------------
// Configuration helpers
// ---------------------------------------------------------------------------------------------
// Defaults: fw::default_config(), idle at power-up, channel ch on ADC input ch (A0..A5), lock
// detect of carrier 0 / 1 on pins 2 / 3 active high, fixed heading 0.
inline DeviceConfig default_device_config() {
  DeviceConfig c;
  c.pipeline = fw::default_config();
  c.boot_mode = kModeIdle;
  for (uint8_t i = 0; i < fw::kChannels; ++i) c.adc_input[i] = i;
  c.lock_pin[0] = 2;
  c.lock_pin[1] = 3;
  c.lock_active_high = 0x03;
  c.heading_source = kHeadingFixed;
  c.heading_fixed_turns = 0;
  return c;
}

// fw::check_config's codes (0 ok .. 5), then kCheckBad* for the fields added here.
inline uint8_t check_device_config(const DeviceConfig& c, uint8_t* first_bad) {
  const uint8_t r = fw::check_config(c.pipeline, first_bad);
  if (r != fw::kCheckOk) return r;
  if (!mode_valid(c.boot_mode)) return kCheckBadMode;
  for (uint8_t i = 0; i < fw::kChannels; ++i) {
    if (c.adc_input[i] >= kMegaAdcInputs) {
      *first_bad = i;
      return kCheckBadAdcInput;
    }
  }
  for (uint8_t k = 0; k < fw::kCarriers; ++k) {
    const uint8_t pin = c.lock_pin[k];
    if (pin != kLockPinNone && (pin < mega::kUartPins || pin > kMegaMaxPin)) {  // UART0
      *first_bad = k;
      return kCheckBadLockPin;
    }
  }
  if (c.heading_source != kHeadingFixed && c.heading_source != kHeadingFromHost) {
    return kCheckBadHeadingSource;
  }
  return fw::kCheckOk;
}

// The FRAME fields of one carrier from the pipeline's output.
inline CarrierResult carrier_result(const fw::CarrierOutput& o) {
  CarrierResult r;
#define HC_PROTO_COPY_FIELD(T, name) r.name = o.name;
  HC_PROTO_CARRIER_FIELDS(HC_PROTO_COPY_FIELD)
#undef HC_PROTO_COPY_FIELD
  return r;
}

}  // namespace proto
}  // namespace hc

#endif  // HC_FIRMWARE_CORE_PROTOCOL_HPP
