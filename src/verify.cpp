#include "rcgain/verify.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <limits>
#include <utility>

#include <Eigen/Eigenvalues>

#include "rcgain/control_law.hpp"
#include "rcgain/coordinates_json.hpp"
#include "rcgain/batch.hpp"
#include "rcgain/dynamics.hpp"

namespace rcgain {

bool VerifyReport::simulation_pass() const {
  if (scenarios.empty()) return false;
  for (const auto& s : scenarios)
    if (!s.simulation_pass()) return false;
  return !l2 || l2->ok();
}

std::string VerifyReport::simulation_failure() const {
  char buf[320];
  for (const ScenarioVerdict& s : scenarios) {
    if (s.status != "completed") return s.name + ": the run ended " + s.status;
    if (!s.torque_ok && !s.violations.empty()) {
      const TorqueViolation& v = s.violations.front();
      std::snprintf(buf, sizeof buf, "%s: joint %d's torque |u| = %.6g N m exceeds %.6g N m (its limit less the margin) by %.3g N m at t = %.4g s",
                    s.name.c_str(), v.joint + 1, v.peak, v.limit, v.excess(), v.time);
      return buf;
    }
    if (!s.error_ok) {
      std::snprintf(buf, sizeof buf, "%s: the tracking error per period went from %.3e to %.3e rad (criterion %.1e)",
                    s.name.c_str(), s.first_period_max_error, s.final_period_max_error, s.error_tolerance);
      return buf;
    }
    if (!s.agreement_ok)
      return s.name + ": the run is not an accurate solution (RK4 / Dormand-Prince agreement " +
             (s.agreement_note.empty() ? std::string("beyond its tolerance") : s.agreement_note) + ")";
  }
  if (scenarios.empty()) return "no scenario was run";
  if (l2 && !l2->ok()) return l2->unresolved() ? "the L2 measurement is unresolved" : "a measured L2 ratio is above gamma";
  return "";
}

void CertificationCheck::take_record(const CaseAndGains& cg) {
  if (!cg.from_gainset) return;
  recorded_status = cg.recorded_status;
  recorded_gamma = cg.gamma;
}

bool CertificationCheck::record_disagrees() const {
  if (recorded_status.empty() && !recorded_gamma) return false;  // a case: no record
  if (recorded_status == "certified" && !certified) return true;
  if (recorded_gamma.has_value() != gamma.has_value()) return recorded_status == "certified" || certified;
  // the same constants and gains give the same γ to the last bit; 1e-12 leaves room for a record
  // written by another build (its γ printed and read back exactly, its arithmetic perhaps not)
  return recorded_gamma && gamma && std::fabs(*recorded_gamma - *gamma) > 1e-12 * std::fabs(*gamma);
}

CertificationCheck certification_check(const Certificate& cert) {
  CertificationCheck k;
  k.certified = cert.certified;
  if (cert.certified) k.gamma = cert.gamma;
  const std::string form = cert.form() ? std::string(to_string(*cert.form())) + " form, " : std::string();
  k.constants = cert.source == ConstantsSource::Reported
                    ? "the case's reported constants"
                    : "certified constants (" + form +
                          (cert.bounds_file.empty() ? std::string("computed now") : "from " + cert.bounds_file) + ")";
  if (!cert.certified) {
    char buf[400];
    for (const Condition& cd : cert.conditions)
      if (!cd.holds) {
        std::snprintf(buf, sizeof buf, "(%s) fails: %s, with %.8g against %.8g", cd.id.c_str(), cd.statement.c_str(), cd.lhs,
                      cd.rhs);
        k.failing = buf;
        break;
      }
    if (k.failing.empty()) k.failing = cert.failing.empty() ? "no finite L2 gain (delta <= 0)" : cert.failing;
  }
  return k;
}

namespace {

/// What ρ (rk4_step) needs beyond the state: μ = min over the path of λmin(M(q_d)), the friction's
/// damping φ, and the plant's workspace for M(q).
struct LoopRate {
  const CaseSimulation& cs;
  const Gains& g;
  int n;
  double mu, friction = 0, kd, kp;
  Data data;

