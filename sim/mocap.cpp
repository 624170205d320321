#include "sim/mocap.hpp"

#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <map>
#include <numbers>

#include "dsp/prng.hpp"
#include "firmware/core/frame_pipeline.hpp"
#include "sim/text_fields.hpp"

namespace hc::sim {

namespace {

const double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string num(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

// The file's lines without their ends (LF or CR LF), a UTF-8 byte-order mark skipped.
std::vector<std::string> split_lines(const std::string& text) {
  std::vector<std::string> out;
  size_t a = text.rfind("\xEF\xBB\xBF", 0) == 0 ? 3 : 0;
  while (a < text.size()) {
    size_t b = text.find('\n', a);
    if (b == std::string::npos) b = text.size();
    std::string l = text.substr(a, b - a);
    if (!l.empty() && l.back() == '\r') l.pop_back();
    out.push_back(std::move(l));
    a = b + 1;
  }
  return out;
}

bool blank(const std::string& l) {
  return trim_field(l).empty();
}

std::string where(const std::string& origin, size_t line) {
  return origin + ":" + std::to_string(line + 1);
}

// A field that must be a finite number within [lo, hi].
double number_in(const std::string& f, double lo, double hi, const std::string& at,
                 const std::string& column) {
  const auto v = parse_decimal(f);
  if (!v) throw MocapError(at + ": column '" + column + "': '" + f + "' is not a number");
  if (!std::isfinite(*v))
    throw MocapError(at + ": column '" + column + "': '" + f +
                     "' is not a finite number (NaN or infinity): leave the pose fields empty "
                     "where the body was not tracked");
  if (*v < lo || *v > hi)
    throw MocapError(at + ": column '" + column + "': " + f + " is outside [" + num(lo) + ", " +
                     num(hi) + "]");
  return *v;
}

double wrap_pi(double a) {
  return std::remainder(a, 2 * std::numbers::pi);
}

// Adds one tracked sample, checking time order and unwrapping the heading.
void add_sample(MocapTrack& m, double t, double x, double y, double z, double h,
                const std::string& at) {
  if (!m.t_s.empty() && !(t > m.t_s.back()))
    throw MocapError(at + ": time " + num(t) + " s does not increase (the previous sample is at " +
                     num(m.t_s.back()) + " s): rows must be in time order, each time once");
  if (!m.heading_rad.empty()) h = m.heading_rad.back() + wrap_pi(h - m.heading_rad.back());
  m.t_s.push_back(t);
  m.x_m.push_back(x);
  m.y_m.push_back(y);
  m.z_m.push_back(z);
  m.heading_rad.push_back(h);
}

void finish_track(MocapTrack& m, const std::string& origin) {
  if (m.t_s.size() < 2)
    throw MocapError(origin + ": " + std::to_string(m.t_s.size()) + " tracked sample(s) in " +
                     std::to_string(m.rows) + " rows: a track needs at least 2");
  std::vector<double> d(m.t_s.size() - 1);
  for (size_t i = 0; i + 1 < m.t_s.size(); ++i) d[i] = m.t_s[i + 1] - m.t_s[i];
  std::nth_element(d.begin(), d.begin() + static_cast<long>(d.size() / 2), d.end());
  m.rate_hz = 1.0 / d[d.size() / 2];
}

// --- the project's CSV: t_s, x_m, y_m, z_m, heading_rad -----------------------------------

MocapTrack parse_hypercube(const std::vector<std::string>& lines, const std::string& origin) {
  MocapTrack m;
  m.format = MocapFormat::Hypercube;
  static const char* kCols[] = {"t_s", "x_m", "y_m", "z_m", "heading_rad"};
  std::array<size_t, 5> col{};
  size_t header_line = 0, ncols = 0;
  bool have_header = false;
  for (size_t li = 0; li < lines.size(); ++li) {
    const std::string t = trim_field(lines[li]);
    if (t.empty() || t[0] == '#') continue;
    const std::vector<std::string> f = split_fields(lines[li]);
    if (!have_header) {
      have_header = true;
      header_line = li;
      ncols = f.size();
      for (size_t c = 0; c < 5; ++c) {
        const auto it = std::find(f.begin(), f.end(), kCols[c]);
        if (it == f.end())
          throw MocapError(where(origin, li) + ": missing column '" + kCols[c] +
                           "'; a motion-capture CSV of the project has t_s, x_m, y_m, z_m, "
                           "heading_rad (docs/mocap.md), or is a Vicon Nexus or OptiTrack "
                           "Motive export");
        if (std::find(it + 1, f.end(), kCols[c]) != f.end())
          throw MocapError(where(origin, li) + ": column '" + kCols[c] + "' appears twice");
        col[c] = static_cast<size_t>(it - f.begin());
      }
      continue;
    }
    const std::string at = where(origin, li);
    if (f.size() != ncols)
      throw MocapError(at + ": " + std::to_string(f.size()) + " field(s), the header (line " +
                       std::to_string(header_line + 1) + ") has " + std::to_string(ncols));
    ++m.rows;
    const double t_s = number_in(f[col[0]], -kMocapMaxTimeS, kMocapMaxTimeS, at, "t_s");
    size_t empty = 0;
    for (size_t c = 1; c < 5; ++c) empty += f[col[c]].empty() ? 1 : 0;
    if (empty == 4) {
      ++m.dropped;
      continue;
    }
    if (empty != 0)
      throw MocapError(at +
                       ": some pose fields are empty and some not: leave all four (x_m, "
                       "y_m, z_m, heading_rad) empty where the body was not tracked");
    const double L = kMocapMaxAbsPositionM;
    add_sample(m, t_s, number_in(f[col[1]], -L, L, at, "x_m"),
               number_in(f[col[2]], -L, L, at, "y_m"), number_in(f[col[3]], -L, L, at, "z_m"),
               number_in(f[col[4]], -1e3, 1e3, at, "heading_rad"), at);
  }
  if (!have_header) throw MocapError(origin + ": no header line (t_s, x_m, y_m, z_m, heading_rad)");
  return m;
}

// --- OptiTrack Motive CSV (format version 1.2x) -------------------------------------------
// Line 1: "Format Version,1.23,...,Rotation Type,Quaternion,Length Units,Meters,Coordinate
// Space,Global"; then rows ",Type,...", ",Name,...", ",ID,...", ",,Rotation,...,Position,...",
// "Frame,Time (Seconds),X,Y,Z,W,X,Y,Z,..."; data rows; empty fields where a body was occluded.
// Motive's world is Y-up, right-handed: world x = X, y = -Z, z = Y.

MocapTrack parse_motive(const std::vector<std::string>& lines, const std::string& origin,
                        const std::string& body) {
  MocapTrack m;
  m.format = MocapFormat::OptiTrackMotive;
  const std::vector<std::string> h = split_fields(lines[0]);
  std::map<std::string, std::string> info;
  for (size_t i = 0; i + 1 < h.size(); i += 2) info[h[i]] = h[i + 1];
  const std::string at0 = where(origin, 0);
  const std::string rot = info.count("Rotation Type") ? info["Rotation Type"] : "";
  if (rot != "Quaternion")
    throw MocapError(at0 + ": Rotation Type '" + rot +
                     "': only Quaternion is read (export again with Rotation Type Quaternion)");
  double scale = 1;
  const std::string units = info.count("Length Units") ? info["Length Units"] : "";
  if (units == "Meters")
    scale = 1;
  else if (units == "Centimeters")
    scale = 1e-2;
  else if (units == "Millimeters")
    scale = 1e-3;
  else
    throw MocapError(at0 + ": Length Units '" + units +
                     "': Meters, Centimeters or Millimeters expected");
  if (info.count("Coordinate Space") && info["Coordinate Space"] != "Global")
    throw MocapError(at0 + ": Coordinate Space '" + info["Coordinate Space"] +
                     "': export in Global coordinates (the sensor's pose in the room)");
  // The descriptive rows, by their second field; the column row starts with "Frame".
  size_t type_l = 0, name_l = 0, kind_l = 0, col_l = 0;
  for (size_t li = 1; li < lines.size() && !col_l; ++li) {
    const std::vector<std::string> f = split_fields(lines[li]);
    if (f.size() >= 2 && f[0].empty() && f[1] == "Type") type_l = li;
    if (f.size() >= 2 && f[0].empty() && f[1] == "Name") name_l = li;
    if (f.size() >= 3 && f[0].empty() && f[1].empty() && !f[2].empty()) kind_l = li;
    if (!f.empty() && f[0] == "Frame") col_l = li;
  }
  if (!type_l || !name_l || !kind_l || !col_l)
    throw MocapError(origin +
                     ": not a Motive CSV with its header rows (Type, Name, ID, the "
                     "Rotation/Position row, Frame,Time (Seconds),...): export with "
                     "Header information on");
  const auto types = split_fields(lines[type_l]), names = split_fields(lines[name_l]),
             kinds = split_fields(lines[kind_l]), cols = split_fields(lines[col_l]);
  if (cols.size() < 2 || cols[1] != "Time (Seconds)")
    throw MocapError(where(origin, col_l) + ": the second column is '" +
                     (cols.size() > 1 ? cols[1] : "") + "', not 'Time (Seconds)'");
  std::vector<std::string> bodies;
  for (size_t c = 2; c < std::min(types.size(), names.size()); ++c)
    if (types[c] == "Rigid Body" &&
        std::find(bodies.begin(), bodies.end(), names[c]) == bodies.end())
      bodies.push_back(names[c]);
  std::string chosen = body;
  std::string list;
  for (const auto& b : bodies) list += (list.empty() ? "" : ", ") + b;
  if (bodies.empty())
    throw MocapError(where(origin, type_l) +
                     ": no Rigid Body columns: export the sensor's rigid "
                     "body (markers alone have no heading)");
  if (chosen.empty()) {
    if (bodies.size() > 1)
      throw MocapError(origin + ": rigid bodies " + list + ": name the sensor's with --mocap-body");
    chosen = bodies[0];
  } else if (std::find(bodies.begin(), bodies.end(), chosen) == bodies.end()) {
    throw MocapError(origin + ": no rigid body '" + chosen + "' (the file has " + list + ")");
  }
  m.body = chosen;
  // Columns of the body: Rotation X, Y, Z, W and Position X, Y, Z.
  std::map<std::string, size_t> at;
  for (size_t c = 2; c < std::min({types.size(), names.size(), kinds.size(), cols.size()}); ++c)
    if (types[c] == "Rigid Body" && names[c] == chosen && !at.count(kinds[c] + cols[c]))
      at[kinds[c] + cols[c]] = c;
  static const char* kNeed[] = {"RotationX", "RotationY", "RotationZ", "RotationW",
                                "PositionX", "PositionY", "PositionZ"};
  std::array<size_t, 7> c7{};
  for (size_t i = 0; i < 7; ++i) {
    if (!at.count(kNeed[i]))
      throw MocapError(where(origin, col_l) + ": rigid body '" + chosen + "' has no " + kNeed[i] +
                       " column");
    c7[i] = at[kNeed[i]];
  }
  const double L = kMocapMaxAbsPositionM / scale;
  for (size_t li = col_l + 1; li < lines.size(); ++li) {
    if (blank(lines[li])) continue;
    const std::vector<std::string> f = split_fields(lines[li]);
    const std::string a = where(origin, li);
    ++m.rows;
    if (f.size() < 2) throw MocapError(a + ": " + std::to_string(f.size()) + " field(s)");
    number_in(f[0], 0, 1e9, a, "Frame");
    const double t = number_in(f[1], -kMocapMaxTimeS, kMocapMaxTimeS, a, "Time (Seconds)");
    size_t empty = 0;
    for (size_t c : c7) empty += (c >= f.size() || f[c].empty()) ? 1 : 0;
    if (empty == 7) {
      ++m.dropped;
      continue;
    }
    if (empty != 0)
      throw MocapError(a + ": rigid body '" + chosen +
                       "' has some pose fields empty and some "
                       "not");
    const double qx = number_in(f[c7[0]], -1.01, 1.01, a, "Rotation X"),
                 qy = number_in(f[c7[1]], -1.01, 1.01, a, "Rotation Y"),
                 qz = number_in(f[c7[2]], -1.01, 1.01, a, "Rotation Z"),
                 qw = number_in(f[c7[3]], -1.01, 1.01, a, "Rotation W");
    const double qn = std::sqrt(qx * qx + qy * qy + qz * qz + qw * qw);
    if (std::abs(qn - 1) > 0.01)
      throw MocapError(a + ": the rotation quaternion has norm " + num(qn) +
                       ", not 1: not a rotation");
    const double X = number_in(f[c7[4]], -L, L, a, "Position X") * scale,
                 Y = number_in(f[c7[5]], -L, L, a, "Position Y") * scale,
                 Z = number_in(f[c7[6]], -L, L, a, "Position Z") * scale;
    // The body's x axis in Motive's frame, R e_x = (1 - 2(y^2 + z^2), 2(xy + wz), 2(xz - wy)),
    // in the world (x = X, y = -Z): heading = atan2(-R_zx, R_xx).
    const double rxx = 1 - 2 * (qy * qy + qz * qz), rzx = 2 * (qx * qz - qw * qy);
    add_sample(m, t, X, -Z, Y, std::atan2(-rzx, rxx), a);
  }
  return m;
}

// --- Vicon Nexus CSV, "Segments" section --------------------------------------------------
// A section: its name alone on a line, the frame rate on the next, the object names
// ("Subject:Segment") over their first column, the columns "Frame,Sub Frame,RX,RY,RZ,TX,TY,TZ",
// the units ("deg"/"rad", "mm"), data rows, a blank line. RX, RY, RZ: the segment's global
// orientation as a helical (rotation) vector; TX, TY, TZ its origin. Vicon's world is Z-up.

MocapTrack parse_vicon(const std::vector<std::string>& lines, const std::string& origin,
                       const std::string& body) {
  MocapTrack m;
  m.format = MocapFormat::ViconNexus;
  size_t sec = lines.size();
  std::vector<std::string> sections;
  for (size_t li = 0; li < lines.size(); ++li) {
    const auto f = split_fields(lines[li]);
    const bool only_first =
        !f[0].empty() &&
        std::all_of(f.begin() + 1, f.end(), [](const std::string& s) { return s.empty(); });
    if (only_first && (li == 0 || blank(lines[li - 1])) && !parse_decimal(f[0])) {
      sections.push_back(f[0]);
      if (f[0] == "Segments" && sec == lines.size()) sec = li;
    }
  }
  std::string list;
  for (const auto& s : sections) list += (list.empty() ? "" : ", ") + s;
  if (sec == lines.size())
    throw MocapError(origin + ": a Vicon Nexus CSV without a Segments section (it has " + list +
                     "): export the sensor's segment (its global pose); a marker trajectory "
                     "has no heading");
  if (sec + 4 >= lines.size()) throw MocapError(where(origin, sec) + ": the section is cut short");
  const double rate =
      number_in(split_fields(lines[sec + 1])[0], 1e-3, 1e5, where(origin, sec + 1), "frame rate");
  const auto names = split_fields(lines[sec + 2]), cols = split_fields(lines[sec + 3]),
             units = split_fields(lines[sec + 4]);
  if (cols.size() < 2 || cols[0] != "Frame" || cols[1] != "Sub Frame")
    throw MocapError(where(origin, sec + 3) + ": the columns do not start 'Frame,Sub Frame'");
  std::vector<std::pair<std::string, size_t>> objs;  // name, first column
  for (size_t c = 2; c < names.size(); ++c)
    if (!names[c].empty()) objs.emplace_back(names[c], c);
  std::string olist;
  for (const auto& o : objs) olist += (olist.empty() ? "" : ", ") + o.first;
  if (objs.empty()) throw MocapError(where(origin, sec + 2) + ": no segment names");
  const std::pair<std::string, size_t>* chosen = nullptr;
  if (body.empty()) {
    if (objs.size() > 1)
      throw MocapError(origin + ": segments " + olist + ": name the sensor's with --mocap-body");
    chosen = &objs[0];
  } else {
    for (const auto& o : objs)
      if (o.first == body) chosen = &o;
    if (!chosen)
      throw MocapError(origin + ": no segment '" + body + "' (the file has " + olist + ")");
  }
  m.body = chosen->first;
  const size_t end = [&] {
    for (const auto& o : objs)
      if (o.second > chosen->second) return o.second;
    return cols.size();
  }();
  std::map<std::string, size_t> at;
  for (size_t c = chosen->second; c < std::min(end, cols.size()); ++c) at[cols[c]] = c;
  static const char* kNeed[] = {"RX", "RY", "RZ", "TX", "TY", "TZ"};
  std::array<size_t, 6> c6{};
  for (size_t i = 0; i < 6; ++i) {
    if (!at.count(kNeed[i]))
      throw MocapError(where(origin, sec + 3) + ": segment '" + m.body + "' has no " + kNeed[i] +
                       " column");
    c6[i] = at[kNeed[i]];
  }
  auto unit = [&](size_t c) { return c < units.size() ? units[c] : std::string(); };
  double rot_scale = 0, pos_scale = 0;
  if (unit(c6[0]) == "deg")
    rot_scale = std::numbers::pi / 180;
  else if (unit(c6[0]) == "rad")
    rot_scale = 1;
  if (unit(c6[3]) == "mm")
    pos_scale = 1e-3;
  else if (unit(c6[3]) == "m")
    pos_scale = 1;
  if (rot_scale == 0 || pos_scale == 0)
    throw MocapError(where(origin, sec + 4) + ": units '" + unit(c6[0]) + "' and '" + unit(c6[3]) +
                     "': deg or rad for RX..RZ, mm or m for TX..TZ expected");
  const double L = kMocapMaxAbsPositionM / pos_scale, R = 4 * std::numbers::pi / rot_scale;
  for (size_t li = sec + 5; li < lines.size() && !blank(lines[li]); ++li) {
    const auto f = split_fields(lines[li]);
    const std::string a = where(origin, li);
    ++m.rows;
    const double frame = number_in(f[0], 0, 1e9, a, "Frame");
    if (f.size() < 2 || number_in(f[1], 0, 0, a, "Sub Frame") != 0 || frame != std::floor(frame))
      throw MocapError(a +
                       ": a row at a sub-frame or a fractional frame: export at the "
                       "cameras' rate");
    size_t empty = 0;
    for (size_t c : c6) empty += (c >= f.size() || f[c].empty()) ? 1 : 0;
    if (empty == 6) {
      ++m.dropped;
      continue;
    }
    if (empty != 0) throw MocapError(a + ": some pose fields are empty and some not");
    std::array<double, 6> v{};
    for (size_t i = 0; i < 6; ++i)
      v[i] = number_in(f[c6[i]], i < 3 ? -R : -L, i < 3 ? R : L, a, kNeed[i]) *
             (i < 3 ? rot_scale : pos_scale);
    // Rodrigues: R = I cos th + sin th [k]x + (1 - cos th) k k^T; heading of R e_x.
    const double th = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    double rxx = 1, ryx = 0;
    if (th > 0) {
      const double kx = v[0] / th, ky = v[1] / th, kz = v[2] / th;
      rxx = std::cos(th) + (1 - std::cos(th)) * kx * kx;
      ryx = std::sin(th) * kz + (1 - std::cos(th)) * kx * ky;
    }
    add_sample(m, frame / rate, v[3], v[4], v[5], std::atan2(ryx, rxx), a);
  }
  return m;
}

// Interpolation index: the last sample at or before t (t within the track).
size_t sample_before(const std::vector<double>& t, double x) {
  return static_cast<size_t>(std::upper_bound(t.begin(), t.end(), x) - t.begin()) - 1;
}

// Positions of the mocap at times t (nullopt-free: a mask), for the correlation.
struct Sampled {
  std::vector<double> x, y, vx, vy;
  std::vector<char> ok;
};
void sample_mocap(const MocapTrack& m, const std::vector<double>& t, double max_gap, Sampled* s,
                  bool velocity) {
  const size_t n = t.size();
  s->x.assign(n, 0);
  s->y.assign(n, 0);
  s->ok.assign(n, 0);
  if (velocity) {
    s->vx.assign(n, 0);
    s->vy.assign(n, 0);
  }
  for (size_t i = 0; i < n; ++i) {
    if (!(t[i] >= m.t_s.front() && t[i] <= m.t_s.back())) continue;
    size_t j = sample_before(m.t_s, t[i]);
    if (j + 1 >= m.t_s.size()) j = m.t_s.size() - 2;
    const double dt = m.t_s[j + 1] - m.t_s[j];
    if (dt > max_gap) continue;
    const double u = (t[i] - m.t_s[j]) / dt;
    s->x[i] = m.x_m[j] + u * (m.x_m[j + 1] - m.x_m[j]);
    s->y[i] = m.y_m[j] + u * (m.y_m[j + 1] - m.y_m[j]);
    if (velocity) {
      // Central difference over the neighbouring samples (one segment's slope is too noisy).
      const size_t a = j > 0 ? j - 1 : j, b = std::min(j + 2, m.t_s.size() - 1);
      s->vx[i] = (m.x_m[b] - m.x_m[a]) / (m.t_s[b] - m.t_s[a]);
      s->vy[i] = (m.y_m[b] - m.y_m[a]) / (m.t_s[b] - m.t_s[a]);
    }
    s->ok[i] = 1;
  }
}

// Normalised correlation of the sensor's positions with the mocap's at t + offset, both axes:
// sum of the axes' covariances over the root of the product of their summed variances, on the
// samples where the mocap has a pose. Returns NaN when fewer than min_points overlap.
double correlation_at(const SensorMotion& s, const std::vector<size_t>& idx, const MocapTrack& m,
                      double offset, double max_gap, size_t min_points) {
  std::vector<double> t(idx.size());
  for (size_t k = 0; k < idx.size(); ++k) t[k] = s.t_s[idx[k]] + offset;
  Sampled q;
  sample_mocap(m, t, max_gap, &q, false);
  double n = 0, sr[2] = {0, 0}, sm[2] = {0, 0};
  for (size_t k = 0; k < idx.size(); ++k) {
    if (!q.ok[k]) continue;
    n += 1;
    sr[0] += s.x_m[idx[k]];
    sr[1] += s.y_m[idx[k]];
    sm[0] += q.x[k];
    sm[1] += q.y[k];
  }
  if (n < static_cast<double>(min_points)) return kNaN;
  double cov = 0, vr = 0, vm = 0;
  for (size_t k = 0; k < idx.size(); ++k) {
    if (!q.ok[k]) continue;
    const double r[2] = {s.x_m[idx[k]] - sr[0] / n, s.y_m[idx[k]] - sr[1] / n};
    const double mm[2] = {q.x[k] - sm[0] / n, q.y[k] - sm[1] / n};
    for (int a = 0; a < 2; ++a) {
      cov += r[a] * mm[a];
      vr += r[a] * r[a];
      vm += mm[a] * mm[a];
    }
  }
  return vr > 0 && vm > 0 ? cov / std::sqrt(vr * vm) : kNaN;
}

// Gauss-Newton refinement of the offset on samples idx, per-axis affine fit r = a + b m(t + o).
struct Refined {
  double offset = 0, sigma = 0, rms = 0, gain[2] = {0, 0};
  size_t points = 0;
  bool ok = false;
};
Refined refine_offset(const SensorMotion& s, const std::vector<size_t>& idx, const MocapTrack& m,
                      double offset, double max_gap) {
  Refined out;
  std::vector<double> t(idx.size());
  Sampled q;
  for (int it = 0; it < 20; ++it) {
    for (size_t k = 0; k < idx.size(); ++k) t[k] = s.t_s[idx[k]] + offset;
    sample_mocap(m, t, max_gap, &q, true);
    // Per axis: least squares of r on (1, m).
    double n = 0, S[2][5] = {};  // sum m, sum r, sum m^2, sum m r, sum r^2
    for (size_t k = 0; k < idx.size(); ++k) {
      if (!q.ok[k]) continue;
      n += 1;
      const double mv[2] = {q.x[k], q.y[k]}, rv[2] = {s.x_m[idx[k]], s.y_m[idx[k]]};
      for (int a = 0; a < 2; ++a) {
        S[a][0] += mv[a];
        S[a][1] += rv[a];
        S[a][2] += mv[a] * mv[a];
        S[a][3] += mv[a] * rv[a];
        S[a][4] += rv[a] * rv[a];
      }
    }
    if (n < 10) return out;
    double A[2], B[2];
    for (int a = 0; a < 2; ++a) {
      const double var = S[a][2] - S[a][0] * S[a][0] / n;
      B[a] = var > 0 ? (S[a][3] - S[a][0] * S[a][1] / n) / var : 0;
      A[a] = (S[a][1] - B[a] * S[a][0]) / n;
    }
    // Residuals and the Jacobian of the model in the offset: b m'(t + o).
    double jr = 0, jj = 0, rr = 0;
    std::vector<double> res[2];
    for (size_t k = 0; k < idx.size(); ++k) {
      if (!q.ok[k]) continue;
      const double mv[2] = {q.x[k], q.y[k]}, vv[2] = {q.vx[k], q.vy[k]},
                   rv[2] = {s.x_m[idx[k]], s.y_m[idx[k]]};
      for (int a = 0; a < 2; ++a) {
        const double e = rv[a] - A[a] - B[a] * mv[a];
        const double j = B[a] * vv[a];
        jr += j * e;
        jj += j * j;
        rr += e * e;
        res[a].push_back(e);
      }
    }
    if (!(jj > 0)) return out;
    const double step = std::clamp(jr / jj, -0.05, 0.05);
    offset += step;
    out.points = static_cast<size_t>(n);
    out.gain[0] = B[0];
    out.gain[1] = B[1];
    out.rms = std::sqrt(rr / (2 * n));
    // Standard error s^2 / sum J^2, s^2 = rr / (2n - 5), times the residuals' correlation
    // length (1 + 2 sum of their autocorrelation over the lags while it stays positive).
    double inflation = 0;
    for (int a = 0; a < 2; ++a) {
      const auto& e = res[a];
      double v0 = 0;
      for (double x : e) v0 += x * x;
      double sum = 1;
      for (size_t lag = 1; lag < e.size() / 2 && v0 > 0; ++lag) {
        double c = 0;
        for (size_t i = 0; i + lag < e.size(); ++i) c += e[i] * e[i + lag];
        const double r = c / v0;
        if (r <= 0) break;
        sum += 2 * r;
      }
      inflation += sum / 2;
    }
    out.sigma = std::sqrt(rr / std::max(1.0, 2 * n - 5) / jj * inflation);
    out.offset = offset;
    out.ok = true;
    if (std::abs(step) < 1e-7) break;
  }
  return out;
}

}  // namespace

const char* mocap_format_name(MocapFormat f) {
  switch (f) {
    case MocapFormat::Hypercube:
      return "hypercube mocap CSV";
    case MocapFormat::ViconNexus:
      return "Vicon Nexus CSV (Segments)";
    case MocapFormat::OptiTrackMotive:
      return "OptiTrack Motive CSV (rigid body)";
  }
  return "?";
}

MocapTrack parse_mocap(const std::string& text, const std::string& origin,
                       const std::string& body) {
  const std::vector<std::string> lines = split_lines(text);
  size_t first = 0;
  while (first < lines.size() && blank(lines[first])) ++first;
  if (first == lines.size()) throw MocapError(origin + ": empty file");
  const std::string head = split_fields(lines[first])[0];
  MocapTrack m;
  if (head == "Format Version") {
    m = parse_motive(lines, origin, body);
  } else if (head == "Segments" || head == "Trajectories" || head == "Model Outputs" ||
             head == "Joints" || head == "Devices") {
    m = parse_vicon(lines, origin, body);
  } else {
    if (!body.empty())
      throw MocapError(origin +
                       ": --mocap-body applies to a Vicon or Motive export; the "
                       "project's CSV holds one body");
    m = parse_hypercube(lines, origin);
  }
  finish_track(m, origin);
  return m;
}

std::optional<MocapPose> mocap_pose_at(const MocapTrack& m, double t, double max_gap_s) {
  if (m.t_s.size() < 2 || !(t >= m.t_s.front() && t <= m.t_s.back())) return std::nullopt;
  size_t j = sample_before(m.t_s, t);
  if (j + 1 >= m.t_s.size()) j = m.t_s.size() - 2;
  const double dt = m.t_s[j + 1] - m.t_s[j];
  if (dt > max_gap_s) return std::nullopt;
  const double u = (t - m.t_s[j]) / dt;
  auto lerp = [&](const std::vector<double>& v) { return v[j] + u * (v[j + 1] - v[j]); };
  return MocapPose{lerp(m.x_m), lerp(m.y_m), lerp(m.z_m), lerp(m.heading_rad)};
}

Alignment align_mocap(const SensorMotion& s, const MocapTrack& m, const AlignOptions& o) {
  if (s.t_s.size() < 20)
    throw MocapAlignError("the recording has " + std::to_string(s.t_s.size()) +
                          " usable frames: at least 20 are needed to align it");
  if (m.t_s.size() < 2) throw MocapError("the motion-capture track is empty");
  const double span = s.t_s.back() - s.t_s.front();
  const double mspan = m.t_s.back() - m.t_s.front();
  if (mspan < o.min_overlap * span)
    throw MocapAlignError("the motion-capture track covers " + num(mspan) + " s, less than " +
                          num(100 * o.min_overlap) + " % of the run's " + num(span) +
                          " s: record the motion capture over the whole run");
  // Motion: the mocap's RMS spread over the recorded span must be well above noise.
  {
    double sx = 0, sy = 0, sxx = 0, syy = 0;
    for (size_t i = 0; i < m.t_s.size(); ++i) {
      sx += m.x_m[i];
      sy += m.y_m[i];
      sxx += m.x_m[i] * m.x_m[i];
      syy += m.y_m[i] * m.y_m[i];
    }
    const double n = static_cast<double>(m.t_s.size());
    const double spread = std::sqrt(std::max(0.0, (sxx - sx * sx / n) + (syy - sy * sy / n)) / n);
    if (spread < o.min_motion_m)
      throw MocapAlignError("the motion-capture body moved " + num(1e3 * spread) +
                            " mm RMS: too little motion to find the clock offset (at least " +
                            num(1e3 * o.min_motion_m) +
                            " mm); move the sensor over the working area while recording");
  }
  // Coarse search: offsets from (mocap start - run start) to (mocap end - run end), widened by
  // the part of the run allowed outside, on a grid of the frame period (or coarser for long
  // tracks), on at most max_search_points sensor samples.
  std::vector<double> d(s.t_s.size() - 1);
  for (size_t i = 0; i + 1 < s.t_s.size(); ++i) d[i] = s.t_s[i + 1] - s.t_s[i];
  std::nth_element(d.begin(), d.begin() + static_cast<long>(d.size() / 2), d.end());
  const double period = d[d.size() / 2];
  const double slack = (1 - o.min_overlap) * span;
  const double lo = m.t_s.front() - s.t_s.front() - slack, hi = m.t_s.back() - s.t_s.back() + slack;
  const double step = std::max(period, (hi - lo) / static_cast<double>(o.max_search_offsets));
  std::vector<size_t> sub;
  const size_t stride = std::max<size_t>(1, s.t_s.size() / o.max_search_points);
  for (size_t i = 0; i < s.t_s.size(); i += stride) sub.push_back(i);
  const size_t min_points =
      static_cast<size_t>(std::ceil(o.min_overlap * static_cast<double>(sub.size())));
  // The search samples at the coarse step: a dropout gap must be bridged up to the step.
  const double gap = std::max(o.max_gap_s, step);
  std::vector<double> offs, rho;
  for (double off = lo; off <= hi + 1e-12; off += step) {
    offs.push_back(off);
    rho.push_back(correlation_at(s, sub, m, off, gap, min_points));
  }
  size_t best = offs.size();
  for (size_t i = 0; i < offs.size(); ++i)
    if (std::isfinite(rho[i]) && (best == offs.size() || rho[i] > rho[best])) best = i;
  if (best == offs.size())
    throw MocapAlignError("no offset puts " + num(100 * o.min_overlap) +
                          " % of the run inside the motion-capture track (with its dropouts)");
  Alignment a;
  a.correlation = rho[best];
  a.search_step_s = step;
  // The main lobe: the contiguous offsets around the best whose correlation stays above half
  // way between the best and the median; the best local maximum outside it is the runner-up.
  std::vector<double> finite;
  for (double r : rho)
    if (std::isfinite(r)) finite.push_back(r);
  std::nth_element(finite.begin(), finite.begin() + static_cast<long>(finite.size() / 2),
                   finite.end());
  const double thr = rho[best] - 0.5 * (rho[best] - finite[finite.size() / 2]);
  size_t l = best, r = best;
  while (l > 0 && std::isfinite(rho[l - 1]) && rho[l - 1] >= thr) --l;
  while (r + 1 < rho.size() && std::isfinite(rho[r + 1]) && rho[r + 1] >= thr) ++r;
  for (size_t i = 0; i < rho.size(); ++i) {
    if (i >= l && i <= r) continue;
    if (!std::isfinite(rho[i])) continue;
    const bool left_ok = i == 0 || !std::isfinite(rho[i - 1]) || rho[i] >= rho[i - 1];
    const bool right_ok = i + 1 == rho.size() || !std::isfinite(rho[i + 1]) || rho[i] >= rho[i + 1];
    if (left_ok && right_ok && rho[i] > a.second_correlation) {
      a.second_correlation = rho[i];
      a.second_offset_s = offs[i];
    }
  }
  if (a.correlation < o.min_correlation)
    throw MocapAlignError("the best offset, " + num(offs[best]) + " s, correlates the motions by " +
                          num(a.correlation) + " only (at least " + num(o.min_correlation) +
                          " needed): the recording and the motion capture do not show the same "
                          "motion (another take? another body? axes swapped?)");
  if (a.second_correlation > o.ambiguity_ratio * a.correlation)
    throw MocapAlignError(
        "ambiguous: offsets " + num(offs[best]) + " s and " + num(a.second_offset_s) +
        " s match the motions almost equally (correlation " + num(a.correlation) + " and " +
        num(a.second_correlation) +
        "): the path repeats itself; record a stretch that does not, e.g. start with a move "
        "that is not part of the pattern");
  if ((best == 0 || best + 1 == offs.size()) && offs.size() > 1)
    throw MocapAlignError("the best offset, " + num(offs[best]) +
                          " s, is at the edge of the range searched (" + num(lo) + " .. " +
                          num(hi) + " s): the run reaches past the motion capture's track");
  // Refinement on every sample.
  std::vector<size_t> all(s.t_s.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = i;
  const Refined g = refine_offset(s, all, m, offs[best], o.max_gap_s);
  if (!g.ok || std::abs(g.offset - offs[best]) > 2 * step)
    throw MocapAlignError("the offset near " + num(offs[best]) +
                          " s could not be refined (too few samples with a mocap pose there, or "
                          "no motion): check the mocap's dropouts");
  a.offset_s = g.offset;
  a.offset_sigma_s = g.sigma;
  a.points = g.points;
  a.residual_rms_m = g.rms;
  a.gain_x = g.gain[0];
  a.gain_y = g.gain[1];
  // Drift: the offset in windows, a weighted straight line through them.
  if (span < o.drift_min_span_s) {
    a.drift_note = "drift not estimated: the run spans " + num(span) + " s (< " +
                   num(o.drift_min_span_s) + " s); 100 ppm would move the alignment by " +
                   num(1e3 * 1e-4 * span) + " ms over it";
    return a;
  }
  std::vector<double> wt, wo, ws;
  for (double w0 = s.t_s.front(); w0 + o.drift_window_s <= s.t_s.back() + 1e-9;
       w0 += o.drift_window_s) {
    std::vector<size_t> idx;
    for (size_t i = 0; i < s.t_s.size(); ++i)
      if (s.t_s[i] >= w0 && s.t_s[i] < w0 + o.drift_window_s) idx.push_back(i);
    if (idx.size() < 20) continue;
    const Refined w = refine_offset(s, idx, m, g.offset, o.max_gap_s);
    if (!w.ok || !(w.sigma > 0)) continue;
    double tm = 0;
    for (size_t i : idx) tm += s.t_s[i];
    wt.push_back(tm / static_cast<double>(idx.size()));
    wo.push_back(w.offset);
    ws.push_back(w.sigma);
  }
  if (wt.size() < 3) {
    a.drift_note = "drift not estimated: " + std::to_string(wt.size()) + " of the " +
                   num(o.drift_window_s) + " s windows had enough motion (3 needed)";
    return a;
  }
  // Weighted least squares of offset_w = o0 + d t_w.
  double sw = 0, st = 0, so = 0, stt = 0, sto = 0;
  for (size_t i = 0; i < wt.size(); ++i) {
    const double w = 1 / (ws[i] * ws[i]);
    sw += w;
    st += w * wt[i];
    so += w * wo[i];
    stt += w * wt[i] * wt[i];
    sto += w * wt[i] * wo[i];
  }
  const double det = sw * stt - st * st;
  const double dr = (sw * sto - st * so) / det, o0 = (so - dr * st) / sw;
  double chi2 = 0;
  for (size_t i = 0; i < wt.size(); ++i) {
    const double e = (wo[i] - o0 - dr * wt[i]) / ws[i];
    chi2 += e * e;
  }
  const double dof = static_cast<double>(wt.size()) - 2;
  // Windows that disagree with a straight line far beyond their errors: the clocks jumped, or
  // some windows locked on a wrong match.
  if (dof > 0 && chi2 / dof > 25)
    throw MocapAlignError(
        "the offsets of the " + std::to_string(wt.size()) + " windows of " + num(o.drift_window_s) +
        " s do not lie on a line (chi^2 per degree of freedom " + num(chi2 / dof) +
        "): a clock jumped during the run, or the motion is ambiguous in some "
        "windows");
  const double scale = dof > 0 ? std::max(1.0, std::sqrt(chi2 / dof)) : 1.0;
  a.drift = dr;
  a.drift_sigma = std::sqrt(sw / det) * scale;
  a.offset_s = o0;
  a.offset_sigma_s = std::sqrt(stt / det) * scale;
  a.drift_estimated = true;
  a.drift_note =
      "drift from " + std::to_string(wt.size()) + " windows of " + num(o.drift_window_s) + " s";
  return a;
}

double frame_period_s(const std::vector<SensorFrame>& frames) {
  if (frames.size() < 2) return 0.01;
  std::vector<double> d(frames.size() - 1);
  for (size_t i = 0; i + 1 < frames.size(); ++i) d[i] = frames[i + 1].t_s - frames[i].t_s;
  std::nth_element(d.begin(), d.begin() + static_cast<long>(d.size() / 2), d.end());
  return d[d.size() / 2];
}

std::vector<double> frame_centres_s(const std::vector<SensorFrame>& frames) {
  const double half = frame_period_s(frames) / 2;
  std::vector<double> t(frames.size());
  for (size_t i = 0; i < frames.size(); ++i) t[i] = frames[i].t_s - half;
  if (frames.size() < 3) return t;
  // Least squares of t_s on frame_index, about their means (no cancellation).
  double mi = 0, mt = 0;
  for (const auto& f : frames) {
    mi += f.frame_index;
    mt += f.t_s;
  }
  const double n = static_cast<double>(frames.size());
  mi /= n;
  mt /= n;
  double sii = 0, sit = 0;
  for (const auto& f : frames) {
    sii += (f.frame_index - mi) * (f.frame_index - mi);
    sit += (f.frame_index - mi) * (f.t_s - mt);
  }
  if (!(sii > 0)) return t;
  const double b = sit / sii;
  std::vector<double> line(frames.size());
  for (size_t i = 0; i < frames.size(); ++i) {
    line[i] = mt + b * (frames[i].frame_index - mi);
    if (std::abs(line[i] - frames[i].t_s) > 50e-6) return t;
  }
  for (size_t i = 0; i < frames.size(); ++i) t[i] = line[i] - half;
  return t;
}

SensorMotion sensor_motion(const std::vector<SensorFrame>& frames, int k, const LedPosition& led,
                           double latency_s) {
  SensorMotion s;
  const std::vector<double> tc = frame_centres_s(frames);
  for (size_t i = 0; i < frames.size(); ++i) {
    const SensorFrame& f = frames[i];
    if (f.flags[static_cast<size_t>(k)] != 0) continue;
    s.t_s.push_back(tc[i] - latency_s);
    s.x_m.push_back(led.x_m + 1e-6 * f.x_um[static_cast<size_t>(k)]);
    s.y_m.push_back(led.y_m + 1e-6 * f.y_um[static_cast<size_t>(k)]);
  }
  return s;
}

int alignment_carrier(const std::vector<SensorFrame>& frames, const LedPositions& leds) {
  int best = -1;
  size_t best_n = 9;
  for (int k = 0; k < 2; ++k) {
    if (!leds[static_cast<size_t>(k)]) continue;
    size_t n = 0;
    for (const auto& f : frames) n += f.flags[static_cast<size_t>(k)] == 0 ? 1 : 0;
    if (n > best_n) {
      best = k;
      best_n = n;
    }
  }
  return best;
}

CalInput calibration_input_from_mocap(const std::vector<SensorFrame>& frames,
                                      const MocapTrack& mocap, const Alignment& a,
                                      const LedPositions& leds, double max_gap_s,
                                      std::array<size_t, 2>* no_pose) {
  CalInput in;
  in.kind = "recording+mocap";
  in.rows = frames.size();
  const std::vector<double> tc = frame_centres_s(frames);
  double z_sum = 0;
  size_t z_n = 0;
  if (no_pose) *no_pose = {0, 0};
  for (int k = 0; k < 2; ++k) {
    const auto& led = leds[static_cast<size_t>(k)];
    if (!led) continue;
    CalData d;
    d.carrier = k;
    for (size_t i = 0; i < frames.size(); ++i) {
      const SensorFrame& f = frames[i];
      const size_t ku = static_cast<size_t>(k);
      if (f.flags[ku] != 0) {
        ++d.excluded;
        continue;
      }
      const auto p = mocap_pose_at(mocap, a.mocap_time(tc[i]), max_gap_s);
      if (!p) {
        if (no_pose) ++(*no_pose)[ku];
        continue;
      }
      const double dx = p->x_m - led->x_m, dy = p->y_m - led->y_m, h = p->heading_rad;
      CalPoint c;
      c.s_phi = static_cast<double>(f.s_phi_q29[ku]) / static_cast<double>(fw::kRatioOne);
      c.s_psi = static_cast<double>(f.s_psi_q29[ku]) / static_cast<double>(fw::kRatioOne);
      c.x_m = std::cos(h) * dx + std::sin(h) * dy;
      c.y_m = -std::sin(h) * dx + std::cos(h) * dy;
      c.z_m = led->z_m - p->z_m;
      if (!(c.z_m > 0))
        throw MocapError("carrier " + std::to_string(k) + ": at board time " + num(f.t_s) +
                         " s the LED (z " + num(led->z_m) + " m) is not above the sensor (z " +
                         num(p->z_m) + " m): check --led and the mocap's vertical axis");
      const double hb = 2 * std::numbers::pi * static_cast<double>(f.heading_turns) / 4294967296.0;
      const double bx = 1e-6 * f.x_um[ku], by = 1e-6 * f.y_um[ku];
      c.use_x_m = std::cos(hb) * bx + std::sin(hb) * by;
      c.use_y_m = -std::sin(hb) * bx + std::cos(hb) * by;
      z_sum += c.z_m;
      ++z_n;
      d.points.push_back(c);
    }
    in.carriers.push_back(std::move(d));
  }
  in.z_um = z_n ? static_cast<int32_t>(std::llround(1e6 * z_sum / static_cast<double>(z_n))) : 0;
  return in;
}

Track mocap_analysis_track(const std::vector<SensorFrame>& frames, const MocapTrack& mocap,
                           const Alignment& a, int k, const LedPosition& led, double max_gap_s) {
  Track t;
  t.name = "carrier" + std::to_string(k);
  t.carrier = k;
  t.dt_s = frame_period_s(frames);
  const std::vector<double> tc = frame_centres_s(frames);
  const size_t ku = static_cast<size_t>(k);
  for (size_t i = 0; i < frames.size(); ++i) {
    const SensorFrame& f = frames[i];
    ++t.samples;
    if (f.flags[ku] != 0) {
      ++t.excluded;
      for (unsigned b = 0; b < 8; ++b)
        if ((f.flags[ku] >> b) & 1u) ++t.excluded_by[flag_name(b)];
      continue;
    }
    const auto p = mocap_pose_at(mocap, a.mocap_time(tc[i]), max_gap_s);
    if (!p) {
      ++t.excluded;
      ++t.excluded_by["no-mocap"];
      continue;
    }
    t.index.push_back(f.frame_index);
    t.t_s.push_back(tc[i]);
    t.x_m.push_back(led.x_m + 1e-6 * f.x_um[ku]);
    t.y_m.push_back(led.y_m + 1e-6 * f.y_um[ku]);
    t.x_ref_m.push_back(p->x_m);
    t.y_ref_m.push_back(p->y_m);
  }
  return t;
}

std::string simulate_mocap_csv(const std::vector<double>& tt, const std::vector<double>& tx,
                               const std::vector<double>& ty, const std::vector<double>& th,
                               const MocapSimOptions& o) {
  if (tt.size() < 2 || tx.size() != tt.size() || ty.size() != tt.size() || th.size() != tt.size())
    throw MocapError("simulate_mocap_csv: the truth needs at least 2 samples of t, x, y, heading");
  if (!(o.rate_hz > 0 && o.rate_hz <= 1e4) || !(o.drift > -0.1 && o.drift < 0.1) ||
      !(o.noise_m >= 0 && o.noise_m < 1) || !(o.pad_s >= 0 && o.pad_s < 1e4) ||
      !(o.dropout_fraction >= 0 && o.dropout_fraction < 0.5) || o.dropout_run == 0 ||
      !std::isfinite(o.offset_s))
    throw MocapError("simulate_mocap_csv: an option is out of range");
  prng::Xoshiro256ss rng(o.seed);
  const double gscale = 65536.0 / static_cast<double>(prng::kGaussSigmaQ16);  // unit sigma
  auto uniform = [&] { return static_cast<double>(rng.next() >> 11) / 9007199254740992.0; };
  std::string out = "# simulated motion capture: offset " + num(o.offset_s) + " s, drift " +
                    num(o.drift) + ", noise " + num(1e3 * o.noise_m) + " mm, " + num(o.rate_hz) +
                    " Hz, seed " + std::to_string(o.seed) + "\nt_s,x_m,y_m,z_m,heading_rad\n";
  const double t0 = tt.front() - o.pad_s, t1 = tt.back() + o.pad_s;
  // Mocap sample k at mocap time k / rate; set time (t_m - offset) / (1 + drift).
  const auto k0 = static_cast<int64_t>(std::ceil((o.offset_s + (1 + o.drift) * t0) * o.rate_hz));
  const auto k1 = static_cast<int64_t>(std::floor((o.offset_s + (1 + o.drift) * t1) * o.rate_hz));
  size_t drop_left = 0;
  char buf[160];
  for (int64_t k = k0; k <= k1; ++k) {
    const double tm = static_cast<double>(k) / o.rate_hz;
    const double ts = (tm - o.offset_s) / (1 + o.drift);
    const double gx = gscale * rng.gauss_raw(), gy = gscale * rng.gauss_raw(),
                 gz = gscale * rng.gauss_raw();
    if (drop_left == 0 && uniform() < o.dropout_fraction / static_cast<double>(o.dropout_run))
      drop_left = o.dropout_run;
    if (drop_left > 0) {  // as Motive and Nexus write it: the time, empty pose fields
      --drop_left;
      std::snprintf(buf, sizeof buf, "%.6f,,,,\n", tm);
      out += buf;
      continue;
    }
    double x = 0, y = 0, h = 0;
    if (ts <= tt.front()) {
      x = tx.front(), y = ty.front(), h = th.front();
    } else if (ts >= tt.back()) {
      x = tx.back(), y = ty.back(), h = th.back();
    } else {
      const size_t j = sample_before(tt, ts);
      const double u = (ts - tt[j]) / (tt[j + 1] - tt[j]);
      x = tx[j] + u * (tx[j + 1] - tx[j]);
      y = ty[j] + u * (ty[j + 1] - ty[j]);
      h = th[j] + u * (th[j + 1] - th[j]);
    }
    std::snprintf(buf, sizeof buf, "%.6f,%.7f,%.7f,%.7f,%.7f\n", tm, x + o.noise_m * gx,
                  y + o.noise_m * gy, o.noise_m * gz, h);
    out += buf;
  }
  return out;
}

}  // namespace hc::sim
