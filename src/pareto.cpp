// The γ–tracking-error front (pareto.hpp).
#include "rcgain/pareto.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include "rcgain/batch.hpp"
#include "rcgain/control_law.hpp"
#include "rcgain/error.hpp"
#include "rcgain/l2_gain.hpp"

namespace rcgain {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// Simulates candidates of one case: its scenarios with the case's friction, control rate and
/// integrator, the repetitive controller, metrics only.
class Evaluator {
 public:
  Evaluator(const Case& c, const TuneSetup& s, const std::atomic<bool>* cancel) : c_(c), s_(s), m1_(1 + s.options.margin), cancel_(cancel) {
    cuts_ = initial_torque_cuts(c, s.sim, s.torque_margin);
    options_ = s.sim.options;
    options_.controller = ControllerKind::RC;
    options_.keep_samples = false;
  }

  Gains gains(double a, double kp, double kd) const {
    return gains_from(c_.gains, {a, kp, kd}, s_.design.kc1, s_.options.margin, false, c_.robot.dof());
  }

  /// γ (∞ where δ ≤ 0) and whether (40) holds with the margin (and δ > 0), by the certificate
  /// itself, so a candidate called feasible here is one certify_gains certifies.
  std::pair<double, bool> certified(double a, double kp, double kd) const {
    const Certificate cert = certify_gains(s_.constants, gain_scalars(gains(a, kp, kd)), s_.options.constants);
    const bool ok = cert.certified && cert.gamma && short_of_margin(cert, s_.options.margin).empty();
    return {cert.gamma ? *cert.gamma : kInf, ok};
  }

  /// The candidates' simulations as one batch on `threads` threads.
  std::vector<ParetoCandidate> run(const std::vector<std::array<double, 3>>& xs, const std::string& origin, int threads) const {
    if (cancelled()) {  // infeasible without a simulation: the optimisers run out at once
      std::vector<ParetoCandidate> out(xs.size());
      for (std::size_t k = 0; k < xs.size(); ++k) {
        out[k].alpha = xs[k][0], out[k].kp = xs[k][1], out[k].kd = xs[k][2];
        out[k].gamma = out[k].error = kInf;
        out[k].peak_torque.assign(c_.robot.dof(), kInf);
        out[k].origin = origin;
      }
      return out;
    }
    std::vector<BatchJob> jobs;
    for (const auto& x : xs) {
      const Gains g = gains(x[0], x[1], x[2]);
      for (const Scenario& sc : s_.sim.scenarios) jobs.push_back({g, sc, std::nullopt});
    }
    BatchOptions bo;
    bo.threads = threads;
    const std::vector<SimulationResult> runs = simulate_batch(s_.sim.loop, jobs, options_, bo);
    const std::size_t ns = s_.sim.scenarios.size();
    const int n = c_.robot.dof();
    std::vector<ParetoCandidate> out;
    for (std::size_t k = 0; k < xs.size(); ++k) {
      ParetoCandidate p;
      p.alpha = xs[k][0];
      p.kp = xs[k][1];
      p.kd = xs[k][2];
      p.origin = origin;
      bool ok = true;
      std::tie(p.gamma, ok) = certified(p.alpha, p.kp, p.kd);
      p.peak_torque.assign(n, 0.0);
      for (std::size_t j = 0; j < ns; ++j) {
        const SimulationResult& r = runs[k * ns + j];
        ok = ok && r.ok() && torque_violations(r, s_.sim.loop.torque_limits, s_.torque_margin).empty();
        p.error = std::max(p.error, r.ok() ? r.final_period_max_error : kInf);
        for (int i = 0; i < n; ++i) p.peak_torque[i] = std::max(p.peak_torque[i], r.ok() ? r.peak_torque[i] : kInf);
      }
      p.feasible = ok && std::isfinite(p.error);
      out.push_back(std::move(p));
    }
    return out;
  }

