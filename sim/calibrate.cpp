#include "sim/calibrate.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>

#include "dsp/estimator_ref.hpp"
#include "sim/firmware_setup.hpp"
#include "sim/input_file.hpp"
#include "sim/text_fields.hpp"
#include "sim/vector_set.hpp"

namespace hc::sim {

namespace {

const double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string num(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

// X^ - X and Y^ - Y of one point.
void point_error(const Eq1Coeffs& c, const CalPoint& p, double* ex, double* ey) {
  est::Ratios s;
  s.s_phi = p.s_phi;
  s.s_psi = p.s_psi;
  *ex = -p.z_m * est::eq1(c.phi, s) - p.x_m;
  *ey = -p.z_m * est::eq1(c.psi, s) - p.y_m;
}

}  // namespace

// -------------------------------------------------------------------------------------------
// Recorded CSV
// -------------------------------------------------------------------------------------------

CalInput parse_recorded_csv(const std::string& text, const std::string& origin,
                            std::optional<double> z_m_default) {
  if (z_m_default && !(std::isfinite(*z_m_default) && *z_m_default > 0)) {
    throw CalibrationError("--z-m " + num(*z_m_default) +
                           ": the LED height must be a finite number of metres > 0");
  }
  CalInput in;
  in.kind = "recorded-csv";
  std::vector<std::string> header;
  std::map<std::string, size_t> col;
  size_t c_sphi = 0, c_spsi = 0, c_x = 0, c_y = 0;
  std::optional<size_t> c_t, c_z, c_carrier;
  std::map<int, CalData> by_carrier;
  std::map<int, double> last_t;
  double z_sum = 0;
  size_t lineno = 0, pos = 0;
  while (pos < text.size()) {
    size_t nl = text.find('\n', pos);
    if (nl == std::string::npos) nl = text.size();
    std::string line = text.substr(pos, nl - pos);
    pos = nl + 1;
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (lineno == 1 && line.compare(0, 3, "\xEF\xBB\xBF") == 0) line.erase(0, 3);  // UTF-8 BOM
    const std::string t = trim_field(line);
    if (t.empty() || t[0] == '#') continue;
    const std::string where = origin + ":" + std::to_string(lineno);
    if (header.empty()) {
      header = split_fields(t);
      for (size_t i = 0; i < header.size(); ++i) {
        std::string& h = header[i];
        if (h.size() >= 2 && h.front() == '"' && h.back() == '"') h = h.substr(1, h.size() - 2);
        if (h.empty())
          throw CalibrationError(where + ": header field " + std::to_string(i + 1) +
                                 " is empty: every column needs a name");
        if (!col.emplace(h, i).second) {
          throw CalibrationError(where + ": column '" + h + "' appears twice in the header");
        }
      }
      std::string names;
      for (const auto& h : header) names += (names.empty() ? "" : ", ") + h;
      for (const char* req : {"s_phi", "s_psi", "x_m", "y_m"}) {
        if (!col.count(req)) {
          throw CalibrationError(where + ": missing column '" + std::string(req) +
                                 "' (the header names: " + names +
                                 "); required: s_phi, s_psi, x_m, y_m, optional: t_s, z_m, "
                                 "carrier (docs/calibration.md)");
        }
      }
      c_sphi = col["s_phi"];
      c_spsi = col["s_psi"];
      c_x = col["x_m"];
      c_y = col["y_m"];
      if (col.count("t_s")) c_t = col["t_s"];
      if (col.count("z_m")) c_z = col["z_m"];
      if (col.count("carrier")) c_carrier = col["carrier"];
      if (!c_z && !z_m_default) {
        throw CalibrationError(where +
                               ": there is no z_m column, so the LED height must be "
                               "given with --z-m METRES");
      }
      continue;
    }
    const std::vector<std::string> f = split_fields(t);
    if (f.size() != header.size()) {
      throw CalibrationError(where + ": " + std::to_string(f.size()) +
                             " field(s), the header has " + std::to_string(header.size()) +
                             ": every row needs every column");
    }
    auto value = [&](size_t c) {
      const auto v = parse_decimal(f[c]);
      const std::string at = where + ": column '" + header[c] + "': ";
      if (!v) throw CalibrationError(at + "'" + f[c] + "' is not a number");
      if (!std::isfinite(*v)) {
        throw CalibrationError(at + "'" + f[c] +
                               "' is not a finite number (NaN or infinity): remove the row "
                               "(e.g. frames where the motion capture lost the marker)");
      }
      return *v;
    };
    CalPoint p;
    p.s_phi = value(c_sphi);
    p.s_psi = value(c_spsi);
    for (size_t c : {c_sphi, c_spsi}) {
      if (std::fabs(value(c)) > 1.0) {
        throw CalibrationError(where + ": column '" + header[c] + "': " + f[c] +
                               " is outside [-1, 1]: a difference over sum cannot be (is the "
                               "column the ratio, not a raw Q2.29 integer?)");
      }
    }
    p.x_m = value(c_x);
    p.y_m = value(c_y);
    if (c_z) {
      p.z_m = value(*c_z);
      if (!(p.z_m > 0)) {
        throw CalibrationError(where + ": column 'z_m': " + f[*c_z] +
                               " is not > 0: z_m is the LED height above the sensor in metres");
      }
    } else {
      p.z_m = *z_m_default;
    }
    int carrier = 0;
    if (c_carrier) {
      const double k = value(*c_carrier);
      if (!(k >= 0 && k < fw::kCarriers && k == std::floor(k))) {
        throw CalibrationError(where + ": column 'carrier': " + f[*c_carrier] +
                               " is not a carrier number (0 or 1)");
      }
      carrier = static_cast<int>(k);
    }
    if (c_t) {
      const double ts = value(*c_t);
      const auto it = last_t.find(carrier);
      if (it != last_t.end() && ts < it->second) {
        throw CalibrationError(where + ": column 't_s': " + f[*c_t] +
                               " is earlier than the row before (" + num(it->second) +
                               "): rows must be in time order (the held-out split takes "
                               "contiguous blocks of time)");
      }
      last_t[carrier] = ts;
    }
    z_sum += p.z_m;
    CalData& d = by_carrier[carrier];
    d.carrier = carrier;
    d.points.push_back(p);
    ++in.rows;
  }
  if (header.empty()) {
    throw CalibrationError(origin +
                           ": no header line: the file needs a header naming the columns "
                           "s_phi, s_psi, x_m, y_m (docs/calibration.md)");
  }
  for (auto& kv : by_carrier) in.carriers.push_back(std::move(kv.second));
  const double z_m =
      z_m_default ? *z_m_default : (in.rows ? z_sum / static_cast<double>(in.rows) : 0);
  const double z_um = std::round(z_m * 1e6);
  if (in.rows > 0 || z_m_default) {
    if (!(z_um >= 1 && z_um <= 2147483647.0)) {
      throw CalibrationError(origin + ": Z = " + num(z_m) +
                             " m is outside the firmware's range (1 um .. 2147 m)");
    }
    in.z_um = static_cast<int32_t>(z_um);
  }
  return in;
}

// -------------------------------------------------------------------------------------------
// Vector set
// -------------------------------------------------------------------------------------------

CalInput calibration_input_from_vector_set(const vec::VectorSet& set) {
  const std::string where = set.dir();
  if (!set.has("frames") || !set.manifest().contains("firmware")) {
    throw CalibrationError(where +
                           ": the set has no frames stream or no manifest \"firmware\" "
                           "object (generated by an older build?): regenerate it with "
                           "`hypercube gen`");
  }
  const FirmwareSetup fws =
      firmware_setup_from_json(set.manifest()["firmware"], where + "/manifest.json firmware");
  const vec::Table frames = set.load("frames");
  const vec::Table truth = set.load("truth");
  const size_t t_frame = truth.col("frame"), t_x = truth.col("x_um"), t_y = truth.col("y_um"),
               t_h = truth.col("heading_urad");
  std::map<int64_t, size_t> truth_row;
  for (size_t r = 0; r < truth.rows(); ++r) truth_row[truth.at(r, t_frame)] = r;
  const size_t f_frame = frames.col("frame");
  CalInput in;
  in.kind = "vector-set";
  in.z_um = fws.config.z_um;
  in.rows = frames.rows();
  const double z_m = static_cast<double>(fws.config.z_um) * 1e-6;
  for (int k = 0; k < static_cast<int>(fw::kCarriers); ++k) {
    const size_t c_flags = frames.col("c" + std::to_string(k) + "_flags");
    const size_t c_sphi = frames.col("c" + std::to_string(k) + "_s_phi_q29");
    const size_t c_spsi = frames.col("c" + std::to_string(k) + "_s_psi_q29");
    const size_t c_xs = frames.col("c" + std::to_string(k) + "_xs_um");
    const size_t c_ys = frames.col("c" + std::to_string(k) + "_ys_um");
    CalData d;
    d.carrier = k;
    for (size_t r = 0; r < frames.rows(); ++r) {
      if (frames.at(r, c_flags) != 0) {
        ++d.excluded;
        continue;
      }
      const int64_t fr = frames.at(r, f_frame);
      const auto it = truth_row.find(fr);
      if (it == truth_row.end()) {
        throw CalibrationError(where + "/truth.csv has no row for frame " + std::to_string(fr) +
                               " of frames.csv: the set is inconsistent, regenerate it");
      }
      const size_t tr = it->second;
      // World offset (sensor minus LED) into the sensor frame: the inverse of Eq. 19's rotation.
      const double dx = static_cast<double>(truth.at(tr, t_x) - fws.led_xy_um[k][0]) * 1e-6;
      const double dy = static_cast<double>(truth.at(tr, t_y) - fws.led_xy_um[k][1]) * 1e-6;
      const double h = static_cast<double>(truth.at(tr, t_h)) * 1e-6;
      CalPoint p;
      p.s_phi = static_cast<double>(frames.at(r, c_sphi)) / static_cast<double>(fw::kRatioOne);
      p.s_psi = static_cast<double>(frames.at(r, c_spsi)) / static_cast<double>(fw::kRatioOne);
      p.x_m = std::cos(h) * dx + std::sin(h) * dy;
      p.y_m = -std::sin(h) * dx + std::cos(h) * dy;
      p.z_m = z_m;
      p.use_x_m = static_cast<double>(frames.at(r, c_xs)) * 1e-6;  // the set's calibration
      p.use_y_m = static_cast<double>(frames.at(r, c_ys)) * 1e-6;
      d.points.push_back(p);
    }
    in.carriers.push_back(std::move(d));
  }
  return in;
}

// -------------------------------------------------------------------------------------------
// Split and statistics
// -------------------------------------------------------------------------------------------

CalSplit holdout_split(size_t n, double fraction, size_t block_points) {
  if (!(fraction >= 0 && fraction < 1)) {
    throw CalibrationError("held-out fraction " + num(fraction) + " is outside [0, 1)");
  }
  if (block_points == 0) throw CalibrationError("held-out block size must be >= 1 point");
  CalSplit s;
  for (size_t i = 0; i < n; ++i) {
    const double j = static_cast<double>(i / block_points);
    const bool held = std::floor((j + 1) * fraction) > std::floor(j * fraction);
    (held ? s.held_out : s.train).push_back(i);
  }
  return s;
}

ErrorStats error_stats(const Eq1Coeffs& c, const std::vector<CalPoint>& pts,
                       const std::vector<size_t>& idx) {
  std::vector<double> exs(idx.size()), eys(idx.size());
  for (size_t k = 0; k < idx.size(); ++k) point_error(c, pts[idx[k]], &exs[k], &eys[k]);
  return error_stats_of(exs, eys);
}

ErrorStats error_stats_of(const std::vector<double>& exs, const std::vector<double>& eys) {
  ErrorStats s;
  s.points = exs.size();
  if (exs.empty()) {
    s.mean_m = s.sigma_x_m = s.sigma_y_m = s.rms_m = s.max_m = s.bias_x_m = s.bias_y_m = kNaN;
    return s;
  }
  double se = 0, se2 = 0, sx = 0, sy = 0, mx = 0;
  for (size_t k = 0; k < exs.size(); ++k) {
    const double ex = exs[k], ey = eys[k];
    const double e = std::hypot(ex, ey);
    se += e;
    se2 += e * e;
    sx += ex;
    sy += ey;
    mx = std::max(mx, e);
  }
  const double n = static_cast<double>(exs.size());
  s.mean_m = se / n;
  s.rms_m = std::sqrt(se2 / n);
  s.max_m = mx;
  s.bias_x_m = sx / n;
  s.bias_y_m = sy / n;
  if (exs.size() < 2) {
    s.sigma_x_m = s.sigma_y_m = kNaN;
  } else {
    double vx = 0, vy = 0;  // two-pass variance: no cancellation
    for (size_t k = 0; k < exs.size(); ++k) {
      vx += (exs[k] - s.bias_x_m) * (exs[k] - s.bias_x_m);
      vy += (eys[k] - s.bias_y_m) * (eys[k] - s.bias_y_m);
    }
    s.sigma_x_m = std::sqrt(vx / (n - 1));
    s.sigma_y_m = std::sqrt(vy / (n - 1));
  }
  return s;
}

double mean_euclidean_error(const Eq1Coeffs& c, const std::vector<CalPoint>& pts,
                            const std::vector<size_t>& idx) {
  double se = 0;
  for (size_t i : idx) {
    double ex = 0, ey = 0;
    point_error(c, pts[i], &ex, &ey);
    se += std::hypot(ex, ey);
  }
  return idx.empty() ? kNaN : se / static_cast<double>(idx.size());
}

// -------------------------------------------------------------------------------------------
// The fit
// -------------------------------------------------------------------------------------------

FitResult fit_mean_euclidean(const std::vector<CalPoint>& pts, const std::vector<size_t>& idx,
                             const FitOptions& o) {
  if (idx.size() < kMinCalibrationPoints) {
    throw CalibrationFitError(
        "only " + std::to_string(idx.size()) + " usable point(s) to fit: Eq. 1 needs at least " +
        std::to_string(kMinCalibrationPoints) + " (better hundreds spread over the working area)");
  }
  if (!(o.eps_m > 0) || !(o.rel_tol >= 0) || o.max_iterations < 0) {
    throw CalibrationError("fit options: eps_m must be > 0, rel_tol >= 0, max_iterations >= 0");
  }
  double lo[2] = {pts[idx[0]].x_m, pts[idx[0]].y_m}, hi[2] = {lo[0], lo[1]};
  for (size_t i : idx) {
    lo[0] = std::min(lo[0], pts[i].x_m);
    hi[0] = std::max(hi[0], pts[i].x_m);
    lo[1] = std::min(lo[1], pts[i].y_m);
    hi[1] = std::max(hi[1], pts[i].y_m);
  }
  if (hi[0] - lo[0] < kMinCalibrationSpanM || hi[1] - lo[1] < kMinCalibrationSpanM) {
    char b[160];
    std::snprintf(b, sizeof b, "%.1f mm in X and %.1f mm in Y", 1e3 * (hi[0] - lo[0]),
                  1e3 * (hi[1] - lo[1]));
    throw CalibrationFitError(std::string("the reference positions span only ") + b +
                              " (at least 10 mm each is needed): the sensor did not move over an "
                              "area; record while moving it over the working area");
  }
  std::vector<Eq1Sample> samples;
  samples.reserve(idx.size());
  for (size_t i : idx) {
    const CalPoint& p = pts[i];
    Eq1Sample s;
    s.s_phi = p.s_phi;
    s.s_psi = p.s_psi;
    s.r_phi = -p.x_m / p.z_m;
    s.r_psi = -p.y_m / p.z_m;
    samples.push_back(s);
  }
  FitResult r;
  try {
    r.least_squares = eq1_least_squares(samples);
  } catch (const Eq1FitError& e) {
    throw CalibrationFitError(e.what());
  }
  r.coeffs = r.least_squares;
  r.initial_mean_m = r.mean_m = mean_euclidean_error(r.coeffs, pts, idx);

  // Position-space rows: X^ - X = Z f.c_phi + X, so row i of the weighted problem is
  // sqrt(w_i) Z_i f_i with right-hand side -sqrt(w_i) (X_i, Y_i); one QR serves both axes.
  const Eigen::Index n = static_cast<Eigen::Index>(idx.size());
  Eigen::MatrixXd a(n, 5), rhs(n, 2);
  Eq1Coeffs cur = r.coeffs;
  double j_prev = r.mean_m;
  for (int it = 1; it <= o.max_iterations; ++it) {
    if (j_prev == 0) {
      r.converged = true;
      break;
    }
    for (Eigen::Index k = 0; k < n; ++k) {
      const CalPoint& p = pts[idx[static_cast<size_t>(k)]];
      double ex = 0, ey = 0;
      point_error(cur, p, &ex, &ey);
      const double sw = 1.0 / std::sqrt(std::max(std::hypot(ex, ey), o.eps_m));
      const auto f = eq1_features(p.s_phi, p.s_psi);
      for (Eigen::Index c = 0; c < 5; ++c) a(k, c) = sw * p.z_m * f[static_cast<size_t>(c)];
      rhs(k, 0) = -sw * p.x_m;
      rhs(k, 1) = -sw * p.y_m;
    }
    const Eigen::MatrixXd sol = a.colPivHouseholderQr().solve(rhs);
    const double phi[5] = {sol(0, 0), sol(1, 0), sol(2, 0), sol(3, 0), sol(4, 0)};
    const double psi[5] = {sol(0, 1), sol(1, 1), sol(2, 1), sol(3, 1), sol(4, 1)};
    cur.phi = {phi[0], phi[1], phi[2], phi[3], phi[4]};
    cur.psi = {psi[0], psi[1], psi[2], psi[3], psi[4]};
    const double j = mean_euclidean_error(cur, pts, idx);
    r.iterations = it;
    if (!std::isfinite(j)) break;  // cannot happen with rank 5 and finite data; keep the best
    if (j < r.mean_m) {
      r.mean_m = j;
      r.coeffs = cur;
    }
    if (o.progress) o.progress(it, j);
    // J itself may rise by at most eps/2 per point (the step minimises the smoothed J), which
    // ends the loop as well.
    if (j_prev - j < o.rel_tol * j_prev) {
      r.converged = true;
      break;
    }
    j_prev = j;
  }
  return r;
}

CarrierCalibrationFit calibrate_carrier(const CalData& d, int32_t z_um, double holdout_fraction,
                                        size_t block_points, const FitOptions& o) {
  if (d.carrier < 0 || d.carrier >= fw::kCarriers) {
    throw CalibrationError("carrier " + std::to_string(d.carrier) + " does not exist (0 or 1)");
  }
  const CalSplit split = holdout_split(d.points.size(), holdout_fraction, block_points);
  CarrierCalibrationFit out;
  out.carrier = d.carrier;
  out.excluded = d.excluded;
  FitResult fit;
  try {
    fit = fit_mean_euclidean(d.points, split.train, o);
  } catch (const CalibrationFitError& e) {
    throw CalibrationFitError("carrier " + std::to_string(d.carrier) + " (" +
                              std::to_string(d.points.size()) + " points, " +
                              std::to_string(split.train.size()) + " for training): " + e.what());
  }
  out.coeffs = fit.coeffs;
  out.iterations = fit.iterations;
  out.converged = fit.converged;
  out.train = error_stats(fit.coeffs, d.points, split.train);
  out.held_out = error_stats(fit.coeffs, d.points, split.held_out);
  out.ls_train = error_stats(fit.least_squares, d.points, split.train);
  out.ls_held_out = error_stats(fit.least_squares, d.points, split.held_out);
  out.q24 = coeffs_to_q24(fit.coeffs, d.carrier);
  const std::string refusal = calibration_refusal(out.q24, d.carrier, z_um);
  if (!refusal.empty()) {
    throw CalibrationFitError("carrier " + std::to_string(d.carrier) +
                              ": the firmware would refuse this calibration: " + refusal);
  }
  return out;
}

}  // namespace hc::sim
