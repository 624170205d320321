#include "sim/budget.hpp"

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <stdexcept>

#include "dsp/estimator_ref.hpp"
#include "sim/analyze.hpp"
#include "sim/frames.hpp"
#include "sim/scenario.hpp"
#include "sim/vector_set.hpp"
#include "sim/world.hpp"

namespace hc::sim {

namespace {

// Per-frame world position estimates of one carrier; valid[i] false where unusable.
struct Positions {
  std::vector<double> x, y;
  std::vector<bool> valid;
};

struct Run {
  Scenario scenario;
  FirmwareSetup fw;
  vec::Table frames, truth, lockin, adc;
};

Run run_variant(const std::string& path, const std::vector<std::string>& overrides,
                const std::string& dir) {
  Run r;
  r.scenario = load_scenario(path, overrides);
  generate_vector_set(r.scenario, dir, true);
  const vec::VectorSet vs(dir);
  r.fw = firmware_setup_from_json(vs.manifest().at("firmware"), "manifest.firmware");
  r.frames = vs.load("frames");
  r.truth = vs.load("truth");
  r.lockin = vs.load("lockin");
  r.adc = vs.load("adc");
  std::filesystem::remove_all(dir);
  return r;
}

// The firmware core's positions (frames.csv rows), world frame.
Positions core_positions(const std::vector<std::vector<int64_t>>& rows, const FirmwareSetup& fw,
                         int k) {
  Positions p;
  const size_t cf = frames_col(k, "flags"), cx = frames_col(k, "x_um"), cy = frames_col(k, "y_um");
  for (const auto& row : rows) {
    p.valid.push_back(row[cf] == 0);
    p.x.push_back(static_cast<double>(fw.led_xy_um[k][0] + row[cx]) * 1e-6);
    p.y.push_back(static_cast<double>(fw.led_xy_um[k][1] + row[cy]) * 1e-6);
  }
  return p;
}

std::vector<std::vector<int64_t>> rows_of(const vec::Table& t) {
  std::vector<std::vector<int64_t>> rows(t.rows());
  for (size_t r = 0; r < t.rows(); ++r) {
    for (size_t c = 0; c < t.columns.size(); ++c) rows[r].push_back(t.at(r, c));
  }
  return rows;
}

est::EstimatorRefConfig ref_config(const fw::PipelineConfig& c, int k) {
  est::EstimatorRefConfig e;
  const fw::AxisCoeffs* ax[2] = {&c.cal[k].phi, &c.cal[k].psi};
  est::AxisCoeffsRef* out[2] = {&e.phi, &e.psi};
  for (int i = 0; i < 2; ++i) {
    out[i]->a1 = est::coeff_from_q24(ax[i]->a1);
    out[i]->a2 = est::coeff_from_q24(ax[i]->a2);
    out[i]->a3 = est::coeff_from_q24(ax[i]->a3);
    out[i]->a4 = est::coeff_from_q24(ax[i]->a4);
    out[i]->b = est::coeff_from_q24(ax[i]->b);
  }
  e.z_um = c.z_um;
  return e;
}

// Eq. 1 in double on three per-frame channel values (sums of voltages, or photocurrents).
void add_estimate(Positions& p, const Run& r, int k, size_t frame, double sl, double sr, double sm,
                  bool valid) {
  const double heading = est::heading_rad_from_turns(
      static_cast<uint32_t>(r.frames.at(frame, r.frames.col("heading_turns"))));
  const est::EstimateRef e = est::estimate(ref_config(r.fw.config, k), sl, sr, sm, heading);
  p.valid.push_back(valid);
  p.x.push_back((static_cast<double>(r.fw.led_xy_um[k][0]) + e.x_um) * 1e-6);
  p.y.push_back((static_cast<double>(r.fw.led_xy_um[k][1]) + e.y_um) * 1e-6);
}

// Eq. 1 on the frame's lock-in voltages (the ADC's input at the same instants, unquantized).
Positions voltage_positions(const Run& r, int k) {
  Positions p;
  const size_t lf = r.lockin.col("frame"), lc = r.lockin.col("channel"), lv = r.lockin.col("v_q27");
  const size_t cf = frames_col(k, "flags");
  size_t i = 0;
  for (size_t f = 0; f < r.frames.rows(); ++f) {
    double s[3] = {0, 0, 0};
    for (; i < r.lockin.rows() && r.lockin.at(i, lf) == static_cast<int64_t>(f); ++i) {
      const int64_t ch = r.lockin.at(i, lc);
      if (ch / kNumPhotodiodes == k) s[ch % kNumPhotodiodes] += double(r.lockin.at(i, lv));
    }
    add_estimate(p, r, k, f, s[0], s[1], s[2], r.frames.at(f, cf) == 0);
  }
  return p;
}

// Eq. 1 on the exact photocurrents at the frame's centre (no chain at all); with `inversion`,
// the exact inversion of difference over sum for cosine sensitivity instead of Eq. 1.
Positions exact_positions(const Run& r, int k, bool inversion = false) {
  Positions p;
  const World w(r.scenario.world, r.scenario.duration_s);
  const size_t cf = frames_col(k, "flags");
  for (size_t f = 0; f < r.frames.rows(); ++f) {
    const Pose pose = w.pose_at((static_cast<double>(f) + 0.5) / 100.0);
    const auto i = led_photocurrents(pose, r.scenario.world.led[k], r.scenario.world.sensor);
    if (!inversion) {
      add_estimate(p, r, k, f, i[0], i[1], i[2], r.frames.at(f, cf) == 0);
      continue;
    }
    const est::Ratios off = est::offset_ratios_from_direction(
        est::direction_from_ratios(est::ratios_from_sums(i[0], i[1], i[2])));
    double x = 0, y = 0;
    est::rotate(-off.s_phi * r.fw.config.z_um, -off.s_psi * r.fw.config.z_um, pose.yaw, &x, &y);
    p.valid.push_back(r.frames.at(f, cf) == 0);
    p.x.push_back((static_cast<double>(r.fw.led_xy_um[k][0]) + x) * 1e-6);
    p.y.push_back((static_cast<double>(r.fw.led_xy_um[k][1]) + y) * 1e-6);
  }
  return p;
}

Positions truth_positions(const Run& r) {
  Positions p;
  const size_t cx = r.truth.col("x_um"), cy = r.truth.col("y_um");
  for (size_t f = 0; f < r.truth.rows(); ++f) {
    p.valid.push_back(true);
    p.x.push_back(double(r.truth.at(f, cx)) * 1e-6);
    p.y.push_back(double(r.truth.at(f, cy)) * 1e-6);
  }
  return p;
}

BudgetTerm paired(const std::string& source, const std::string& method, const Positions& a,
                  const Positions& b) {
  BudgetTerm t;
  t.source = source;
  t.method = method;
  std::vector<double> dx, dy;
  const size_t n = std::min(a.x.size(), b.x.size());
  for (size_t i = 0; i < n; ++i) {
    if (!a.valid[i] || !b.valid[i]) continue;
    dx.push_back(a.x[i] - b.x[i]);
    dy.push_back(a.y[i] - b.y[i]);
  }
  t.frames = dx.size();
  if (dx.size() < 2) {
    throw std::runtime_error("budget: " + source + ": fewer than 2 frames usable in both runs");
  }
  t.sigma_x_m = sample_std(dx);
  t.sigma_y_m = sample_std(dy);
  return t;
}

BudgetTerm off_term(const std::string& source, const std::string& why) {
  BudgetTerm t;
  t.source = source;
  t.method = why;
  return t;
}

}  // namespace

const BudgetTerm& BudgetReport::term(const std::string& source) const {
  for (const auto& t : terms) {
    if (t.source == source) return t;
  }
  throw std::out_of_range("budget has no term '" + source + "'");
}

BudgetReport error_budget(const std::string& path, const BudgetOptions& o,
                          const Progress& progress) {
  const Scenario base = load_scenario(path, o.overrides);
  const int k = o.carrier;
  if (k < 0 || k >= kNumCarriers || !base.world.led[k].lit) {
    throw ScenarioError(path + ": carrier " + std::to_string(k) +
                        " has no lit LED in this scenario (--carrier)");
  }
  const int other = 1 - k;
  const bool two_leds = base.world.led[other].lit;
  const bool ambient_on = base.world.ambient.dc_a > 0 || base.world.ambient.flicker.depth_q15 > 0 ||
                          base.world.ambient.ballast.depth_q15 > 0 ||
                          base.world.ambient.pwm.depth_q15 > 0;
  const bool adc_noise = base.chain.adc.noise_lsb > 0;
  const VibrationParams& v = base.world.vibration;
  const bool vibration = v.roll_amp_deg > 0 || v.pitch_amp_deg > 0 || v.jitter_deg > 0;

  const std::vector<std::string> k_noise_off = {"chain.noise.enabled=false"};
  const std::vector<std::string> k_dark = {"ambient.preset=\"dark\"", "ambient.dc_ua=0",
                                           "ambient.flicker_depth=0", "ambient.ballast_depth=0",
                                           "ambient.pwm_depth=0"};
  const std::vector<std::string> k_adc = {"chain.adc.noise_lsb=0"};
  const std::vector<std::string> k_still = {"vibration.roll_amp_deg=0", "vibration.pitch_amp_deg=0",
                                            "vibration.jitter_deg=0"};
  const std::vector<std::string> k_alone = {"led." + std::to_string(other) + ".lit=false"};
  auto with = [&](std::initializer_list<const std::vector<std::string>*> groups) {
    std::vector<std::string> all = o.overrides;
    for (const auto* g : groups) all.insert(all.end(), g->begin(), g->end());
    return all;
  };
  const std::vector<std::string> none;
  const auto* alone = two_leds ? &k_alone : &none;

  const std::string work =
      o.work_dir.empty()
          ? (std::filesystem::temp_directory_path() / ("hc_budget_" + std::to_string(::getpid())))
                .string()
          : o.work_dir;
  std::filesystem::create_directories(work);
  int done = 0;
  const int runs = 5 + (adc_noise ? 1 : 0) + (vibration ? 1 : 0) + (two_leds ? 1 : 0);
  auto run = [&](const std::vector<std::string>& ov, const std::string& name) {
    Run r = run_variant(path, ov, work + "/" + name);
    if (progress) progress(static_cast<uint64_t>(++done), static_cast<uint64_t>(runs));
    return r;
  };

  BudgetReport rep;
  rep.scenario = base.name;
  rep.carrier = k;

  const Run ideal = run(with({&k_noise_off, &k_dark, &k_adc, &k_still, alone}), "ideal");
  rep.calibration = ideal.fw.calibration_source;
  rep.z_m = ideal.fw.config.z_um * 1e-6;
  const Positions ideal_core = core_positions(rows_of(ideal.frames), ideal.fw, k);
  const Positions ideal_volt = voltage_positions(ideal, k);
  const Positions ideal_exact = exact_positions(ideal, k);
  rep.terms.push_back(paired("calibration model",
                             "Eq. 1 on the exact photocurrent ratios minus the truth", ideal_exact,
                             truth_positions(ideal)));
  BudgetTerm inv = paired("exact inversion",
                          "for comparison, not a source: the exact cosine-geometry inversion "
                          "instead of Eq. 1, on the exact photocurrents, minus the truth",
                          exact_positions(ideal, k, true), truth_positions(ideal));
  inv.in_rss = false;
  rep.terms.push_back(inv);
  rep.terms.push_back(paired("demodulator dynamics",
                             "Eq. 1 on the lock-in voltages minus on the exact photocurrents",
                             ideal_volt, ideal_exact));
  rep.terms.push_back(paired("ADC quantization",
                             "firmware core on the codes minus Eq. 1 on the same lock-in voltages",
                             ideal_core, ideal_volt));

  const Run amb = run(with({&k_noise_off, &k_adc, &k_still, alone}), "ambient");
  const Positions amb_core = core_positions(rows_of(amb.frames), amb.fw, k);
  const std::vector<std::string> k_shot = {
      "chain.noise.enabled=true", "chain.noise.temperature_k=0", "chain.noise.amp_floor_pa_rthz=0"};
  const std::vector<std::string> k_noise_on = {"chain.noise.enabled=true"};
  const Run shot = run(with({&k_adc, &k_still, alone, &k_shot}), "shot");
  BudgetTerm t_shot = paired("shot noise", "ambient + shot noise only, minus ambient without noise",
                             core_positions(rows_of(shot.frames), shot.fw, k), amb_core);
  const Run noisy = run(with({&k_adc, &k_still, alone, &k_noise_on}), "noise");
  const BudgetTerm t_all = paired("all photodiode noise", "",
                                  core_positions(rows_of(noisy.frames), noisy.fw, k), amb_core);
  BudgetTerm t_tia;
  t_tia.source = "TIA noise";
  t_tia.method = "sqrt(all photodiode noise^2 - shot^2): Rf Johnson noise and the amplifier floor";
  t_tia.frames = t_all.frames;
  t_tia.sigma_x_m = std::sqrt(
      std::max(0.0, t_all.sigma_x_m * t_all.sigma_x_m - t_shot.sigma_x_m * t_shot.sigma_x_m));
  t_tia.sigma_y_m = std::sqrt(
      std::max(0.0, t_all.sigma_y_m * t_all.sigma_y_m - t_shot.sigma_y_m * t_shot.sigma_y_m));
  rep.terms.push_back(t_shot);
  rep.terms.push_back(t_tia);

  if (adc_noise) {
    const Run an = run(with({&k_noise_off, &k_dark, &k_still, alone}), "adc_noise");
    rep.terms.push_back(paired("ADC noise", "ideal + chain.adc.noise_lsb, minus ideal",
                               core_positions(rows_of(an.frames), an.fw, k), ideal_core));
  } else {
    rep.terms.push_back(off_term("ADC noise", "chain.adc.noise_lsb = 0 in this scenario"));
  }
  if (ambient_on) {
    rep.terms.push_back(paired("ambient light", "ideal + the scenario's ambient, minus ideal",
                               amb_core, ideal_core));
  } else {
    rep.terms.push_back(off_term("ambient light", "dark in this scenario"));
  }
  if (two_leds) {
    const Run xt = run(with({&k_noise_off, &k_dark, &k_adc, &k_still}), "crosstalk");
    rep.terms.push_back(paired("carrier crosstalk",
                               "ideal with the other carrier's LED lit, minus ideal",
                               core_positions(rows_of(xt.frames), xt.fw, k), ideal_core));
  } else {
    rep.terms.push_back(off_term("carrier crosstalk", "one LED in this scenario"));
  }
  BudgetTerm pll = off_term("PLL phase jitter",
                            "inside the noise terms; common to the carrier's three lock-ins, it "
                            "cancels in the ratios to first order");
  pll.in_rss = false;
  rep.terms.push_back(pll);
  if (vibration) {
    const Run vb = run(with({&k_noise_off, &k_dark, &k_adc, alone}), "tilt");
    rep.terms.push_back(paired("sensor tilt", "ideal + the scenario's roll/pitch, minus ideal",
                               core_positions(rows_of(vb.frames), vb.fw, k), ideal_core));
  } else {
    rep.terms.push_back(off_term("sensor tilt", "no vibration in this scenario"));
  }

  const Run full = run(o.overrides, "full");
  const Positions full_core = core_positions(rows_of(full.frames), full.fw, k);
  fw::PipelineConfig dz = full.fw.config;
  dz.z_um = static_cast<int32_t>(std::llround(dz.z_um + o.height_error_m * 1e6));
  char hmethod[96];
  std::snprintf(hmethod, sizeof hmethod, "the full run's codes with Z %+g mm, minus with Z",
                o.height_error_m * 1e3);
  rep.terms.push_back(
      paired("height error", hmethod,
             core_positions(recompute_frames(dz, full.adc, full.frames), full.fw, k), full_core));

  BudgetTerm rss;
  rss.source = "root-sum-square";
  rss.method = "of the terms above";
  rss.in_rss = false;
  double sx = 0, sy = 0;
  for (const auto& t : rep.terms) {
    if (!t.in_rss) continue;
    sx += t.sigma_x_m * t.sigma_x_m;
    sy += t.sigma_y_m * t.sigma_y_m;
  }
  rss.sigma_x_m = std::sqrt(sx);
  rss.sigma_y_m = std::sqrt(sy);
  rep.terms.push_back(rss);
  BudgetTerm f = paired("full simulation", "the scenario as written: firmware core minus truth",
                        full_core, truth_positions(full));
  f.in_rss = false;
  rep.terms.push_back(f);
  if (o.work_dir.empty()) std::filesystem::remove_all(work);
  return rep;
}

nlohmann::json budget_json(const BudgetReport& r) {
  nlohmann::json terms = nlohmann::json::array();
  for (const auto& t : r.terms) {
    terms.push_back({{"source", t.source},
                     {"method", t.method},
                     {"sigma_x_mm", t.sigma_x_m * 1e3},
                     {"sigma_y_mm", t.sigma_y_m * 1e3},
                     {"frames", t.frames},
                     {"in_rss", t.in_rss}});
  }
  return {{"format", "hypercube-budget"}, {"scenario", r.scenario},
          {"calibration", r.calibration}, {"z_m", r.z_m},
          {"carrier", r.carrier},         {"terms", terms}};
}

}  // namespace hc::sim
