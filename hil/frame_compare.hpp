// Frame comparison: a board's FRAME against a frames.csv row (a golden frame of a vector set, or
// the host core's frame on the same codes, sim::frame_row), field by field, exactly. The one
// owner of which FRAME fields are judged and of their names: heading_turns and, per carrier k,
// c<k>_<field> for every field of the protocol's carrier list (HC_PROTO_CARRIER_FIELDS in
// firmware/core/protocol.hpp: flags, s_phi_q29, s_psi_q29, x_um, y_um), each the frames.csv
// column of that name. Used by the HIL harness, analog mode and `hypercube sim robot`.
#ifndef HC_HIL_FRAME_COMPARE_HPP
#define HC_HIL_FRAME_COMPARE_HPP

#include <cstdint>
#include <string>
#include <vector>

#include "firmware/core/protocol.hpp"
#include "sim/vector_set.hpp"

namespace hc::hil {

// One compared field that differs.
struct Divergence {
  uint32_t frame = 0;
  std::string field;  // "heading_turns", "c0_s_phi_q29", "c1_flags", ...
  int64_t expected = 0, got = 0;
};

// The compared fields' names, in comparison order (frames.csv column names).
const std::vector<std::string>& compared_fields();

// The divergences of `got` from the frames.csv row `expected` (sim::frames_columns() layout),
// in compared_fields() order; empty when the frame is bit-exact.
std::vector<Divergence> compare_frame(uint32_t frame, const int64_t* expected,
                                      const proto::FrameMsg& got);
inline std::vector<Divergence> compare_frame(uint32_t frame, const std::vector<int64_t>& expected,
                                             const proto::FrameMsg& got) {
  return compare_frame(frame, expected.data(), got);
}
// Row `row` of a frames.csv table.
std::vector<Divergence> compare_frame(uint32_t frame, const vec::Table& expected, size_t row,
                                      const proto::FrameMsg& got);

// The FRAME's compared fields into a frames.csv row (the other columns untouched).
void put_compared_fields(const proto::FrameMsg& f, int64_t* row);
inline void put_compared_fields(const proto::FrameMsg& f, std::vector<int64_t>& row) {
  put_compared_fields(f, row.data());
}

// Carrier k of a frames.csv row as the FRAME's carrier fields.
proto::CarrierResult carrier_of_row(const int64_t* row, int carrier);

}  // namespace hc::hil

#endif  // HC_HIL_FRAME_COMPARE_HPP