  /// In the gains' coordinates x = S⁻¹q (coordinates.hpp): M⁻¹K is similar to (SMS)⁻¹(SKS), so
  /// the rates are those of μ_x = min λ(SMS) and the largest s_i² K_i (exactly the joint-space
  /// ones with S = I).
  LoopRate(const CaseSimulation& c, const Gains& gains)
      : cs(c), g(gains), n(c.loop.plant_model.n),
        mu(min_inertia_along(c.loop.plant_model, c.loop.reference, 24, gains.coordinates)), kd(0), kp(0), data(n) {
    for (int i = 0; i < n; ++i) {
      const double s2 = gains.coordinates.s(i) * gains.coordinates.s(i);
      kd = std::max(kd, s2 * gains.Kd[i]);
      kp = std::max(kp, s2 * gains.Kp[i]);
    }
    // the friction's damping rate (Fv_i + Fc_i/ε) · 1/μ: the viscous part, and under smoothed
    // Coulomb friction the steepest slope of Fc tanh(q̇/ε), Fc/ε (5000 N·m·s on the paper arm at
    // ε = 1e-3, five times its Kd); exact Coulomb friction is a located event, not a rate
    const SimulationOptions& o = cs.options;
    for (int i = 0; o.friction != FrictionMode::Off && i < n; ++i) {
      const double fv = i < static_cast<int>(o.Fv.size()) ? o.Fv[i] : 0, fc = i < static_cast<int>(o.Fc.size()) ? o.Fc[i] : 0;
      friction = std::max(friction, gains.coordinates.s(i) * gains.coordinates.s(i) *
                                        (fv + (o.friction_smoothing > 0 ? fc / o.friction_smoothing : 0)));
    }
  }
  bool sampled() const { return cs.options.control_rate > 0; }