  /// The λm{Kd} window at (α, λm{Kp}): from (40) with the margin (and the box's lower end) to the
  /// largest value meeting every initial-instant torque cut and the box's upper end; empty
  /// (lo > hi) where none.
  std::pair<double, double> kd_window(double a, double kp) const {
    double lo = std::max(s_.options.box.kd_lo, m1_ * condition40_rhs(s_.design, a, kp));
    double hi = s_.options.box.kd_hi;
    const double kD1 = m1_ * a * s_.design.kc1;
    for (const TorqueCut& t : cuts_) {
      // u(kd) = A + B kd, |u| ≤ limit
      const double A = joint_torque(kp, 0.0, kD1, t.e, t.ed, t.nu, 0.0), B = joint_torque(0.0, 1.0, 0.0, t.e, t.ed, t.nu, 0.0);
      if (B == 0) {
        if (std::fabs(A) > t.limit) return {1, 0};
        continue;
      }
      const double k1 = (-t.limit - A) / B, k2 = (t.limit - A) / B;
      lo = std::max(lo, std::min(k1, k2));
      hi = std::min(hi, std::max(k1, k2));
    }
    return {lo, hi};
  }

  /// The initial-instant torques |u_i(0)| / limit (exact; ≤ 1 is required) at a candidate.
  double initial_excess(double a, double kp, double kd) const {
    double worst = 0;
    const double kD1 = m1_ * a * s_.design.kc1;
    for (const TorqueCut& t : cuts_) worst = std::max(worst, std::fabs(joint_torque(kp, kd, kD1, t.e, t.ed, t.nu, 0.0)) / t.limit);
    return worst;
  }

  double m1() const { return m1_; }
  bool cancelled() const { return cancel_ && cancel_->load(); }
  const TuneSetup& setup() const { return s_; }

 private:
  const Case& c_;
  const TuneSetup& s_;
  double m1_;
  const std::atomic<bool>* cancel_;
  std::vector<TorqueCut> cuts_;
  SimulationOptions options_;
};

/// COBYLA's run at one γ cap (∞: the error end), in x = (ln α, ln λm{Kp}, ln λm{Kd}).
struct CapRun {
  SolverSummary solver;
  std::vector<ParetoCandidate> evaluated;
};

CapRun minimize_error(const Evaluator& ev, double cap, const ParetoCandidate& start, int max_evals, const std::string& origin) {
  const TuneSetup& s = ev.setup();
  const GainBox& b = s.options.box;
  const double m1 = ev.m1();
  CapRun out;
  std::map<std::array<double, 3>, std::size_t> cache;  // COBYLA asks f and each constraint at one x
  auto at = [&](const double* y) -> const ParetoCandidate& {
    const std::array<double, 3> key{y[0], y[1], y[2]};
    auto it = cache.find(key);
    if (it == cache.end()) {
      auto c = ev.run({{std::exp(y[0]), std::exp(y[1]), std::exp(y[2])}}, origin, 1);
      out.evaluated.push_back(std::move(c.front()));
      it = cache.emplace(key, out.evaluated.size() - 1).first;
    }
    return out.evaluated[it->second];
  };
  SmoothProblem P;
  P.n = 3;
  P.lo = {std::log(b.alpha_lo), std::log(std::max(b.kp_lo, m1 * s.design.c1)), std::log(std::max(b.kd_lo, 1e-9))};
  P.hi = {std::log(std::min(b.alpha_hi, b.kD1_hi / (m1 * s.design.kc1))), std::log(b.kp_hi), std::log(b.kd_hi)};
  P.scale = {1, 1, 1};
  P.x0 = {std::log(start.alpha), std::log(start.kp), std::log(start.kd)};
  P.f = [&](const double* y, double*) {
    const ParetoCandidate& c = at(y);
    return std::log(std::isfinite(c.error) ? std::max(c.error, 1e-15) : 1e3);
  };
  if (std::isfinite(cap))
    P.constraints.push_back({"gamma", [&s, cap](const double* y, double*) {
                               return std::max(-1e3, cap * delta_of(s.design, std::exp(y[0]), std::exp(y[1]), std::exp(y[2])) - 1);
                             },
                             0.0, kInf});
  P.constraints.push_back({"40", [&s, m1](const double* y, double*) {
                             const double r = condition40_rhs(s.design, std::exp(y[0]), std::exp(y[1]));
                             return std::isfinite(r) ? std::max(-1e3, 1 - m1 * r / std::exp(y[2])) : -1e3;
                           },
                           0.0, kInf});
  P.constraints.push_back({"initial torque", [&ev](const double* y, double*) {
                             return ev.initial_excess(std::exp(y[0]), std::exp(y[1]), std::exp(y[2]));
                           },
                           -kInf, 1.0});
  const std::vector<double>& lim = s.sim.loop.torque_limits;
  for (std::size_t i = 0; i < lim.size(); ++i) {
    if (!std::isfinite(lim[i])) continue;
    const double l = (1 - s.torque_margin) * lim[i];
    P.constraints.push_back({"torque", [&at, i, l](const double* y, double*) { return std::min(10.0, at(y).peak_torque[i] / l); }, -kInf, 1.0});
  }
  out.solver = solve_nlopt(P, "cobyla", 1e-3, max_evals);
  return out;
}

/// Least-error feasible candidate with γ ≤ cap; -1 where none.
long best_under(const std::vector<ParetoCandidate>& pool, double cap) {
  long best = -1;
  for (std::size_t k = 0; k < pool.size(); ++k) {
    const ParetoCandidate& p = pool[k];
    if (!p.feasible || !(p.gamma <= cap * (1 + 1e-12))) continue;
    if (best < 0 || p.error < pool[best].error || (p.error == pool[best].error && p.gamma < pool[best].gamma)) best = static_cast<long>(k);
  }
  return best;
}

std::string fmt(double v) {
  std::ostringstream m;
  m.precision(4);
  m << v;
  return m.str();
}

}  // namespace

