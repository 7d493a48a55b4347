// The L2 gain measured in simulation (l2_measure.hpp).
#include "rcgain/l2_measure.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "rcgain/batch.hpp"
#include "rcgain/dynamics.hpp"

namespace rcgain {

double L2Measurement::max_ratio() const {
  double m = 0;
  for (const auto& e : experiments)
    if (e.completed()) m = std::max(m, e.ratio);
  return m;
}

bool L2Measurement::ok() const {
  if (experiments.empty()) return false;
  for (const auto& e : experiments)
    if (!e.completed() || (gamma > 0 && !(e.ratio <= gamma))) return false;
  return true;
}

bool L2Measurement::unresolved() const {
  for (const auto& e : experiments)
    if (!e.resolved && gamma > 0 && !(e.ratio <= gamma)) return true;
  return false;
}

FeedforwardHarmonics feedforward_harmonics(const Model& plant, const Reference& ref, int N) {
  constexpr int K = 4096;
  const int n = plant.n;
  FeedforwardHarmonics h;
  h.A.assign(N + 1, std::vector<double>(n, 0.0));
  h.B = h.A;
  Data data(n);
  std::vector<double> q(n), qd(n), qdd(n);
  for (int j = 0; j < K; ++j) {
    const double t = ref.period() * j / K;
    ref.eval(t, q.data(), qd.data(), qdd.data());
    const std::vector<double>& tau = rnea(plant, data, q.data(), qd.data(), qdd.data());
    for (int k = 0; k <= N; ++k) {
      // the DFT of samples at kωt_j = 2πkj/K (exact for harmonics below K/2)
      const double c = std::cos(2 * M_PI * k * j / K), s = std::sin(2 * M_PI * k * j / K);
      const double f = k == 0 ? 1.0 / K : 2.0 / K;
      for (int i = 0; i < n; ++i) {
        h.A[k][i] += f * tau[i] * c;
        h.B[k][i] += f * tau[i] * s;
      }
    }
  }
  for (int i = 0; i < n; ++i) h.B[0][i] = 0;
  return h;
}

namespace {

/// Harmonic k of joint i is produced by the bank (its gain is not zero); else it stays in r.
bool represented(const Gains& g, int k, int i) { return k == 0 ? g.KI[i] != 0 : g.Q[k - 1][i] != 0; }

}  // namespace

Scenario equilibrium_scenario(const ClosedLoop& loop, const FeedforwardHarmonics& h) {
  const Reference& ref = loop.reference;
  const Gains& g = loop.gains;
  const int n = ref.dof(), N = g.N;
  Scenario s = scenario_state("equilibrium", "moving", ref);
  s.initial = "equilibrium";
  s.z0.assign(n, 0.0);
  s.z.assign(static_cast<std::size_t>(N) * n, 0.0);
  s.zd = s.z;
  for (int i = 0; i < n; ++i) {
    if (represented(g, 0, i)) s.z0[i] = -h.A[0][i] / g.KI[i];
    for (int k = 1; k <= N; ++k)
      if (represented(g, k, i)) {
        s.z[(k - 1) * n + i] = h.B[k][i] / (g.Q[k - 1][i] * k * ref.omega);
        s.zd[(k - 1) * n + i] = -h.A[k][i] / g.Q[k - 1][i];
      }
  }
  return s;
}

L2Measurement measure_l2_gain(const CaseSimulation& cs, double gamma, const L2MeasureOptions& mo) {
  L2Measurement m;
  m.gamma = gamma;
  const ClosedLoop& loop = cs.loop;
  const Reference& ref = loop.reference;
  const Gains& g = loop.gains;
  const int n = ref.dof(), N = g.N;
  const FeedforwardHarmonics h = feedforward_harmonics(loop.plant_model, ref, N);
  const Scenario eq = equilibrium_scenario(loop, h);

  std::vector<double> freqs = mo.frequencies;
  if (freqs.empty()) {
    // the loop's fastest mode in the gains' coordinates: √(max s_i² Kp_i / μ_x)
    const double mu = min_inertia_along(loop.plant_model, ref, 64, g.coordinates);
    double kp_x = 0;
    for (int i = 0; i < n; ++i) kp_x = std::max(kp_x, g.coordinates.s(i) * g.coordinates.s(i) * g.Kp[i]);
    m.sweep_top = 4 * std::sqrt(kp_x / mu);
    // 40 samples a cycle on a grid of at most kMaxSamples per reference period: a stiffer loop's
    // top frequency is beyond the grid, and the sweep stops where it can still be sampled (said
    // in the report) rather than asking the simulator for a grid it refuses
    const double grid_top = 0.9 * double(kMaxSamples) * ref.omega / 40;
    double hi = m.sweep_top;
    if (hi > grid_top) hi = m.sweep_cap = grid_top;
    const double lo = ref.omega / 4;
    for (int j = 0; j < 12; ++j) freqs.push_back(lo * std::pow(hi / lo, j / 11.0));
    m.linearised = linearised_l2_gain(loop, lo, hi);
  }
  double amplitude = mo.amplitude;
  if (!(amplitude > 0)) {
    double lim = std::numeric_limits<double>::infinity();
    for (double l : loop.torque_limits) lim = std::min(lim, l);
    amplitude = std::isfinite(lim) ? 0.05 * lim : 1.0;
  }
  // r(t) = τ_d(t) − τ_d,N(t) on joint i, evaluated inside each run
  // residual() and the simulation's workspace are per call: runs may go side by side
  // one experiment: its run (job), then its norms from the run's samples (evaluate)
  // a run's metric grid as the simulator accepts it: samples_per_period (at most 0.9·kMaxSamples),
  // the horizon shortened so that the run keeps at most as many samples
  auto fit_to_grid = [&](BatchJob& jb, double samples_per_period) {
    SimulationOptions& o = *jb.options;
    o.samples_per_period = static_cast<int>(std::min<double>(samples_per_period, 0.9 * kMaxSamples));
    const double longest = (0.9 * double(kMaxSamples) - 1) * ref.period() / o.samples_per_period;
    o.t_end = jb.scenario.t_end = std::min(jb.scenario.t_end, longest);
  };
  auto job = [&](bool friction, const std::vector<DisturbanceTerm>& terms, double nu) {
    SimulationOptions o = cs.options;
    o.controller = ControllerKind::RC;
    o.control_rate = 0;  // the theorem's continuous loop
    o.friction = friction ? FrictionMode::On : FrictionMode::Off;
    o.saturate = false;
    o.peak_search = false;  // the norms come from the samples alone
    o.disturbance = terms;
    double horizon = mo.horizon > 0 ? mo.horizon : ref.period();
    if (mo.horizon <= 0 && nu > 0) horizon = std::max(horizon, std::min(20 * 2 * M_PI / nu, 4 * ref.period()));
    o.t_end = horizon;
    Scenario sc = eq;
    sc.t_end = horizon;
    BatchJob jb{std::nullopt, sc, o};
    // at least 40 samples per cycle of the sine, 1000 per reference period (a frequency the user
    // gave beyond the grid is sampled as densely as it allows)
    fit_to_grid(jb, std::max(1000.0, std::ceil(40 * nu / ref.omega)));
    return jb;
  };
  auto evaluate = [&](const std::string& name, const BatchJob& jb, const SimulationResult& run) {
    Data data(n);
    std::vector<double> q(n), qd(n), qdd(n);
    auto residual = [&](double t, std::vector<double>& r) {
      ref.eval(t, q.data(), qd.data(), qdd.data());
      const std::vector<double>& tau = rnea(loop.plant_model, data, q.data(), qd.data(), qdd.data());
      r.assign(tau.begin(), tau.end());
      for (int k = 0; k <= N; ++k) {
        const double c = std::cos(k * ref.omega * t), s = std::sin(k * ref.omega * t);
        for (int i = 0; i < n; ++i)
          if (represented(g, k, i)) r[i] -= h.A[k][i] * c + h.B[k][i] * s;
      }
    };
    L2Experiment e;
    e.name = name;
    e.status = run.status;
    e.horizon = jb.scenario.t_end;
    double yy = 0, ww = 0, rr = 0;
    std::vector<double> res;
    double prev_y = 0, prev_w = 0, prev_r = 0;
    for (std::size_t s = 0; s < run.t.size(); ++s) {
      residual(run.t[s], res);
      double y2 = 0, w2 = 0, r2 = 0;
      // in x = S⁻¹q: y1 = S⁻¹(q̃̇ + αq̃), and the disturbance enters as S d (coordinates.hpp)
      for (int i = 0; i < n; ++i) {
        const double si = g.coordinates.s(i);
        const double y = (run.error_rate[s][i] + g.alpha * run.error[s][i]) / si, w = (run.disturbance[s][i] - res[i]) * si;
        y2 += y * y;
        w2 += w * w;
        r2 += res[i] * res[i];
      }
      if (s > 0) {
        const double dt = run.t[s] - run.t[s - 1];
        yy += 0.5 * dt * (y2 + prev_y);
        ww += 0.5 * dt * (w2 + prev_w);
        rr += 0.5 * dt * (r2 + prev_r);
      }
      prev_y = y2;
      prev_w = w2;
      prev_r = r2;
    }
    e.y1_norm = std::sqrt(yy);
    e.w_norm = std::sqrt(ww);
    e.residual_norm = std::sqrt(rr);
    e.ratio = e.w_norm > 0 ? e.y1_norm / e.w_norm : 0;
    return e;
  };
  auto sine_terms = [&](double nu) {
    std::vector<DisturbanceTerm> terms;
    for (int i = 0; i < n; ++i) terms.push_back({i, 1, amplitude, 0.0, nu});
    return terms;
  };
  auto sine_name = [](double nu) {
    char name[64];
    std::snprintf(name, sizeof name, "sine %.4g rad/s", nu);
    return std::string(name);
  };
  std::vector<DisturbanceTerm> step;
  for (int i = 0; i < n; ++i) step.push_back({i, 1, amplitude, M_PI / 2, 0.0});
  // friction, the sweep and the step are independent runs: a batch on all cores
  std::vector<BatchJob> jobs{job(true, {}, 0)};
  std::vector<std::string> names{"friction"};
  for (double nu : freqs) {
    jobs.push_back(job(false, sine_terms(nu), nu));
    names.push_back(sine_name(nu));
  }
  jobs.push_back(job(false, step, 0));
  names.push_back("step");
  if (m.linearised && !m.linearised->direction.empty()) {
    // the linearisation's worst input: d_i(t) = Re(d_i e^{iνt}) = |d_i| sin(νt + arg d_i + π/2),
    // scaled so that its largest joint carries the sweep's amplitude
    const LinearisedGain& lin = *m.linearised;
    double big = 0;
    for (const auto& d : lin.direction) big = std::max(big, std::abs(d));
    std::vector<DisturbanceTerm> worst;
    for (int i = 0; i < n && big > 0; ++i)
      worst.push_back({i, 1, amplitude * std::abs(lin.direction[i]) / big, std::arg(lin.direction[i]) + M_PI / 2, lin.frequency});
    jobs.push_back(job(false, worst, lin.frequency));
    char name[64];
    std::snprintf(name, sizeof name, "worst direction %.4g rad/s", lin.frequency);
    names.push_back(name);
  }
  BatchOptions keep;
  keep.keep_samples = true;  // the norms integrate the samples
  const std::vector<SimulationResult> runs = simulate_batch(loop, jobs, cs.options, keep);
  for (std::size_t j = 0; j < jobs.size(); ++j) m.experiments.push_back(evaluate(names[j], jobs[j], runs[j]));
  std::vector<BatchJob> experiment_jobs = jobs;  // each experiment's run, for the tightening below
  // sine experiments at the frequencies `nus`, side by side (simulate_batch); their ratios
  auto sines = [&](const std::vector<double>& nus) {
    std::vector<BatchJob> js;
    for (double nu : nus) js.push_back(job(false, sine_terms(nu), nu));
    const std::vector<SimulationResult> rs = simulate_batch(loop, js, cs.options, keep);
    std::vector<double> ratios;
    for (std::size_t j = 0; j < js.size(); ++j) {
      m.experiments.push_back(evaluate(sine_name(nus[j]), js[j], rs[j]));
      experiment_jobs.push_back(js[j]);
      ratios.push_back(m.experiments.back().ratio);
    }
    return ratios;
  };
  auto sine = [&](double nu) { return sines({nu}).front(); };
  std::vector<double> ratio;
  for (std::size_t k = 0; k < freqs.size(); ++k) ratio.push_back(m.experiments[1 + k].ratio);
  // around the largest ratio of the sweep, golden-section search in log ν between its neighbours
  if (mo.frequencies.empty() && freqs.size() >= 3) {
    const std::size_t b = std::max_element(ratio.begin(), ratio.end()) - ratio.begin();
    double lo = std::log(freqs[b == 0 ? 0 : b - 1]), hi = std::log(freqs[std::min(b + 1, freqs.size() - 1)]);
    const double phi = (std::sqrt(5.0) - 1) / 2;
    double x1 = hi - phi * (hi - lo), x2 = lo + phi * (hi - lo);
    // the first two points side by side, then one new point per iteration
    const std::vector<double> first = sines({std::exp(x1), std::exp(x2)});
    double f1 = first[0], f2 = first[1];
    for (int it = 0; it < 4; ++it) {
      if (f1 > f2) {
        hi = x2;
        x2 = x1;
        f2 = f1;
        x1 = hi - phi * (hi - lo);
        f1 = sine(std::exp(x1));
      } else {
        lo = x1;
        x1 = x2;
        f1 = f2;
        x2 = lo + phi * (hi - lo);
        f2 = sine(std::exp(x2));
      }
    }
  }
  // The figures that decide the verdict, resolved: the largest ratio and every ratio above γ, each
  // re-run tighter until it changes by less than kL2Resolution. A ratio above γ may be integration
  // error rather than a counterexample (on the paper case at rtol 1e-2 the deciding ratio settles
  // only after tightening, tests/test_verdicts.cpp): only a resolved one may fail the certificate.
  std::vector<std::size_t> decide;
  std::size_t top = 0;
  for (std::size_t k = 0; k < m.experiments.size(); ++k) {
    if (m.experiments[k].ratio > m.experiments[top].ratio) top = k;
    if (gamma > 0 && !(m.experiments[k].ratio <= gamma)) decide.push_back(k);
  }
  if (!m.experiments.empty() && std::find(decide.begin(), decide.end(), top) == decide.end()) decide.push_back(top);
  std::vector<BatchJob> current;
  for (std::size_t k : decide) current.push_back(experiment_jobs[k]);
  for (L2Experiment& e : m.experiments) e.resolved = true;
  for (std::size_t k : decide) m.experiments[k].resolved = false;
  for (int round = 1; round <= kL2MaxTightenings; ++round) {
    std::vector<std::size_t> open;
    std::vector<BatchJob> tighter;
    for (std::size_t d = 0; d < decide.size(); ++d) {
      if (m.experiments[decide[d]].resolved) continue;
      BatchJob jb = current[d];
      SimulationOptions& o = *jb.options;
      o.rtol = std::max(1e-13, o.rtol / 100);
      o.atol = std::max(1e-15, o.atol / 100);
      o.dt /= 4;
      fit_to_grid(jb, 2.0 * o.samples_per_period);
      current[d] = jb;
      open.push_back(d);
      tighter.push_back(jb);
    }
    if (open.empty()) break;
    const std::vector<SimulationResult> rs = simulate_batch(loop, tighter, cs.options, keep);
    for (std::size_t j = 0; j < open.size(); ++j) {
      L2Experiment& e = m.experiments[decide[open[j]]];
      L2Experiment again = evaluate(e.name, tighter[j], rs[j]);
      if (!again.completed()) continue;  // the tighter run ran out: keep the figure, unresolved
      const double before = e.ratio;
      again.tightenings = round;
      again.ratio_change = before > 0 ? std::fabs(again.ratio - before) / before : (again.ratio > 0 ? 1.0 : 0.0);
      again.resolved = again.ratio_change < kL2Resolution;
      e = again;
    }
  }
  return m;
}

nlohmann::json l2_measurement_json(const L2Measurement& m) {
  using nlohmann::json;
  json ex = json::array();
  for (const auto& e : m.experiments) {
    // a run that did not complete has no norms and no ratio: null, never zeros
    const bool done = e.completed();
    auto measured = [done](double v) { return done ? json(v) : json(nullptr); };
    ex.push_back({{"tightenings", e.tightenings},
                  {"ratio_change", e.ratio_change},
                  {"resolved", e.resolved},
                  {"name", e.name},
                  {"status", e.status},
                  {"horizon", e.horizon},
                  {"y1_norm", measured(e.y1_norm)},
                  {"w_norm", measured(e.w_norm)},
                  {"residual_norm", measured(e.residual_norm)},
                  {"ratio", measured(e.ratio)},
                  {"within_gamma", m.gamma > 0 && done ? json(e.ratio <= m.gamma) : json(nullptr)}});
  }
  return {{"gamma", m.gamma > 0 ? json(m.gamma) : json(nullptr)},
          {"constants", m.constants},
          {"max_ratio", m.max_ratio() > 0 ? json(m.max_ratio()) : json(nullptr)},  // null: no run completed
          {"gamma_over_max_ratio", m.max_ratio() > 0 && m.gamma > 0 ? json(m.gamma / m.max_ratio()) : json(nullptr)},
          {"ok", m.ok()},
          {"unresolved", m.unresolved()},
          {"sweep_top", m.sweep_top},
          {"linearised", m.linearised ? json{{"hinf", m.linearised->hinf},
                                             {"frequency", m.linearised->frequency},
                                             {"at_t", m.linearised->at_t},
                                             {"instants", m.linearised->instants},
                                             {"frequencies", m.linearised->frequencies},
                                             {"method", "max over frozen instants of the reference and frequencies of the largest "
                                                        "singular value of S^-1 G(i nu) S^-1, G the loop linearised on the "
                                                        "reference; an estimate, not a bound"}}
                                      : json(nullptr)},
          {"sweep_cap", m.sweep_cap > 0 ? json(m.sweep_cap) : json(nullptr)},
          {"experiments", ex},
          {"method", "from the equilibrium on the reference (oscillator bank producing the plant's feedforward "
                     "harmonics 0..N), continuous controller; w = d - (tau_d - tau_d,N); ratio = |y1|_2 / |w|_2, "
                     "y1 = qdot_err + alpha q_err, trapezoidal rule on the sample grid"}};
}

std::string l2_measurement_text(const L2Measurement& m) {
  std::ostringstream o;
  char buf[256];
  o << "L2 gain measured from the equilibrium (continuous controller; w = d - (tau_d - tau_d,N))";
  if (m.gamma > 0) {
    std::snprintf(buf, sizeof buf, ", against gamma <= %.6g (constants: %s)", m.gamma, m.constants.c_str());
    o << buf;
  }
  o << ":\n";
  for (const auto& e : m.experiments) {
    if (!e.completed()) {
      std::snprintf(buf, sizeof buf, "  %-22s %s: no ratio (the run did not complete over its %.3g s)\n", e.name.c_str(),
                    e.status.c_str(), e.horizon);
      o << buf;
      continue;
    }
    std::snprintf(buf, sizeof buf, "  %-22s |y1| %.4e  |w| %.4e (|r| %.3e)  ratio %.4e  over %.3g s%s\n", e.name.c_str(),
                  e.y1_norm, e.w_norm, e.residual_norm, e.ratio, e.horizon,
                  m.gamma > 0 && !(e.ratio <= m.gamma)
                      ? (e.resolved ? "  ABOVE GAMMA: the certificate failed" : "  above gamma, UNRESOLVED (see below)")
                      : "");
    o << buf;
    if (e.tightenings > 0) {
      std::snprintf(buf, sizeof buf, "  %-22s %s after %d tightening(s): the last changed it by %.2g%%\n", "", e.resolved ? "resolved" : "NOT resolved",
                    e.tightenings, 100 * e.ratio_change);
      o << buf;
    }
  }
  if (m.linearised) {
    std::snprintf(buf, sizeof buf,
                  "  frozen-time linearisation on the reference: max sigma(S^-1 G S^-1) = %.4e at %.4g rad/s (t = %.3g s); "
                  "an estimate, not a bound (the loop is time-varying and nonlinear)\n",
                  m.linearised->hinf, m.linearised->frequency, m.linearised->at_t);
    o << buf;
  }
  if (m.sweep_cap > 0) {
    std::snprintf(buf, sizeof buf, "  the sweep stops at %.4g rad/s, below 4 sqrt(Kp/mu) = %.4g rad/s: the metric grid's limit\n",
                  m.sweep_cap, m.sweep_top);
    o << buf;
  }
  if (m.unresolved())
    o << "  a ratio above gamma did not settle when the integration was tightened: the measurement is unresolved, "
         "which says nothing against the certificate; raise the case's simulation tolerances\n";
  if (m.gamma > 0 && m.max_ratio() > 0) {
    std::snprintf(buf, sizeof buf, "  largest ratio %.4e: gamma is %.3g times it%s\n", m.max_ratio(), m.gamma / m.max_ratio(),
                  m.gamma / m.max_ratio() > 10 ? " (the theorem is conservative)" : "");
    o << buf;
  }
  return o.str();
}

}  // namespace rcgain
