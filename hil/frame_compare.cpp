#include "hil/frame_compare.hpp"

#include "sim/frames.hpp"

namespace hc::hil {

namespace p = hc::proto;

namespace {

// A compared field: its frames.csv column and how to read it from a FRAME.
struct Field {
  std::string name;
  size_t column = 0;
  int carrier = -1;  // -1: a field of the frame itself
  int64_t (*of_frame)(const p::FrameMsg&) = nullptr;
  int64_t (*of_carrier)(const p::CarrierResult&) = nullptr;
  int64_t get(const p::FrameMsg& f) const {
    return carrier < 0 ? of_frame(f) : of_carrier(f.carrier[carrier]);
  }
};

const std::vector<Field>& fields() {
  static const std::vector<Field> list = [] {
    std::vector<Field> v;
    Field h;
    h.name = "heading_turns";
    h.of_frame = [](const p::FrameMsg& f) -> int64_t { return f.heading_turns; };
    v.push_back(h);
    for (int k = 0; k < fw::kCarriers; ++k) {
#define HC_COMPARED_CARRIER_FIELD(T, field)                                      \
  {                                                                              \
    Field c;                                                                     \
    c.name = "c" + std::to_string(k) + "_" #field;                               \
    c.carrier = k;                                                               \
    c.of_carrier = [](const p::CarrierResult& r) -> int64_t { return r.field; }; \
    v.push_back(c);                                                              \
  }
      HC_PROTO_CARRIER_FIELDS(HC_COMPARED_CARRIER_FIELD)
#undef HC_COMPARED_CARRIER_FIELD
    }
    const std::vector<std::string>& cols = sim::frames_columns();
    for (Field& f : v) {
      size_t i = 0;
      while (i < cols.size() && cols[i] != f.name) ++i;
      if (i == cols.size())
        throw std::logic_error("frames.csv has no column " + f.name + " for the FRAME field");
      f.column = i;
    }
    return v;
  }();
  return list;
}

}  // namespace

const std::vector<std::string>& compared_fields() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const Field& f : fields()) n.push_back(f.name);
    return n;
  }();
  return names;
}

std::vector<Divergence> compare_frame(uint32_t frame, const int64_t* expected,
                                      const p::FrameMsg& got) {
  std::vector<Divergence> out;
  for (const Field& f : fields()) {
    const int64_t want = expected[f.column], have = f.get(got);
    if (want != have) out.push_back(Divergence{frame, f.name, want, have});
  }
  return out;
}

std::vector<Divergence> compare_frame(uint32_t frame, const vec::Table& expected, size_t row,
                                      const p::FrameMsg& got) {
  if (expected.columns != sim::frames_columns())
    throw std::invalid_argument("compare_frame: the table is not in frames.csv's layout");
  return compare_frame(frame, expected.data.data() + row * expected.columns.size(), got);
}

void put_compared_fields(const p::FrameMsg& f, int64_t* row) {
  for (const Field& c : fields()) row[c.column] = c.get(f);
}

p::CarrierResult carrier_of_row(const int64_t* row, int carrier) {
  p::CarrierResult r{};
#define HC_CARRIER_FROM_ROW(T, field) \
  r.field = static_cast<p::wire_##T>(row[sim::frames_col(carrier, #field)]);
  HC_PROTO_CARRIER_FIELDS(HC_CARRIER_FROM_ROW)
#undef HC_CARRIER_FROM_ROW
  return r;
}

}  // namespace hc::hil
