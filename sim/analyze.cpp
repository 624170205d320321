#include "sim/analyze.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <numbers>
#include <numeric>
#include <sstream>

#include "sim/text_fields.hpp"

namespace hc::sim {

namespace {

const double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string fmt_g(double v) {
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

// A decimal number (optional sign, digits, fraction, exponent) or NaN/inf (reported as such).
// Returns false when the field is not a number at all.
bool parse_number(const std::string& s, double* out) {
  if (s.empty()) return false;
  const char* b = s.data();
  const char* e = s.data() + s.size();
  if (*b == '+') ++b;  // from_chars accepts '-' but not '+'
  const auto res = std::from_chars(b, e, *out);
  return res.ec == std::errc() && res.ptr == e;
}

// A spread this small against the values' magnitude is double rounding, not data (e.g. the
// residuals of estimate = truth + constant offset differ in their last bits): treated as zero
// so a constant residual has no autocorrelation and one histogram bin.
bool negligible(double spread, double scale) {
  return !(spread > 1e-9 * scale);
}

}  // namespace

std::string flag_name(unsigned bit) {
  static const char* const kNames[] = {"weak",     "unlocked",  "saturated",
                                       "zero_sum", "bad_count", "overflow"};
  if (bit < 6) return kNames[bit];
  return "bit" + std::to_string(bit);
}

// ------------------------------------------------------------------------------------------------
// Inputs
// ------------------------------------------------------------------------------------------------

Track vector_set_track(const vec::Table& frames, const vec::Table& truth, const FirmwareSetup& fw,
                       int carrier) {
  if (carrier < 0 || carrier >= static_cast<int>(fw::kCarriers))
    throw AnalyzeError("carrier " + std::to_string(carrier) +
                       " does not exist (carriers are 0 and " + std::to_string(fw::kCarriers - 1) +
                       ")");
  if (frames.rows() != truth.rows())
    throw AnalyzeError("frames.csv has " + std::to_string(frames.rows()) + " rows but truth.csv " +
                       std::to_string(truth.rows()) +
                       ": the set is inconsistent; regenerate it with `hypercube gen`");
  const std::string c = "c" + std::to_string(carrier) + "_";
  const size_t f_frame = frames.col("frame"), f_flags = frames.col(c + "flags"),
               f_x = frames.col(c + "x_um"), f_y = frames.col(c + "y_um");
  const size_t t_frame = truth.col("frame"), t_t = truth.col("t_us"), t_x = truth.col("x_um"),
               t_y = truth.col("y_um");
  Track t;
  t.name = "carrier" + std::to_string(carrier);
  t.carrier = carrier;
  t.samples = frames.rows();
  const double led_x = static_cast<double>(fw.led_xy_um[carrier][0]);
  const double led_y = static_cast<double>(fw.led_xy_um[carrier][1]);
  std::vector<double> all_t;
  all_t.reserve(frames.rows());
  for (size_t r = 0; r < frames.rows(); ++r) {
    const int64_t frame = frames.at(r, f_frame);
    if (truth.at(r, t_frame) != frame)
      throw AnalyzeError("frames.csv row " + std::to_string(r + 1) + " is frame " +
                         std::to_string(frame) + " but truth.csv row " + std::to_string(r + 1) +
                         " is frame " + std::to_string(truth.at(r, t_frame)) +
                         ": the set is inconsistent; regenerate it with `hypercube gen`");
    const double t_us = static_cast<double>(truth.at(r, t_t));
    const double ts = t_us / 1e6;
    all_t.push_back(t_us);
    const int64_t flags = frames.at(r, f_flags);
    if (flags != 0) {
      ++t.excluded;
      for (unsigned b = 0; b < 63; ++b)
        if ((flags >> b) & 1) ++t.excluded_by[flag_name(b)];
      continue;
    }
    t.index.push_back(frame);
    t.t_s.push_back(ts);
    t.x_m.push_back((led_x + static_cast<double>(frames.at(r, f_x))) * 1e-6);
    t.y_m.push_back((led_y + static_cast<double>(frames.at(r, f_y))) * 1e-6);
    t.x_ref_m.push_back(static_cast<double>(truth.at(r, t_x)) * 1e-6);
    t.y_ref_m.push_back(static_cast<double>(truth.at(r, t_y)) * 1e-6);
  }
  t.dt_s = median_step(all_t) / 1e6;  // integer microseconds: the step is exact
  return t;
}

Track parse_recorded_run(const std::string& text, const std::string& origin,
                         std::vector<std::string>* ignored) {
  static const char* const kRequired[] = {"t_s", "x_m", "y_m", "x_ref_m", "y_ref_m"};
  const std::string expected = "t_s,x_m,y_m,x_ref_m,y_ref_m[,valid]";
  Track t;
  t.name = "run";
  std::map<std::string, size_t> col;  // column name -> field index
  std::vector<std::string> header;
  size_t header_line = 0;
  std::vector<double> all_t;
  size_t line_no = 0;
  int64_t row = 0;
  std::istringstream in(text);
  for (std::string raw; std::getline(in, raw);) {
    ++line_no;
    const std::string line = trim_field(raw);
    if (line.empty() || line[0] == '#') continue;
    const std::string where = origin + ":" + std::to_string(line_no);
    std::vector<std::string> f = split_fields(line);
    if (header.empty()) {
      header = f;
      header_line = line_no;
      for (size_t i = 0; i < f.size(); ++i) {
        if (f[i].empty())
          throw AnalyzeError(where + ": header column " + std::to_string(i + 1) +
                             " has no name (expected " + expected + ")");
        if (!col.emplace(f[i], i).second)
          throw AnalyzeError(where + ": header names column '" + f[i] +
                             "' twice; keep one of them");
      }
      for (const char* name : kRequired) {
        if (!col.count(name)) {
          std::string has;
          for (const auto& h : f) has += (has.empty() ? "" : ",") + h;
          throw AnalyzeError(where + ": header lacks column '" + std::string(name) + "' (has " +
                             has + "; a recorded run needs " + expected + ")");
        }
      }
      if (ignored) {
        for (const auto& h : f) {
          bool known = h == "valid";
          for (const char* name : kRequired) known = known || h == name;
          if (!known) ignored->push_back(h);
        }
      }
      continue;
    }
    if (f.size() != header.size())
      throw AnalyzeError(where + ": " + std::to_string(f.size()) +
                         " fields, but the header (line " + std::to_string(header_line) + ") has " +
                         std::to_string(header.size()) + "; every row needs one value per column");
    auto field = [&](const std::string& name) -> double {
      const size_t i = col.at(name);
      const std::string at = where + ": column " + std::to_string(i + 1) + " '" + name + "': ";
      double v = 0;
      if (!parse_number(f[i], &v))
        throw AnalyzeError(
            at + (f[i].empty() ? std::string("empty field") : "'" + f[i] + "' is not a number"));
      if (!std::isfinite(v))
        throw AnalyzeError(at + "'" + f[i] +
                           "' is not a finite number; write a number (a row without an estimate "
                           "keeps numbers and sets valid=0)");
      return v;
    };
    const double ts = field("t_s");
    const double x = field("x_m"), y = field("y_m"), xr = field("x_ref_m"), yr = field("y_ref_m");
    bool valid = true;
    if (col.count("valid")) {
      const double v = field("valid");
      if (v != 0 && v != 1)
        throw AnalyzeError(where + ": column " + std::to_string(col.at("valid") + 1) +
                           " 'valid': '" + f[col.at("valid")] + "' must be 0 or 1");
      valid = v == 1;
    }
    if (!all_t.empty() && !(ts > all_t.back()))
      throw AnalyzeError(where + ": column " + std::to_string(col.at("t_s") + 1) +
                         " 't_s': " + fmt_g(ts) + " is not after the previous row's " +
                         fmt_g(all_t.back()) + "; rows must be in strictly increasing time");
    all_t.push_back(ts);
    ++t.samples;
    if (!valid) {
      ++t.excluded;
      ++t.excluded_by["valid=0"];
    } else {
      t.index.push_back(row);
      t.t_s.push_back(ts);
      t.x_m.push_back(x);
      t.y_m.push_back(y);
      t.x_ref_m.push_back(xr);
      t.y_ref_m.push_back(yr);
    }
    ++row;
  }
  if (header.empty())
    throw AnalyzeError(origin +
                       ": no header row (an empty file or only comments); a recorded run "
                       "starts with the header " +
                       expected);
  if (t.used() < 2)
    throw AnalyzeError(origin + ": " + std::to_string(t.used()) + " valid row" +
                       (t.used() == 1 ? "" : "s") + " of " + std::to_string(t.samples) +
                       "; the statistics need at least 2 (rows with valid=1)");
  t.dt_s = median_step(all_t);
  return t;
}

// ------------------------------------------------------------------------------------------------
// Statistics
// ------------------------------------------------------------------------------------------------

double mean(const std::vector<double>& v) {
  if (v.empty()) return kNaN;
  double s = 0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

double sample_std(const std::vector<double>& v) {
  if (v.size() < 2) return kNaN;
  const double m = mean(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / static_cast<double>(v.size() - 1));
}

double rms(const std::vector<double>& v) {
  if (v.empty()) return kNaN;
  double s = 0;
  for (double x : v) s += x * x;
  return std::sqrt(s / static_cast<double>(v.size()));
}

double percentile_nearest_rank(std::vector<double> v, double p) {
  if (v.empty() || !(p >= 0 && p <= 100)) return kNaN;
  std::sort(v.begin(), v.end());
  // p N / 100 with the product first: exact for integer p and N (no 0.95 * 20 = 18.999...).
  const double rank = std::ceil(p * static_cast<double>(v.size()) / 100.0);
  const size_t r = rank < 1 ? 1 : static_cast<size_t>(rank);
  return v[std::min(r, v.size()) - 1];
}

double median_step(const std::vector<double>& t) {
  if (t.size() < 2) return 0;
  std::vector<double> d(t.size() - 1);
  for (size_t i = 1; i < t.size(); ++i) d[i - 1] = t[i] - t[i - 1];
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  return d[d.size() / 2];
}

Autocorrelation autocorrelation(const std::vector<double>& values,
                                const std::vector<int64_t>& index, size_t max_lag, double dt_s) {
  Autocorrelation a;
  const size_t n = values.size();
  if (n == 0) return a;
  a.band95 = 1.96 / std::sqrt(static_cast<double>(n));
  const double m = mean(values);
  // Dense grid over the index span: holes (excluded samples) have used = 0.
  const int64_t span = index.back() - index.front();
  const size_t len = static_cast<size_t>(span) + 1;
  std::vector<double> d(len, 0.0);
  std::vector<unsigned char> used(len, 0);
  double s0 = 0, scale = 0;
  for (size_t i = 0; i < n; ++i) {
    scale = std::max(scale, std::abs(values[i]));
    const size_t g = static_cast<size_t>(index[i] - index.front());
    d[g] = values[i] - m;
    used[g] = 1;
    s0 += d[g] * d[g];
  }
  const size_t k_max = std::min(max_lag, len - 1);
  for (size_t k = 0; k <= k_max; ++k) a.lag_s.push_back(static_cast<double>(k) * dt_s);
  // Constant residuals: no fluctuation to correlate.
  if (negligible(std::sqrt(s0 / static_cast<double>(n)), scale)) return a;
  a.r.resize(k_max + 1);
  for (size_t k = 0; k <= k_max; ++k) {
    double s = 0;
    for (size_t g = 0; g + k < len; ++g)
      if (used[g] && used[g + k]) s += d[g] * d[g + k];
    a.r[k] = s / s0;
    if (!a.correlation_lag && a.r[k] < std::exp(-1.0)) {
      a.correlation_lag = k;
      a.correlation_time_s = static_cast<double>(k) * dt_s;
    }
  }
  return a;
}

Histogram histogram(const std::vector<double>& values, double mu, double sigma, size_t bins) {
  Histogram h;
  if (values.empty()) return h;
  const auto [mn_it, mx_it] = std::minmax_element(values.begin(), values.end());
  const double mn = *mn_it, mx = *mx_it;
  const double n = static_cast<double>(values.size());
  if (negligible(mx - mn, std::max(std::abs(mn), std::abs(mx)))) {
    h.width = 1e-6;
    h.lo = mn - h.width / 2;
    h.counts.assign(1, values.size());
  } else {
    if (bins == 0) {
      const double iqr = percentile_nearest_rank(values, 75) - percentile_nearest_rank(values, 25);
      const double fd = 2 * iqr / std::cbrt(n);
      const double b = fd > 0 ? std::ceil((mx - mn) / fd) : 5.0;
      bins = static_cast<size_t>(std::clamp(b, 5.0, 100.0));
    }
    h.lo = mn;
    h.width = (mx - mn) / static_cast<double>(bins);
    h.counts.assign(bins, 0);
    for (double v : values) {
      const double pos = std::floor((v - mn) / h.width);
      const size_t i = std::min(bins - 1, static_cast<size_t>(std::max(0.0, pos)));
      ++h.counts[i];
    }
  }
  h.gaussian.resize(h.counts.size(), 0.0);
  if (sigma > 0) {
    const double k = n * h.width / (sigma * std::sqrt(2 * std::numbers::pi));
    for (size_t i = 0; i < h.counts.size(); ++i) {
      const double z = (h.centre(i) - mu) / sigma;
      h.gaussian[i] = k * std::exp(-0.5 * z * z);
    }
  }
  return h;
}

namespace {

AxisStats axis_stats(const std::vector<double>& e) {
  AxisStats a;
  a.bias = mean(e);
  a.sigma = sample_std(e);
  a.rms = rms(e);
  const auto [mn, mx] = std::minmax_element(e.begin(), e.end());
  a.min = *mn;
  a.max = *mx;
  return a;
}

}  // namespace

TrackStats analyze_track(const Track& t, const AnalyzeOptions& o) {
  TrackStats s;
  s.n = t.used();
  if (s.n < 2)
    throw AnalyzeError(t.name + ": " + std::to_string(s.n) +
                       " usable samples; the statistics need at least 2");
  s.ex.resize(s.n);
  s.ey.resize(s.n);
  s.e.resize(s.n);
  double sq = 0;
  for (size_t i = 0; i < s.n; ++i) {
    s.ex[i] = t.x_m[i] - t.x_ref_m[i];
    s.ey[i] = t.y_m[i] - t.y_ref_m[i];
    s.e[i] = std::hypot(s.ex[i], s.ey[i]);
    sq += s.ex[i] * s.ex[i] + s.ey[i] * s.ey[i];
  }
  s.x = axis_stats(s.ex);
  s.y = axis_stats(s.ey);
  s.mean_error = mean(s.e);
  s.rms_error = std::sqrt(sq / static_cast<double>(s.n));
  s.median_error = percentile_nearest_rank(s.e, 50);
  s.p95_error = percentile_nearest_rank(s.e, 95);
  s.max_error = *std::max_element(s.e.begin(), s.e.end());
  const size_t max_lag =
      t.dt_s > 0 ? static_cast<size_t>(std::llround(std::max(0.0, o.max_lag_s) / t.dt_s)) : 0;
  s.acf_x = autocorrelation(s.ex, t.index, max_lag, t.dt_s);
  s.acf_y = autocorrelation(s.ey, t.index, max_lag, t.dt_s);
  s.hist_x = histogram(s.ex, s.x.bias, s.x.sigma, o.histogram_bins);
  s.hist_y = histogram(s.ey, s.y.bias, s.y.sigma, o.histogram_bins);
  return s;
}

Analysis analyze_vector_set(const vec::Table& frames, const vec::Table& truth,
                            const FirmwareSetup& fw, int carrier, const AnalyzeOptions& o,
                            const std::string& source) {
  Analysis a;
  a.kind = "vector_set";
  a.source = source;
  a.calibration = fw.calibration_source;
  a.options = o;
  auto describe = [](const Track& t) {
    std::string why;
    for (const auto& [name, count] : t.excluded_by)
      why += (why.empty() ? "" : ", ") + name + " " + std::to_string(count);
    return std::to_string(t.used()) + " of " + std::to_string(t.samples) +
           " frames with flags == 0" + (why.empty() ? "" : " (excluded: " + why + ")");
  };
  std::vector<int> carriers;
  if (carrier >= 0) {
    carriers.push_back(carrier);
  } else {
    for (int k = 0; k < static_cast<int>(fw::kCarriers); ++k) carriers.push_back(k);
  }
  std::string why_none;
  for (int k : carriers) {
    Track t = vector_set_track(frames, truth, fw, k);
    if (t.used() < 2) {
      if (carrier >= 0)
        throw AnalyzeError(source + ": carrier " + std::to_string(k) + " has " + describe(t) +
                           "; the statistics need at least 2 (try another --carrier)");
      why_none += "; carrier " + std::to_string(k) + ": " + describe(t);
      a.skipped.push_back(std::move(t));
      continue;
    }
    a.stats.push_back(analyze_track(t, o));
    a.tracks.push_back(std::move(t));
  }
  if (a.tracks.empty())
    throw AnalyzeError(source + ": no carrier has 2 usable frames" + why_none +
                       "; nothing to analyse");
  return a;
}

Analysis analyze_recorded_run(const std::string& text, const std::string& origin,
                              const AnalyzeOptions& o) {
  Analysis a;
  a.kind = "recorded_run";
  a.source = origin;
  a.options = o;
  std::vector<std::string> ignored;
  Track t = parse_recorded_run(text, origin, &ignored);
  for (const auto& c : ignored) a.notes.push_back("column '" + c + "' ignored");
  a.stats.push_back(analyze_track(t, o));
  a.tracks.push_back(std::move(t));
  return a;
}

// ------------------------------------------------------------------------------------------------
// Summary
// ------------------------------------------------------------------------------------------------

namespace {

const double kMm = 1e3;

// JSON number rounded to 1 nm (in mm: 6 decimals) so the file does not carry 17 noise digits.
nlohmann::json mm(double v_m) {
  if (!std::isfinite(v_m)) return nullptr;
  return std::round(v_m * kMm * 1e6) / 1e6;
}

nlohmann::json axis_json(const AxisStats& a) {
  return {{"bias_mm", mm(a.bias)},
          {"sigma_mm", mm(a.sigma)},
          {"rms_mm", mm(a.rms)},
          {"min_mm", mm(a.min)},
          {"max_mm", mm(a.max)}};
}

nlohmann::json acf_json(const Autocorrelation& c) {
  nlohmann::json r = nlohmann::json::array();
  for (double v : c.r) r.push_back(std::round(v * 1e6) / 1e6);
  nlohmann::json j = {{"r", r}};
  j["correlation_lag"] = c.correlation_lag ? nlohmann::json(*c.correlation_lag) : nullptr;
  j["correlation_time_s"] = c.correlation_time_s
                                ? nlohmann::json(std::round(*c.correlation_time_s * 1e9) / 1e9)
                                : nlohmann::json(nullptr);
  j["r_lag1"] = c.r.size() > 1 ? nlohmann::json(std::round(c.r[1] * 1e6) / 1e6) : nullptr;
  return j;
}

nlohmann::json hist_json(const Histogram& h) {
  nlohmann::json g = nlohmann::json::array();
  for (double v : h.gaussian) g.push_back(std::round(v * 1e3) / 1e3);
  return {{"lo_mm", mm(h.lo)}, {"width_mm", mm(h.width)}, {"counts", h.counts}, {"gaussian", g}};
}

}  // namespace

nlohmann::json summary_json(const Analysis& a) {
  nlohmann::json j;
  j["format"] = "hypercube-analyze";
  j["format_version"] = 1;
  j["definitions"] = {
      {"units", "mm (errors), s (time, lags)"},
      {"residual", "estimate - truth per axis; error = hypot(ex, ey)"},
      {"sigma", "sample standard deviation about the mean (N - 1)"},
      {"rms", "per axis sqrt(mean e^2) about zero (includes the bias); error.rms_mm 2-D"},
      {"percentile", "nearest rank: sorted[ceil(p N / 100) - 1]"},
      {"autocorrelation",
       "r(k) = sum d_i d_(i+k) / sum d_i^2, d = e - bias, pairs on the sample grid, biased (1/N) "
       "estimator; band95 = 1.96 / sqrt(N)"},
      {"correlation_time", "first lag with r(k) < 1/e"},
      {"histogram",
       "equal-width bins from lo_mm; gaussian = N width pdf(centre) of N(bias, sigma)"}};
  nlohmann::json in = {{"kind", a.kind}, {"source", a.source}};
  if (a.kind == "vector_set") {
    in["scenario"] = a.scenario;
    in["calibration"] = a.calibration;
    in["frames_recomputed"] = a.recomputed;
  }
  in["notes"] = a.notes;
  j["input"] = in;
  j["options"] = {{"max_lag_s", a.options.max_lag_s}, {"histogram_bins", a.options.histogram_bins}};
  auto counts = [](const Track& t) {
    nlohmann::json j2 = {{"name", t.name},
                         {"samples", t.samples},
                         {"used", t.used()},
                         {"excluded", t.excluded},
                         {"excluded_by", nlohmann::json::object()}};
    if (t.carrier >= 0) j2["carrier"] = t.carrier;
    for (const auto& [name, count] : t.excluded_by) j2["excluded_by"][name] = count;
    return j2;
  };
  j["tracks"] = nlohmann::json::array();
  for (size_t i = 0; i < a.tracks.size(); ++i) {
    const Track& t = a.tracks[i];
    const TrackStats& s = a.stats[i];
    nlohmann::json tj = counts(t);
    // Times rounded to 1 ns: the inputs' resolution is 1 us (vector set) or a CSV's decimals.
    tj["dt_s"] = std::round(t.dt_s * 1e9) / 1e9;
    tj["duration_s"] = std::round((t.t_s.back() - t.t_s.front()) * 1e9) / 1e9;
    tj["x"] = axis_json(s.x);
    tj["y"] = axis_json(s.y);
    tj["error"] = {{"mean_mm", mm(s.mean_error)},
                   {"rms_mm", mm(s.rms_error)},
                   {"median_mm", mm(s.median_error)},
                   {"p95_mm", mm(s.p95_error)},
                   {"max_mm", mm(s.max_error)}};
    tj["autocorrelation"] = {
        {"lags", s.acf_x.lag_s.size()},
        {"max_lag_s", s.acf_x.lag_s.empty() ? 0.0 : std::round(s.acf_x.lag_s.back() * 1e9) / 1e9},
        {"band95", s.acf_x.band95},
        {"x", acf_json(s.acf_x)},
        {"y", acf_json(s.acf_y)}};
    tj["histograms"] = {{"x", hist_json(s.hist_x)}, {"y", hist_json(s.hist_y)}};
    j["tracks"].push_back(tj);
  }
  j["skipped"] = nlohmann::json::array();
  for (const Track& t : a.skipped) j["skipped"].push_back(counts(t));
  return j;
}

}  // namespace hc::sim