std::vector<std::size_t> nondominated(const std::vector<ParetoCandidate>& cands) {
  std::vector<std::size_t> out;
  for (std::size_t i = 0; i < cands.size(); ++i) {
    if (!cands[i].feasible) continue;
    bool dominated = false;
    for (std::size_t j = 0; j < cands.size() && !dominated; ++j) {
      if (j == i || !cands[j].feasible) continue;
      const bool le = cands[j].gamma <= cands[i].gamma && cands[j].error <= cands[i].error;
      const bool lt = cands[j].gamma < cands[i].gamma || cands[j].error < cands[i].error;
      dominated = le && lt;
    }
    if (!dominated) out.push_back(i);
  }
  std::sort(out.begin(), out.end(), [&](auto a, auto b) { return cands[a].gamma < cands[b].gamma; });
  return out;
}

ParetoResult pareto(const Case& c, const ParetoOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  if (options.points < 2 || options.points > 100) throw InputError("", "points", "must be between 2 and 100");
  if (options.grid < 2 || options.grid > 20) throw InputError("", "grid", "must be between 2 and 20");
  if (options.max_evals < 5 || options.max_evals > 10000) throw InputError("", "max_evals", "must be between 5 and 10000");
  if (options.tune.diagonal) throw InputError("", "diagonal", "the front is computed for scalar gains only");
  const int threads = batch_threads(options.threads, 1u << 20);
  std::mutex say_mutex;
  auto say = [&](const std::string& text) {
    if (!options.tune.progress) return;
    std::lock_guard<std::mutex> lock(say_mutex);
    options.tune.progress(text);
  };
  TuneOptions to = options.tune;
  to.progress = say;
  const TuneSetup setup = tune_setup(c, to);
  ParetoResult res;
  res.gain_caps = setup.gain_caps;
  res.diagnosis = setup.diagnosis;
  auto finish = [&](const std::string& message) {
    res.message = message;
    res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return res;
  };
  const Evaluator ev(c, setup, options.cancel);
  std::vector<ParetoCandidate>& pool = res.candidates;

  // 1. the γ end: tune's torque-constrained minimum
  say("the gamma end: tune's torque-constrained gamma minimum");
  TuneResult gmin = setup.result();
  const std::vector<double> xg = minimize_gamma_simulated(c, setup, gmin);
  if (xg.empty()) return finish("no gain set meets (38)-(40) and the torque limits: " + gmin.message);
  const SolverSummary gamma_solver = gmin.solver;
  for (ParetoCandidate& p : ev.run({{xg[0], xg[1], xg[2]}}, "gamma-min", 1)) pool.push_back(std::move(p));
  if (!pool.front().feasible) return finish("tune's gamma minimum did not meet the limits when simulated again");
  const double gamma_min = pool.front().gamma;

  if (ev.cancelled()) return finish("cancelled");

  // 2. the starting grid
  const GainBox& b = setup.options.box;
  const double m1 = ev.m1();
  const double a_lo = b.alpha_lo, a_hi = std::min(b.alpha_hi, b.kD1_hi / (m1 * setup.design.kc1));
  const double p_lo = std::max({b.kp_lo, m1 * setup.design.c1, 1e-9}), p_hi = b.kp_hi;
  auto geo = [](double lo, double hi, int k, int n) { return n == 1 ? std::sqrt(lo * hi) : lo * std::pow(hi / lo, double(k) / (n - 1)); };
  std::vector<std::array<double, 3>> grid;
  const int G = options.grid;
  for (int i = 0; i < G; ++i)
    for (int j = 0; j < G; ++j) {
      const double a = geo(a_lo, a_hi, i, G), kp = geo(p_lo, p_hi, j, G);
      const auto [k_lo, k_hi] = ev.kd_window(a, kp);
      if (!(k_lo > 0) || !(k_lo <= k_hi)) continue;
      for (int k = 0; k < G - 1; ++k) grid.push_back({a, kp, geo(k_lo, k_hi, k, G - 1)});
    }
  say("the starting grid: " + std::to_string(grid.size()) + " gain sets meeting (40) and the initial torque limits, simulated on " +
      std::to_string(threads) + " threads");
  for (ParetoCandidate& p : ev.run(grid, "grid", threads)) pool.push_back(std::move(p));

  // runs COBYLA at each cap on all cores, each from the best candidate under its cap in `pool` as it is now
  std::vector<SolverSummary> summaries;
  auto run_caps = [&](const std::vector<double>& caps, const std::vector<ParetoCandidate>& starts, const std::string& what) {
    std::vector<CapRun> runs(caps.size());
    std::atomic<std::size_t> next{0};
    const std::size_t first = summaries.size();  // run r's candidates are marked "what r" (1-based, over all runs)
    auto worker = [&] {
      for (std::size_t k = next++; k < caps.size(); k = next++) {
        runs[k] = minimize_error(ev, caps[k], starts[k], options.max_evals, what + " " + std::to_string(first + k + 1));
        say(what + (std::isfinite(caps[k]) ? " gamma <= " + fmt(caps[k]) : "") + ": " + std::to_string(runs[k].evaluated.size()) +
            " simulations, " + runs[k].solver.status);
      }
    };
    std::vector<std::thread> pool_threads;
    for (int t = 1; t < std::min<int>(threads, static_cast<int>(caps.size())); ++t) pool_threads.emplace_back(worker);
    worker();
    for (std::thread& t : pool_threads) t.join();
    for (CapRun& r : runs) {
      for (ParetoCandidate& p : r.evaluated) pool.push_back(std::move(p));
      summaries.push_back(r.solver);
    }
    return runs;
  };

  // 3. the error end: from the two best grid points (two, not one per thread: the front must not
  // depend on the machine)
  std::vector<ParetoCandidate> starts;
  {
    std::vector<std::size_t> order;
    for (std::size_t k = 0; k < pool.size(); ++k)
      if (pool[k].feasible) order.push_back(k);
    std::sort(order.begin(), order.end(), [&](auto x, auto y) { return pool[x].error < pool[y].error; });
    for (std::size_t k = 0; k < order.size() && starts.size() < 2; ++k) starts.push_back(pool[order[k]]);
  }
  say("the error end: COBYLA on the simulated error from " + std::to_string(starts.size()) + " grid point(s)");
  run_caps(std::vector<double>(starts.size(), kInf), starts, "error-min");
  if (ev.cancelled()) return finish("cancelled");
  const long e_best = best_under(pool, kInf);
  const double gamma_max = pool[e_best].gamma;

  // 4. the caps between
  const int K = options.points;
  res.caps.resize(K);
  // the error falls fastest just above γ_min (where the torque limits bind hardest): the caps
  // are spaced quadratically from it, γ_k = γ_min + (γ_max − γ_min)(k/(K − 1))²
  for (int k = 0; k < K; ++k) {
    const double f = double(k) / (K - 1);
    res.caps[k] = gamma_min + std::max(0.0, gamma_max - gamma_min) * f * f;
  }
  res.caps.back() = gamma_max;
  if (gamma_max > gamma_min * (1 + 1e-9) && K > 2) {
    std::vector<double> inner(res.caps.begin() + 1, res.caps.end() - 1);
    std::vector<ParetoCandidate> from;
    for (double cap : inner) from.push_back(pool[best_under(pool, cap)]);
    say("the caps between: " + std::to_string(inner.size()) + " COBYLA runs on " + std::to_string(threads) + " threads");
    run_caps(inner, from, "cap");
  }

  if (ev.cancelled()) {
    res.candidates.clear();
    return finish("cancelled");
  }

  // 5. the front: at each cap the least-error candidate under it
  auto select = [&] {
    std::vector<long> chosen;
    for (double cap : res.caps) {
      const long i = best_under(pool, cap);
      if (i >= 0 && std::find(chosen.begin(), chosen.end(), i) == chosen.end()) chosen.push_back(i);
    }
    // an error equal to a smaller-γ choice's is dominated by it
    std::sort(chosen.begin(), chosen.end(), [&](long x, long y) { return pool[x].gamma < pool[y].gamma; });
    std::vector<long> kept;
    for (long i : chosen)
      if (kept.empty() || pool[i].error < pool[kept.back()].error) kept.push_back(i);
    return kept;
  };
  std::vector<long> kept = select();
  // Where caps gave the same point (the front is flat there, or steep between two caps), a cap at
  // the γ midpoint of each of the widest gaps in ln(error) between neighbours fills it in: up to
  // three rounds, as many caps per round as threads, until there are kMinPoints distinct points.
  constexpr std::size_t kMinPoints = 8;
  for (int round = 0; round < 3 && kept.size() < std::min<std::size_t>(kMinPoints, K) && kept.size() >= 2; ++round) {
    std::vector<std::pair<double, std::size_t>> gaps;  // (ln-error gap, its lower neighbour in kept)
    for (std::size_t k = 0; k + 1 < kept.size(); ++k) gaps.push_back({std::log(pool[kept[k]].error / pool[kept[k + 1]].error), k});
    std::sort(gaps.rbegin(), gaps.rend());
    std::vector<double> extra;
    std::vector<ParetoCandidate> from;
    for (std::size_t k = 0; k < gaps.size() && static_cast<int>(extra.size()) < std::max(2, threads); ++k) {
      // the cap halfway in γ, started from the neighbours' gains' geometric mean (between them on
      // the front where it is smooth)
      const ParetoCandidate &lo = pool[kept[gaps[k].second]], &hi = pool[kept[gaps[k].second + 1]];
      extra.push_back(0.5 * (lo.gamma + hi.gamma));
      ParetoCandidate mid;
      mid.alpha = std::sqrt(lo.alpha * hi.alpha);
      mid.kp = std::sqrt(lo.kp * hi.kp);
      mid.kd = std::sqrt(lo.kd * hi.kd);
      from.push_back(mid);
    }
    say("filling the front's widest gaps: " + std::to_string(extra.size()) + " more caps");
    run_caps(extra, from, "cap");
    res.caps.insert(res.caps.end(), extra.begin(), extra.end());
    std::sort(res.caps.begin(), res.caps.end());
    kept = select();
  }
  // COBYLA also simulates points beyond its cap: one of them may have a smaller error than the
  // error end (at a larger γ); then it is the error end, under a cap of its own
  const long e_end = best_under(pool, kInf);
  if (pool[e_end].gamma > res.caps.back()) {
    res.caps.push_back(pool[e_end].gamma);
    kept = select();
  }
  res.simulations = static_cast<int>(pool.size());
  const std::string problem = "NLopt COBYLA (derivative-free) in (ln alpha, ln lambda_min(Kp), ln lambda_min(Kd)), kD1 = (1 + " +
                              fmt(setup.options.margin) +
                              ") alpha kc1: minimise ln of the simulated final-period max error (the case's friction, "
                              "scenarios and control rate; no surrogate) s.t. (40) with the margin, (39) and (38) as bounds, "
                              "the simulated peak torques and the exact initial-instant torques within (1 - " +
                              fmt(setup.torque_margin) + ") tau_max";
  // the setup the points are verified with: the options' agreement choice, no progress lines
  TuneSetup verify_setup = setup;
  verify_setup.options.verify_agreement = options.verify_agreement;
  verify_setup.options.progress = nullptr;
  bool all_ok = true;
  int index = 0;
  for (long i : kept) {
    if (ev.cancelled()) {
      res.points.clear();
      return finish("cancelled");
    }
    const ParetoCandidate& p = pool[i];
    ParetoPoint pt;
    pt.candidate = p;
    const double cap = [&] {
      for (double cp : res.caps)
        if (p.gamma <= cp * (1 + 1e-12)) return cp;
      return kInf;
    }();
    pt.gamma_cap = i == e_end ? kInf : cap;
    // the γ end is "gamma-min" whichever run found it: tune's Ipopt minimum holds only to Ipopt's
    // tolerance, and a COBYLA run under the first cap (γ_min itself) may simulate a point a few
    // parts in 10⁹ below it with a smaller error, which then dominates it
    const bool gamma_end = cap == res.caps.front();  // caps.front() is γ_min, tune's point's own γ
    pt.role = gamma_end ? "gamma-min" : (i == e_end ? "error-min" : "gamma <= " + fmt(cap));
    pt.result = setup.result();
    if (p.origin == "gamma-min") {
      pt.result.solver = gamma_solver;
      pt.result.outer_iterations = gmin.outer_iterations;
      pt.method = "tune's problem: Ipopt maximising delta of (52)-(53) over (alpha, lambda_min(Kp), lambda_min(Kd)) under (40) with "
                  "the margin and linear torque cuts frozen at the largest simulated torques (Kelley's cutting planes, " +
                  std::to_string(gmin.outer_iterations) + (gmin.outer_iterations == 1 ? " simulation)" : " simulations)");
    } else {
      // the COBYLA run that simulated it
      const std::size_t space = p.origin.rfind(' ');
      const std::size_t from_run = space == std::string::npos ? summaries.size() : std::stoul(p.origin.substr(space + 1)) - 1;
      if (p.origin != "grid" && from_run < summaries.size()) pt.result.solver = summaries[from_run];
      else pt.result.solver = {"grid", "starting grid point", true, 1, 0, {p.alpha, p.kp, p.kd}, 0};
      pt.result.outer_iterations = 1;
      pt.method = (p.origin == "grid" ? std::string("a starting-grid point (") + std::to_string(grid.size()) + " simulated); better than every "
                                      : problem + "; found by the run '" + p.origin + "', chosen as the least-error of all ") +
                  std::to_string(pool.size()) + " simulated gain sets with gamma <= " + (std::isfinite(pt.gamma_cap) ? fmt(pt.gamma_cap) : "any");
    }
    ++index;
    say("verifying point " + std::to_string(index) + " of " + std::to_string(kept.size()) + " (gamma " + fmt(p.gamma) + ", error " +
        fmt(p.error) + ")");
    const auto tv = std::chrono::steady_clock::now();
    certify_and_verify(c, verify_setup, {p.alpha, p.kp, p.kd}, false, pt.result);
    pt.result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - tv).count();
    const int n = c.robot.dof();
    pt.torque_fraction.assign(n, 0.0);
    pt.error = 0;
    if (pt.result.verification)
      for (const ScenarioVerdict& v : pt.result.verification->scenarios) {
        pt.error = std::max(pt.error, v.final_period_max_error);
        for (int j = 0; j < n; ++j)
          if (std::isfinite(setup.sim.loop.torque_limits[j]))
            pt.torque_fraction[j] = std::max(pt.torque_fraction[j], v.peak_torque[j] / setup.sim.loop.torque_limits[j]);
      }
    all_ok = all_ok && pt.result.success;
    res.points.push_back(std::move(pt));
  }
  res.success = all_ok && res.points.size() >= 8;
  std::ostringstream m;
  m << res.points.size() << " points from gamma " << fmt(res.points.front().candidate.gamma) << " (error "
    << fmt(res.points.front().error) << " rad) to gamma " << fmt(res.points.back().candidate.gamma) << " (error "
    << fmt(res.points.back().error) << " rad), " << res.simulations << " simulations";
  if (!all_ok) m << "; some points failed verification (see each point's status)";
  if (res.points.size() < 8) m << "; fewer than 8 distinct points: the front is short (ask for more --points)";
  return finish(m.str());
}

