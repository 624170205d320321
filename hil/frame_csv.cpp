#include "hil/frame_csv.hpp"

#include <cstring>

namespace hc::hil {

std::vector<std::string> frame_csv_columns(bool with_frame_index) {
  std::vector<std::string> c;
#define HC_FRAME_CSV_NAME(T, name) \
  if (with_frame_index || std::strcmp(#name, "frame_index") != 0) c.push_back(#name);
  HC_PROTO_FRAME_FIELDS(HC_FRAME_CSV_NAME)
#undef HC_FRAME_CSV_NAME
  for (int k = 0; k < fw::kCarriers; ++k) {
    const std::string p = "c" + std::to_string(k) + "_";
#define HC_FRAME_CSV_NAME(T, name) c.push_back(p + #name);
    HC_PROTO_CARRIER_FIELDS(HC_FRAME_CSV_NAME)
#undef HC_FRAME_CSV_NAME
  }
  return c;
}

void append_frame_csv(std::string& line, const proto::FrameMsg& f, bool with_frame_index) {
  // Unary + promotes the uint8_t fields, so they print as numbers, not characters.
#define HC_FRAME_CSV_VALUE(T, name)                                 \
  if (with_frame_index || std::strcmp(#name, "frame_index") != 0) { \
    line += ',';                                                    \
    line += std::to_string(+f.name);                                \
  }
  HC_PROTO_FRAME_FIELDS(HC_FRAME_CSV_VALUE)
#undef HC_FRAME_CSV_VALUE
  for (const proto::CarrierResult& c : f.carrier) {
#define HC_FRAME_CSV_VALUE(T, name) \
  line += ',';                      \
  line += std::to_string(+c.name);
    HC_PROTO_CARRIER_FIELDS(HC_FRAME_CSV_VALUE)
#undef HC_FRAME_CSV_VALUE
  }
}

}  // namespace hc::hil
