// A FRAME as CSV columns and values, in the order of the protocol's field lists
// (HC_PROTO_FRAME_FIELDS, then HC_PROTO_CARRIER_FIELDS per carrier k as c<k>_<name>, in
// firmware/core/protocol.hpp), each value in decimal. The one writer of FRAME fields for the
// files that keep whole frames, the recording of `hypercube record` (docs/recording.md) and the
// frame log of `hypercube hil` (docs/hil.md), so a new FRAME field reaches both.
#ifndef HC_HIL_FRAME_CSV_HPP
#define HC_HIL_FRAME_CSV_HPP

#include <string>
#include <vector>

#include "firmware/core/protocol.hpp"

namespace hc::hil {

// The column names; without frame_index where the file writes the frame's index itself.
std::vector<std::string> frame_csv_columns(bool with_frame_index);
// Appends ",value" for each of those columns.
void append_frame_csv(std::string& line, const proto::FrameMsg& f, bool with_frame_index);

}  // namespace hc::hil

#endif  // HC_HIL_FRAME_CSV_HPP