  /// ρ at the state (q, velocity error e): the damping's rate, the larger of the path's
  /// (λM{Kd} + φ)/μ and λmax(M(q)⁻¹D) with D = Kd + φ + kD1(‖e‖I + eeᵀ/‖e‖), the Jacobian of the
  /// damping at e (kD1‖q̃̇‖q̃̇ adds 2kD1‖e‖ along e, kD1‖e‖ across it), plus √(λM{Kp}/μ) + Nω.
  /// The eigenvalue is exact at the state, where the bound (λM{Kd} + φ + 2kD1‖e‖)/μ took 1.22 times
  /// the steps on the Panda from rest (dt 3.64e-5 s against 4.44e-5 at the start).
  /// Under a sampled controller: φ/μ, the plant's alone.
  double at(const double* q, const Eigen::VectorXd& e) {
    if (sampled()) return friction / mu;
    double damping_rate = (kd + friction) / mu;
    const double nrm = damping_norm(g, n, e.data());
    if (g.kD1 > 0 && nrm > 0 && q) {
      // the damping's Jacobian in joint space, kD1(νW + We(We)ᵀ/ν) with W = S⁻² (control_law.hpp);
      // the friction φ in x is s_i²-weighted, so in joint space φ/s_i² bounds it
      Eigen::VectorXd we = e;
      for (int i = 0; i < n; ++i) we[i] *= damping_weight(g, i);
      Eigen::MatrixXd D = (g.kD1 / nrm) * we * we.transpose();
      for (int i = 0; i < n; ++i) D(i, i) += g.Kd[i] + (friction + g.kD1 * nrm) * damping_weight(g, i);
      const std::vector<double>& Mq = mass_matrix(cs.loop.plant_model, data, q);
      const Eigen::MatrixXd M = Eigen::Map<const Eigen::MatrixXd>(Mq.data(), n, n);
      const Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> es(D, M, Eigen::EigenvaluesOnly);
      if (es.info() == Eigen::Success) damping_rate = std::max(damping_rate, es.eigenvalues().maxCoeff());
      else damping_rate = (kd + friction + 2 * g.kD1 * nrm) / mu;  // M(q) not positive definite: the bound
    }
    return damping_rate + std::sqrt(std::max(0.0, kp) / mu) + g.N * cs.loop.reference.omega;
  }
  /// The step at rate ρ: reach/ρ, at most the case's rk4_dt.
  double step(double rho, double reach) const { return rho > 0 ? std::min(cs.rk4_dt, reach / rho) : cs.rk4_dt; }
};

/// rk4_step on a LoopRate already formed: ρ at the scenario's start (q0, q̇0 − q̇_d(0)).
double start_step(LoopRate& rate, const Scenario& sc, double reach) {
  if (!(rate.mu > 0)) return rate.cs.rk4_dt;
  const int n = rate.n;
  std::vector<double> q(n), vr(n);
  rate.cs.loop.reference.eval(0.0, q.data(), vr.data(), static_cast<double*>(nullptr));
  Eigen::VectorXd e = Eigen::VectorXd::Zero(n);  // the initial velocity error q̃̇(0)
  for (int i = 0; i < n && i < static_cast<int>(sc.qd0.size()); ++i) e[i] = sc.qd0[i] - vr[i];
  return rate.step(rate.at(static_cast<int>(sc.q0.size()) == n ? sc.q0.data() : nullptr, e), reach);
}

}  // namespace

double rk4_step(const CaseSimulation& cs, const Gains& g, const Scenario& sc, double reach) {
  LoopRate rate(cs, g);
  return start_step(rate, sc, reach);
}

StepSchedule rk4_schedule(const CaseSimulation& cs, const Gains& g, const Scenario& sc, const SimulationResult& run,
                          double reach) {
  StepSchedule s;
  LoopRate rate(cs, g);
  const std::size_t S = run.t.size();
  const double start = start_step(rate, sc, reach);  // the floor of every step
  if (!(rate.mu > 0) || rate.sampled() || S < 2 || run.q.size() != S || run.error_rate.size() != S) {
    s.t = {0.0};
    s.dt = {start};
    return s;
  }
  const int n = rate.n;
  // ρ at every sample (the first is the scenario's start, as rk4_step), then per window of
  // kRk4ScheduleWindow samples the largest ρ over it and its two neighbours
  std::vector<double> rho(S);
  Eigen::VectorXd e(n);
  for (std::size_t k = 0; k < S; ++k) {
    for (int i = 0; i < n; ++i) e[i] = run.error_rate[k][i];
    rho[k] = rate.at(run.q[k].data(), e);
  }
  const std::size_t W = kRk4ScheduleWindow;
  for (std::size_t w0 = 0; w0 < S; w0 += W) {
    const std::size_t lo = w0 >= W ? w0 - W : 0, hi = std::min(S, w0 + 2 * W);
    const double r = *std::max_element(rho.begin() + lo, rho.begin() + hi);
    const double dt = std::max(start, rate.step(r, reach));
    if (!s.dt.empty() && s.dt.back() == dt) continue;
    s.t.push_back(w0 == 0 ? 0.0 : run.t[w0]);
    s.dt.push_back(dt);
  }
  return s;
}

double reference_rtol(double agreement_tolerance) { return std::min(1e-9, 1e-4 * agreement_tolerance); }

namespace {

/// max Kd_x / (2μ_x): the rate below which the sampled velocity loop breaks Kd T/μ < 2.
double velocity_loop_min_rate(const Gains& gains, double mu) {
  double kd_x = 0;
  for (std::size_t i = 0; i < gains.Kd.size(); ++i) kd_x = std::max(kd_x, gains.Kd[i] / damping_weight(gains, static_cast<int>(i)));
  return kd_x / (2 * mu);
}

/// The MuJoCo plant samples a continuous case's controller (at mujoco_default_rate).
bool rate_defaults(const VerifyOptions& vo, double rate) { return vo.plant == Plant::MuJoCo && !(rate > 0); }

/// The certificate of `gains` on the case: the caller's, or made here from the constants.
Certificate certificate_of(const Case& c, const Gains& gains, const VerifyOptions& vo) {
  if (vo.certificate) return *vo.certificate;
  Case with = c;
  with.gains = gains;
  return certify(with, vo.certify_options ? *vo.certify_options : case_certify_options(c));
}

}  // namespace

double verify_control_rate(const Case& c, const Gains& gains, const VerifyOptions& vo) {
  const CaseSimulation cs = case_simulation(c);
  const double rate = vo.control_rate >= 0 ? vo.control_rate : cs.options.control_rate;
  if (!rate_defaults(vo, rate)) return rate;
  return mujoco_default_rate(
      velocity_loop_min_rate(gains, min_inertia_along(cs.loop.plant_model, cs.loop.reference, 64, gains.coordinates)));
}

const char* plant_name(Plant p) { return p == Plant::MuJoCo ? "mujoco" : "rcgain"; }

ScenarioVerdict scenario_verdict(const Scenario& sc, const SimulationResult& r, const CaseSimulation& cs, double margin) {
  ScenarioVerdict v;
  v.name = sc.name;
  v.status = r.status;
  v.peak_torque = r.peak_torque;
  v.torque_limits = cs.loop.torque_limits;
  v.violations = torque_violations(r, cs.loop.torque_limits, margin);
  v.torque_ok = v.violations.empty();
  v.error_measured = r.errors_measured();
  v.final_period_max_error = v.error_measured ? r.final_period_max_error : 0;
  v.first_period_max_error = v.error_measured ? r.periods.front().max_error : 0;
  v.error_tolerance = cs.error_tolerance;
  v.error_ok = v.error_measured && r.final_period_max_error <= cs.error_tolerance &&
               r.final_period_max_error <= v.first_period_max_error;
  v.convergence_rate = v.error_measured ? r.convergence_rate : 0;
  v.agreement_tolerance = cs.agreement_tolerance;
  return v;
}

VerifyReport verify(const Case& c, const Gains& gains, const VerifyOptions& vo) {
  const Certificate cert = certificate_of(c, gains, vo);
  CaseSimulation cs = case_simulation(c);
  cs.loop.gains = gains;
  if (vo.control_rate >= 0) cs.options.control_rate = vo.control_rate;
  cs.options.max_wall_seconds = vo.max_wall_seconds;
  if (!vo.initial.empty()) cs.scenarios = {scenario_state(vo.initial, vo.initial, cs.loop.reference)};
  const double margin = vo.torque_margin >= 0 ? vo.torque_margin : cs.torque_margin;
  VerifyReport rep;
  rep.path_min_inertia = min_inertia_along(cs.loop.plant_model, cs.loop.reference, 64, gains.coordinates);
  rep.coordinates = gains.coordinates;
  rep.certification = certification_check(cert);
  rep.velocity_loop_min_rate = velocity_loop_min_rate(gains, rep.path_min_inertia);
  // MuJoCo's plant runs the controller sampled: a continuous case at mujoco_default_rate, and
  // rcgain's comparison run with it
  const bool rate_defaulted = rate_defaults(vo, cs.options.control_rate);
  if (rate_defaulted) cs.options.control_rate = mujoco_default_rate(rep.velocity_loop_min_rate);
  rep.timing = timing_name(cs.options);
  rep.control_rate = cs.options.control_rate;
  if (vo.measure_l2) {
    // held to the γ made here: a record's γ may belong to other gains
    rep.l2 = measure_l2_gain(cs, rep.certification.gamma.value_or(0));
    rep.l2->constants = rep.certification.constants;
  }
  if (vo.plant == Plant::MuJoCo) {
    verify_in_mujoco(cs, vo, margin, rep);
    rep.mujoco->rate_defaulted = rate_defaulted;
    return rep;
  }
  // The scenarios' runs side by side, then every agreement check's two reference runs side by
  // side (simulate_batch: all cores).
  SimulationOptions o = cs.options;
  o.controller = ControllerKind::RC;
  std::vector<BatchJob> main_jobs;
  for (const Scenario& sc : cs.scenarios) main_jobs.push_back({std::nullopt, sc, o});
  BatchOptions main_batch;
  main_batch.keep_samples = vo.check_agreement;  // the run itself is compared with the reference
  const std::vector<SimulationResult> runs = simulate_batch(cs.loop, main_jobs, o, main_batch);
  // every Dormand–Prince reference, then every RK4 run: all cores run the same kind of job at a
  // time, so two scenarios on two cores finish together (interleaved, one core ran both
  // references and the other both RK4 runs, the longer pair setting the wall time)
  std::vector<BatchJob> dp_jobs, rk4_jobs;
  std::vector<std::size_t> checked;  // scenario index of each reference / RK4 pair
  std::vector<double> retry_dt;      // its RK4 step at 1/ρ, should the first reach disagree
  for (std::size_t k = 0; k < cs.scenarios.size(); ++k) {
    const Scenario& sc = cs.scenarios[k];
    const SimulationResult& r = runs[k];
    ScenarioVerdict v = scenario_verdict(sc, r, cs, margin);
    v.agreement_ok = !vo.check_agreement && r.ok();
    if (vo.check_agreement && r.ok()) {
      SimulationOptions tight = o, fixed = o;
      tight.integrator = Integrator::Dopri5;
      tight.rtol = reference_rtol(cs.agreement_tolerance);
      tight.atol = 1e-2 * tight.rtol;
      tight.peak_search = fixed.peak_search = false;  // compared for q alone
      fixed.integrator = Integrator::RK4;
      // RK4 at 2/ρ(t) along the run (rk4_schedule), never below 2/ρ of the start, capped at the case's rk4_dt
      fixed.dt = cs.rk4_dt;
      fixed.rk4_schedule = rk4_schedule(cs, gains, sc, r, kRk4FirstReach);
      v.rk4_dt = *std::min_element(fixed.rk4_schedule.dt.begin(), fixed.rk4_schedule.dt.end());
      v.rk4_dt_max = *std::max_element(fixed.rk4_schedule.dt.begin(), fixed.rk4_schedule.dt.end());
      // the reference runs get a budget from the run they check: a stiff loop cannot hang them
      tight.max_wall_seconds = fixed.max_wall_seconds = std::min(vo.max_wall_seconds, std::max(30.0, 50 * r.wall_seconds));
      const double t_end = sc.t_end > 0 ? sc.t_end : o.t_end;
      // checkable at all: at the conservative step 1/ρ the retry would take
      const double dt1 = rk4_step(cs, gains, sc);
      if (t_end / dt1 > double(fixed.max_steps)) {
        char buf[200];
        std::snprintf(buf, sizeof buf, "not checkable: RK4 would need dt = %.3g s (%.3g steps, at most %.3g) for gains this stiff",
                      dt1, t_end / dt1, double(fixed.max_steps));
        v.agreement_note = buf;
        v.agreement_checked = false;
        v.agreement_ok = false;
      } else {
        dp_jobs.push_back({std::nullopt, sc, tight});
        rk4_jobs.push_back({std::nullopt, sc, fixed});
        checked.push_back(k);
        retry_dt.push_back(dt1);
      }
    }
    rep.scenarios.push_back(v);
  }
  if (!checked.empty()) {
    const std::size_t K = checked.size();
    std::vector<BatchJob> reference_jobs = std::move(dp_jobs);
    reference_jobs.insert(reference_jobs.end(), rk4_jobs.begin(), rk4_jobs.end());
    BatchOptions keep;
    keep.keep_samples = true;  // the agreement compares q sample by sample
    std::vector<SimulationResult> refs = simulate_batch(cs.loop, reference_jobs, o, keep);
    // RK4 at the first reach that ended early or disagreed: again at 1/ρ (all retries side by side)
    const double tol = cs.agreement_tolerance;
    std::vector<BatchJob> retry_jobs;
    std::vector<std::size_t> retried;  // index into `checked`
    for (std::size_t k = 0; k < K; ++k) {
      const SimulationResult& a = refs[k];
      const SimulationResult& b = refs[K + k];
      const double dt1 = retry_dt[k];
      const std::vector<double>& first = rk4_jobs[k].options->rk4_schedule.dt;
      const bool agreed = a.ok() && b.ok() && max_position_difference(a, b) <= tol;
      if (!agreed && a.ok() && dt1 < *std::max_element(first.begin(), first.end())) {
        BatchJob j = rk4_jobs[k];
        j.options->rk4_schedule = {};
        j.options->dt = dt1;
        retry_jobs.push_back(j);
        retried.push_back(k);
      }
    }
    if (!retry_jobs.empty()) {
      std::vector<SimulationResult> again = simulate_batch(cs.loop, retry_jobs, o, keep);
      for (std::size_t r = 0; r < retried.size(); ++r) {
        const std::size_t k = retried[r];
        refs[K + k] = std::move(again[r]);
        ScenarioVerdict& v = rep.scenarios[checked[k]];
        v.rk4_dt = v.rk4_dt_max = retry_jobs[r].options->dt;
        v.rk4_retried = true;
      }
    }
    for (std::size_t k = 0; k < K; ++k) {
      const SimulationResult& a = refs[k];
      const SimulationResult& b = refs[K + k];
      ScenarioVerdict& v = rep.scenarios[checked[k]];
      v.integrator_difference =
          a.ok() && b.ok() ? max_position_difference(a, b) : std::numeric_limits<double>::infinity();
      // the run the verdict is read from, against the same reference: the two reference runs
      // agreeing says nothing about the run's own accuracy
      v.run_difference = a.ok() ? max_position_difference(runs[checked[k]], a) : std::numeric_limits<double>::infinity();
      if (!a.ok()) v.agreement_note = "the Dormand-Prince reference run ended " + a.status + ": " + a.message;
      else if (!b.ok()) v.agreement_note = "the RK4 reference run ended " + b.status + ": " + b.message;
      v.agreement_ok = v.integrator_difference <= tol && v.run_difference <= tol;
      v.agreement_checked = true;
    }
  }
  return rep;
}

LowestRate lowest_passing_rate(const Case& c, const Gains& gains, const VerifyOptions& options, double lo, double hi,
                               double rel_tol) {
  VerifyOptions vo = options;
  vo.check_agreement = false;
  vo.measure_l2 = false;
  vo.certificate = certificate_of(c, gains, options);  // once: the rate does not change it
  LowestRate out;
  auto passes = [&](double rate, std::string* reason) {
    vo.control_rate = rate;
    VerifyReport r = verify(c, gains, vo);
    ++out.evaluations;
    if (reason) *reason = r.simulation_failure();
    return r.simulation_pass();
  };
  std::string reason;
  if (!passes(hi, &reason)) {
    out.fail_rate = hi;
    out.fail_reason = reason;
    return out;
  }
  out.found = true;
  if (passes(lo, &reason)) {
    out.pass_rate = lo;
    out.lo_passes = true;
    return out;
  }
  out.fail_reason = reason;
  double a = lo, b = hi;  // a fails, b passes
  while (b / a > 1 + rel_tol) {
    const double mid = std::sqrt(a * b);
    std::string rs;
    if (passes(mid, &rs)) b = mid;
    else {
      a = mid;
      out.fail_reason = rs;
    }
  }
  out.pass_rate = b;
  out.fail_rate = a;
  return out;
}

nlohmann::json lowest_rate_json(const LowestRate& r, double lo, double hi, double rel_tol) {
  using nlohmann::json;
  return {{"found", r.found},
          {"lowest_passing_rate", r.found ? json(r.pass_rate) : json(nullptr)},
          {"fails_at", r.lo_passes ? json(nullptr) : json(r.fail_rate)},
          {"fail_reason", r.fail_reason},
          {"range", {lo, hi}},
          {"relative_tolerance", rel_tol},
          {"evaluations", r.evaluations},
          {"method", "bisection on log(rate); verify without the agreement run at each rate"}};
}

nlohmann::json verify_json(const VerifyReport& r) {
  using nlohmann::json;
  json sc = json::array();
  for (const auto& s : r.scenarios) {
    json viol = json::array();
    for (const auto& v : s.violations)
      viol.push_back({{"joint", v.joint + 1}, {"time", v.time}, {"peak", v.peak}, {"limit", v.limit}, {"excess", v.excess()}});
    json lim = json::array();
    for (double l : s.torque_limits) lim.push_back(std::isfinite(l) ? json(l) : json(nullptr));
    const auto measured = [&](double v) { return s.error_measured ? json(v) : json(nullptr); };
    sc.push_back({{"name", s.name},
                  {"status", s.status},
                  {"pass", s.simulation_pass() && r.certification.holds()},
                  {"simulation_pass", s.simulation_pass()},
                  {"peak_torque", s.peak_torque},
                  {"torque_limits", lim},
                  {"torque_ok", s.torque_ok},
                  {"torque_violations", viol},
                  {"first_period_max_error", measured(s.first_period_max_error)},
                  {"final_period_max_error", measured(s.final_period_max_error)},
                  {"error_tolerance", s.error_tolerance},
                  {"error_ok", s.error_ok},
                  {"convergence_rate", measured(s.convergence_rate)},
                  {"rk4_dopri5_max_difference",
                   s.agreement_checked && std::isfinite(s.integrator_difference) ? json(s.integrator_difference) : json(nullptr)},
                  {"run_dopri5_max_difference",
                   s.agreement_checked && std::isfinite(s.run_difference) ? json(s.run_difference) : json(nullptr)},
                  {"agreement_checked", s.agreement_checked},
                  {"agreement_note", s.agreement_note},
                  {"rk4_dt", s.rk4_dt},
                  {"rk4_dt_max", s.rk4_dt_max},
                  {"rk4_retried", s.rk4_retried},
                  {"agreement_tolerance", s.agreement_tolerance},
                  {"agreement_ok", s.agreement_ok}});
    if (s.mujoco) {
      const PlantComparison& p = *s.mujoco;
      const bool comparable = std::isfinite(p.distance);
      sc.back()["mujoco_vs_rcgain"] = {
          {"max_position_difference", comparable ? json(p.distance) : json(nullptr)},
          {"at_time", comparable ? json(p.distance_time) : json(nullptr)},
          {"at_joint", comparable ? json(p.distance_joint + 1) : json(nullptr)},
          {"rcgain_status", p.rcgain_status},
          {"rcgain_first_period_max_error", p.rcgain_error_measured ? json(p.rcgain_first_error) : json(nullptr)},
          {"rcgain_final_period_max_error", p.rcgain_error_measured ? json(p.rcgain_final_error) : json(nullptr)},
          {"rcgain_peak_torque", p.rcgain_peak_torque},
          {"mujoco_period_max_error", p.mujoco_period_errors},
          {"rcgain_period_max_error", p.rcgain_period_errors},
          {"mujoco_steps", p.mujoco_steps},
          {"mujoco_wall_seconds", p.mujoco_wall_seconds},
          {"rcgain_wall_seconds", p.rcgain_wall_seconds},
          {"trace", {{"t", p.trace_t},
                     {"mujoco_error_norm", p.trace_mujoco_error},
                     {"rcgain_error_norm", p.trace_rcgain_error},
                     {"max_position_difference", p.trace_difference},
                     {"method", "at most 1000 metric samples, evenly spaced, the last included"}}},
          {"method", "max |q_mujoco - q_rcgain| over the metric samples; rcgain's run has the same controller at the same "
                     "rate with the case's integrator; reported, not a criterion"}};
    }
  }
  const CertificationCheck& k = r.certification;
  json cert = {{"certified", k.certified},
               {"holds", k.holds()},
               {"failing", k.certified ? json(nullptr) : json(k.failing)},
               {"gamma", k.gamma ? json(*k.gamma) : json(nullptr)},
               {"constants", k.constants},
               {"recorded_status", k.recorded_status.empty() ? json(nullptr) : json(k.recorded_status)},
               {"recorded_gamma", k.recorded_gamma ? json(*k.recorded_gamma) : json(nullptr)},
               {"record_disagrees", k.record_disagrees()},
               {"method", "certified again from the constants at this verification; a gain set's recorded certificate is "
                          "compared, never used"}};
  json j = {{"pass", r.pass()}, {"simulation_pass", r.simulation_pass()}, {"certification", cert}, {"timing", r.timing},
            {"control_rate", r.control_rate > 0 ? json(r.control_rate) : json(nullptr)},
            {"path_min_inertia", r.path_min_inertia},
            {"coordinates", coordinates_json(r.coordinates)},
            {"velocity_loop_min_rate", r.velocity_loop_min_rate},
            {"plant", plant_name(r.plant())},
            {"scenarios", sc}};
  if (r.mujoco) {
    const VerifyReport::MujocoSetup& m = *r.mujoco;
    j["mujoco"] = {{"version", m.version},
                   {"model", {{"kind", m.source.kind},
                              {"file", m.source.file},
                              {"urdf_refused", m.source.urdf_refused.empty() ? json(nullptr) : json(m.source.urdf_refused)},
                              {"notes", m.source.notes}}},
                   {"integrator", mujoco_integrator_name(m.integrator)},
                   {"timestep", m.timestep},
                   {"steps_per_control_period", m.substeps},
                   {"rate_defaulted", m.rate_defaulted}};
  }
  if (r.l2) j["l2_gain_measured"] = l2_measurement_json(*r.l2);
  json in = json::array();
  for (const auto& c : r.inputs)
    in.push_back({{"role", c.role}, {"file", c.file}, {"sha256_recorded", c.recorded}, {"sha256", c.actual},
                  {"status", c.changed() ? "changed since the gain set was written (accepted)" : "unchanged"}});
  j["inputs_checked"] = in;
  if (!r.scenarios.empty()) {
    j["peak_torque"] = r.scenarios.front().peak_torque;
    const ScenarioVerdict& first = r.scenarios.front();
    j["final_period_max_error"] = first.error_measured ? json(first.final_period_max_error) : json(nullptr);
  }
  return j;
}

std::string verify_text(const VerifyReport& r) {
  std::ostringstream o;
  char buf[256];
  const CertificationCheck& k = r.certification;
  if (k.certified) {
    std::snprintf(buf, sizeof buf, "certificate: CERTIFIED now from %s, gamma <= %.6g\n", k.constants.c_str(), *k.gamma);
    o << buf;
  } else {
    o << "certificate: NOT CERTIFIED from " << k.constants << ": " << k.failing << "\n";
  }
  if (!k.recorded_status.empty() && k.recorded_status != "certified")
    o << "  the gain set records \"status\": \"" << k.recorded_status
      << "\" (tune's closest attempt, not a result): simulated as asked (--allow-uncertified), never a PASS\n";
  if (k.record_disagrees()) {
    std::snprintf(buf, sizeof buf, "  the gain set's recorded certificate (%s) does not match these gains: they were edited "
                                   "after tune wrote them, or the constants differ; the verdict follows the certificate made now\n",
                  k.recorded_gamma ? ("gamma " + std::to_string(*k.recorded_gamma)).c_str() : "no gamma");
    o << buf;
  }
  for (const auto& c : r.inputs)
    o << "input " << c.role << " " << c.file << ": "
      << (c.changed() ? "CHANGED since the gain set was written (accepted by --accept-changed-inputs)" : "sha256 unchanged") << "\n";
  o << "controller " << r.timing << "\n";
  if (r.mujoco) {
    const VerifyReport::MujocoSetup& m = *r.mujoco;
    std::snprintf(buf, sizeof buf, "plant: MuJoCo %s, %s at %.3g s (%d steps per control period); contacts and joint limits off\n",
                  m.version.c_str(), mujoco_integrator_name(m.integrator), m.timestep, m.substeps);
    o << buf << "  model: " << m.source.describe() << "\n";
    for (const std::string& note : m.source.notes) o << "  model note: " << note << "\n";
    if (m.rate_defaulted)
      o << "  the case runs its controller in continuous time: sampled at " << r.control_rate
        << " Hz here (the first of 1, 2, 5 x 10^k Hz from 1 kHz at least 4 x max Kd / (2 mu)), in MuJoCo and in rcgain's "
           "run beside it (--rate sets it)\n";
  }
  if (r.coordinates.identity())
    std::snprintf(buf, sizeof buf,
                  "  a sampled controller needs a rate above max Kd / (2 mu) = %.4g Hz (mu = %.4g kg m^2, the least "
                  "inertia on the path): Kd T / mu < 2\n",
                  r.velocity_loop_min_rate, r.path_min_inertia);
  else
    std::snprintf(buf, sizeof buf,
                  "  a sampled controller needs a rate above max Kd_x / (2 mu_x) = %.4g Hz (mu_x = %.4g, the least "
                  "eigenvalue of S M S on the path; Kd_x = S Kd S): Kd_x T / mu_x < 2\n",
                  r.velocity_loop_min_rate, r.path_min_inertia);
  o << buf;
  for (const auto& s : r.scenarios) {
    if (k.holds()) o << "scenario " << s.name << ": " << (s.simulation_pass() ? "PASS" : "FAIL") << " (" << s.status << ")\n";
    else
      o << "scenario " << s.name << ": simulation " << (s.simulation_pass() ? "passes" : "FAILS") << ", gains not certified ("
        << s.status << ")\n";
    for (std::size_t i = 0; i < s.peak_torque.size(); ++i) {
      std::snprintf(buf, sizeof buf, "  joint %zu peak |u| %10.3f N m  limit %10.3f N m\n", i + 1, s.peak_torque[i], s.torque_limits[i]);
      o << buf;
    }
    for (const auto& v : s.violations) {
      std::snprintf(buf, sizeof buf, "  torque limit exceeded: joint %d at t = %.4f s, |u| = %.3f > %.3f (by %.3f N m)\n",
                    v.joint + 1, v.time, v.peak, v.limit, v.excess());
      o << buf;
    }
    if (s.error_measured)
      std::snprintf(buf, sizeof buf,
                    "  tracking error per period: first %.3e, final %.3e rad (criterion: final <= %.1e and final <= first) %s\n",
                    s.first_period_max_error, s.final_period_max_error, s.error_tolerance, s.error_ok ? "ok" : "NOT MET");
    else
      std::snprintf(buf, sizeof buf, "  tracking error per period: not measured (the run ended %s before a whole period) NOT MET\n",
                    s.status.c_str());
    o << buf;
    if (s.mujoco) {
      const PlantComparison& p = *s.mujoco;
      if (std::isfinite(p.distance))
        std::snprintf(buf, sizeof buf, "  MuJoCo vs rcgain's simulation: max |q_mujoco - q_rcgain| %.3e rad (joint %d, t = %.4g s)\n",
                      p.distance, p.distance_joint + 1, p.distance_time);
      else
        std::snprintf(buf, sizeof buf, "  MuJoCo vs rcgain's simulation: not comparable (MuJoCo's run %s, rcgain's %s)\n",
                      s.status.c_str(), p.rcgain_status.c_str());
      o << buf;
      if (p.rcgain_error_measured)
        std::snprintf(buf, sizeof buf, "  rcgain's run: %s, tracking error per period first %.3e, final %.3e rad\n",
                      p.rcgain_status.c_str(), p.rcgain_first_error, p.rcgain_final_error);
      else
        std::snprintf(buf, sizeof buf, "  rcgain's run: %s\n", p.rcgain_status.c_str());
      o << buf;
    } else if (!s.agreement_note.empty()) {
      o << "  RK4 vs Dormand-Prince: " << s.agreement_note << " NOT MET\n";
    } else if (s.agreement_checked) {
      const double tol = s.agreement_tolerance;
      char steps[64];
      if (s.rk4_dt_max > s.rk4_dt) std::snprintf(steps, sizeof steps, "dt %.2e to %.2e s", s.rk4_dt, s.rk4_dt_max);
      else std::snprintf(steps, sizeof steps, "dt %.2e s", s.rk4_dt);
      std::snprintf(buf, sizeof buf, "  RK4 (%s%s) vs Dormand-Prince: max difference %.3e rad (tolerance %.1e) %s\n", steps,
                    s.rk4_retried ? ", retried at 1/rho" : "", s.integrator_difference, tol,
                    s.integrator_difference <= tol ? "ok" : "NOT MET");
      o << buf;
      std::snprintf(buf, sizeof buf, "  this run vs Dormand-Prince: max difference %.3e rad (tolerance %.1e) %s\n",
                    s.run_difference, tol, s.run_difference <= tol ? "ok" : "NOT MET");
      o << buf;
    } else {
      o << "  RK4 vs Dormand-Prince: not checked (--no-agreement)\n";
    }
  }
  if (r.l2) o << l2_measurement_text(*r.l2);
  if (k.holds()) o << "verdict: " << (r.pass() ? "PASS" : "FAIL") << "\n";
  else
    o << "verdict: FAIL: "
      << (k.certified ? "the gain set records \"" + k.recorded_status + "\", not a certified result"
                      : "the gains are not certified (" + k.failing.substr(0, k.failing.find(':')) + ")")
      << "; in simulation they " << (r.simulation_pass() ? "pass" : "fail") << "\n";
  if (k.holds()) return o.str();
  // uncertified gains: every line says so, wherever it is read from
  std::istringstream in(o.str());
  std::string out, line;
  while (std::getline(in, line)) out += "UNCERTIFIED | " + line + "\n";
  return out;
}

}  // namespace rcgain