nlohmann::json pareto_json(const Case& c, const ParetoResult& r) {
  using json = nlohmann::json;
  auto num = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  json j;
  j["schema_version"] = 1;
  j["status"] = r.success ? "complete" : "incomplete";
  j["message"] = r.message;
  j["method"] = "epsilon-constraint: tune's gamma minimum, a starting grid, COBYLA on the simulated error at gamma caps (pareto.hpp)";
  json caps = json::array();
  for (double v : r.caps) caps.push_back(num(v));
  j["gamma_caps"] = caps;
  j["simulations"] = r.simulations;
  j["seconds"] = r.seconds;
  j["gain_limits"] = r.gain_caps;
  json pts = json::array();
  for (const ParetoPoint& p : r.points) {
    json q;
    q["role"] = p.role;
    q["gamma_cap"] = num(p.gamma_cap);
    q["gamma"] = num(p.result.certificate.gamma ? *p.result.certificate.gamma : p.candidate.gamma);
    q["final_period_max_error"] = p.error;
    q["torque_fraction"] = p.torque_fraction;
    q["alpha"] = p.candidate.alpha;
    q["lambda_min_Kp"] = p.candidate.kp;
    q["lambda_min_Kd"] = p.candidate.kd;
    q["status"] = p.result.success ? "certified" : "failed";
    q["method"] = p.method;
    if (p.result.verification) {
      q["controller"] = p.result.verification->timing;
      q["sampled_data"] = p.result.verification->control_rate > 0
                              ? json{{"rate", p.result.verification->control_rate}, {"verdict", p.result.verification->pass() ? "pass" : "fail"}}
                              : json(nullptr);
      q["velocity_loop_min_rate"] = p.result.verification->velocity_loop_min_rate;
    }
    q["gain_set"] = gainset_json(c, p.result);
    pts.push_back(q);
  }
  j["points"] = pts;
  json cands = json::array();
  for (const ParetoCandidate& p : r.candidates)
    cands.push_back({{"alpha", p.alpha}, {"lambda_min_Kp", p.kp}, {"lambda_min_Kd", p.kd}, {"gamma", num(p.gamma)}, {"error", num(p.error)},
                     {"feasible", p.feasible}, {"origin", p.origin}});
  j["candidates"] = cands;
  return j;
}

}  // namespace rcgain
