// Gain tuning (tune.hpp).
#include "rcgain/tune.hpp"

#include "rcgain/batch.hpp"
#include "rcgain/control_law.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <sstream>
#include <tuple>

#include "rcgain/error.hpp"
#include "rcgain/gainset.hpp"
#include "rcgain/simulate.hpp"
#include "tune_cuts.hpp"

namespace rcgain {

namespace {

/// (40)'s right-hand side (l2_gain.hpp), short for the constraints below.
double r40(const DesignScalars& c, double a, double kp, double* da, double* dkp) { return condition40_rhs(c, a, kp, da, dkp); }

/// The scalar-gain problem's variables (α, λm{Kp}, λm{Kd}) with their box: (38) with kD1 at most
/// its bound caps α, (39) with margin floors λm{Kp}.
SmoothProblem scalar_gain_box(const DesignScalars& c, const GainBox& box, double margin) {
  const double m1 = 1 + margin;
  SmoothProblem P;
  P.n = 3;
  P.lo = {box.alpha_lo, std::max(box.kp_lo, m1 * c.c1), box.kd_lo};
  P.hi = {std::min(box.alpha_hi, box.kD1_hi / (m1 * c.kc1)), box.kp_hi, box.kd_hi};
  P.scale = {1.0, box.kp_hi, box.kd_hi};
  return P;
}

SolverSummary run(const SmoothProblem& p, const std::string& solver) {
  if (solver == "ipopt") return solve_ipopt(p, 1e-10, 3000);
  return solve_nlopt(p, "slsqp", 1e-10, 5000);
}

}  // namespace

std::vector<const Condition*> short_of_margin(const Certificate& cert, double margin) {
  std::vector<const Condition*> out;
  for (const auto& cd : cert.conditions)
    if (cd.id != "52pd" && !(cd.lhs >= (1 + margin) * cd.rhs * (1 - 1e-9))) out.push_back(&cd);
  return out;
}

double delta_of(const DesignScalars& c, double a, double kp, double kd, double* g) {
  auto t = l2_gain_terms<double>(c.c1, c.c2, c.lambda_max_M, a, kp, kd);
  if (!(t.den > 0)) {
    if (g) g[0] = g[1] = g[2] = 0;
    return -1e6;
  }
  if (g) {
    const double da[3][3] = {{-c.lambda_max_M, kp - c.c1, 2 * c.c2}, {0, a, 0}, {1, 0, 0}};
    for (int v = 0; v < 3; ++v) {
      double dnum = da[v][0] * t.a2 + t.a1 * da[v][1] - 0.5 * t.a3 * da[v][2];
      double dal = v == 0 ? 1.0 : 0.0;
      double dden = da[v][1] + 2 * a * dal * t.a1 + a * a * da[v][0] + dal * t.a3 + a * da[v][2];
      g[v] = (dnum * t.den - t.num * dden) / (t.den * t.den);
    }
  }
  return t.num / t.den;
}

SolverSummary minimize_gamma(const DesignScalars& c, const GainBox& box, double margin, const std::vector<TorqueCut>& cuts,
                             const std::string& solver, bool diagonal, int n, const std::vector<double>& x0) {
  // x = (α, p, d) with p = λm{Kp}, d = λm{Kd}; diagonal: then Kp_1..n, Kd_1..n with Kp_i ≥ p, Kd_i ≥ d.
  SmoothProblem P = scalar_gain_box(c, box, margin);
  P.n = diagonal ? 3 + 2 * n : 3;
  const double m1 = 1 + margin;
  const double kp_lo = P.lo[1];
  for (int k = 0; diagonal && k < 2 * n; ++k) {
    P.lo.push_back(k < n ? kp_lo : box.kd_lo);
    P.hi.push_back(k < n ? box.kp_hi : box.kd_hi);
    P.scale.push_back(k < n ? box.kp_hi : box.kd_hi);
  }
  if (x0.size() == static_cast<std::size_t>(P.n)) {
    P.x0 = x0;
  } else {
    double a0 = std::min(1.0, 0.5 * (P.lo[0] + P.hi[0])), kp0 = std::min(P.hi[1], 2 * kp_lo + 1);
    double kd0 = std::min(P.hi[2], std::max(P.lo[2], 2 * m1 * r40(c, a0, kp0, nullptr, nullptr)));
    P.x0 = {a0, kp0, kd0};
    for (int k = 0; diagonal && k < 2 * n; ++k) P.x0.push_back(k < n ? kp0 : kd0);
  }
  for (int i = 0; i < P.n; ++i) P.x0[i] = std::min(P.hi[i], std::max(P.lo[i], P.x0[i]));
  const double d0 = std::max(1e-12, std::fabs(delta_of(c, P.x0[0], P.x0[1], P.x0[2], nullptr)));
  const int N = P.n;
  P.f = [c, d0, N](const double* x, double* g) {
    double gd[3];
    double v = delta_of(c, x[0], x[1], x[2], g ? gd : nullptr);
    if (g) {
      for (int i = 0; i < N; ++i) g[i] = 0;
      for (int i = 0; i < 3; ++i) g[i] = -gd[i] / d0;
    }
    return -v / d0;  // minimise −δ, i.e. γ = 1/δ
  };
  // (40) with margin: d − (1 + m) R40(α, p) ≥ 0, scaled by the starting Kd
  const double s40 = 1.0 / std::max(1.0, P.x0[2]);
  P.constraints.push_back({"40", [c, m1, s40, N](const double* x, double* g) {
                             double da, dkp;
                             double v = x[2] - m1 * r40(c, x[0], x[1], &da, &dkp);
                             if (g) {
                               for (int i = 0; i < N; ++i) g[i] = 0;
                               g[0] = -m1 * da * s40;
                               g[1] = -m1 * dkp * s40;
                               g[2] = s40;
                             }
                             return v * s40;
                           },
                           0.0, std::numeric_limits<double>::infinity()});
  for (int k = 0; diagonal && k < 2 * n; ++k) {
    const int var = 3 + k, base = k < n ? 1 : 2;
    const double s = 1.0 / (k < n ? box.kp_hi : box.kd_hi);
    P.constraints.push_back({"epigraph", [var, base, s, N](const double* x, double* g) {
                               if (g) {
                                 for (int i = 0; i < N; ++i) g[i] = 0;
                                 g[var] = s;
                                 g[base] = -s;
                               }
                               return (x[var] - x[base]) * s;
                             },
                             0.0, std::numeric_limits<double>::infinity()});
  }
  // torque cuts: u_i of (11) at the cut's state with kD1 = (1 + m) kc1 α, |u| ≤ limit; u is affine
  // in (Kp, Kd, kD1), so its gradient is the law itself at unit gains without the memory
  for (const TorqueCut& t : cuts) {
    const int ip = diagonal ? 3 + t.joint : 1, id = diagonal ? 3 + n + t.joint : 2;
    const double kc = m1 * c.kc1, s = 1.0 / t.limit;
    P.constraints.push_back({"torque", [t, ip, id, kc, s, N](const double* x, double* g) {
                               if (g) {
                                 for (int i = 0; i < N; ++i) g[i] = 0;
                                 g[0] = kc * joint_torque(0.0, 0.0, 1.0, t.e, t.ed, t.nu, 0.0) * s;
                                 g[ip] = joint_torque(1.0, 0.0, 0.0, t.e, t.ed, t.nu, 0.0) * s;
                                 g[id] = joint_torque(0.0, 1.0, 0.0, t.e, t.ed, t.nu, 0.0) * s;
                               }
                               return joint_torque(x[ip], x[id], kc * x[0], t.e, t.ed, t.nu, t.memory) * s;
                             },
                             -1.0, 1.0});
  }
  return run(P, solver);
}

SolverSummary minimize_kd(const DesignScalars& c, double kp, double gamma_target, double margin, const GainBox& box,
                          const std::string& solver) {
  SmoothProblem P;
  P.n = 2;  // (α, d)
  const double m1 = 1 + margin;
  P.lo = {box.alpha_lo, box.kd_lo};
  P.hi = {std::min(box.alpha_hi, box.kD1_hi / (m1 * c.kc1)), box.kd_hi};
  P.scale = {1.0, box.kd_hi};
  P.x0 = {std::min(P.hi[0], 1.0), std::min(P.hi[1], 0.75 * box.kd_hi)};
  P.f = [s = 1.0 / box.kd_hi](const double* x, double* g) {
    if (g) {
      g[0] = 0;
      g[1] = s;
    }
    return x[1] * s;
  };
  // γ ≤ γ*  ⇔  den − γ* num ≤ 0 (with num > 0, implied when den > 0)
  auto t0 = l2_gain_terms<double>(c.c1, c.c2, c.lambda_max_M, P.x0[0], kp, P.x0[1]);
  // scaled by 1/max(1, γ*) as well: a target of 1e300 (which any gain set meets) otherwise makes
  // the constraint and its gradient 1e300 times the others and the solver fails
  const double sg = 1.0 / (std::max(1.0, std::fabs(t0.num)) * std::max(1.0, gamma_target));
  P.constraints.push_back({"gamma", [c, kp, gamma_target, sg](const double* x, double* g) {
                             const double a = x[0], kd = x[1];
                             auto t = l2_gain_terms<double>(c.c1, c.c2, c.lambda_max_M, a, kp, kd);
                             if (g) {
                               // ∂/∂α and ∂/∂kd of den − γ* num
                               const double da1 = -c.lambda_max_M, da2 = kp - c.c1, da3 = 2 * c.c2;
                               double dnum_a = da1 * t.a2 + t.a1 * da2 - 0.5 * t.a3 * da3;
                               double dden_a = da2 + 2 * a * t.a1 + a * a * da1 + t.a3 + a * da3;
                               double dnum_k = t.a2, dden_k = a * a;
                               g[0] = (dden_a - gamma_target * dnum_a) * sg;
                               g[1] = (dden_k - gamma_target * dnum_k) * sg;
                             }
                             return (t.den - gamma_target * t.num) * sg;
                           },
                           -std::numeric_limits<double>::infinity(), 0.0});
  const double s40 = 1.0 / box.kd_hi;
  P.constraints.push_back({"40", [c, kp, m1, s40](const double* x, double* g) {
                             double da, dkp;
                             double v = x[1] - m1 * r40(c, x[0], kp, &da, &dkp);
                             if (g) {
                               g[0] = -m1 * da * s40;
                               g[1] = s40;
                             }
                             return v * s40;
                           },
                           0.0, std::numeric_limits<double>::infinity()});
  return run(P, solver);
}

Gains gains_from(const Gains& base, const std::vector<double>& x, double kc1, double margin, bool diagonal, int n) {
  Gains g = base;
  g.alpha = x[0];
  g.Kp.assign(n, x[1]);
  g.Kd.assign(n, x[2]);
  if (diagonal)
    for (int i = 0; i < n; ++i) {
      g.Kp[i] = std::max(x[1], x[3 + i]);
      g.Kd[i] = std::max(x[2], x[3 + n + i]);
    }
  // x holds the gains in the base's coordinates (λm{Kp_x}, …); in joint space they are
  // S⁻¹Kp_x S⁻¹ (coordinates.hpp). The certificate reads λm{S Kp S} back from these numbers,
  // rounded down, so a last-bit difference from x can only make it more cautious.
  if (!base.coordinates.scale.empty())
    for (int i = 0; i < n; ++i) {
      const double w = damping_weight(base, i);
      g.Kp[i] *= w;
      g.Kd[i] *= w;
    }
  g.kD1 = (1 + margin) * x[0] * kc1;
  return g;
}

std::pair<double, double> rate_gain_caps(double rate, double mu, double margin) {
  const double T = 1 / rate;
  const double kd_max = 2 * mu / (T * (1 + margin));
  const double w = 2 * M_PI * rate / 20;
  const double kp_max = std::min(2 * kd_max / T, mu * w * w);
  return {kp_max, kd_max};
}

TuneSetup tune_setup(const Case& c, const TuneOptions& options, const TuneSetup* same_constants) {
  TuneSetup s;
  s.options = options;
  TuneOptions& o = s.options;  // the case's gain bounds replace the defaults
  const GainBounds& cb = c.tuning_bounds;
  if (cb.alpha) std::tie(o.box.alpha_lo, o.box.alpha_hi) = std::pair((*cb.alpha)[0], (*cb.alpha)[1]);
  if (cb.Kp) std::tie(o.box.kp_lo, o.box.kp_hi) = std::pair((*cb.Kp)[0], (*cb.Kp)[1]);
  if (cb.Kd) std::tie(o.box.kd_lo, o.box.kd_hi) = std::pair((*cb.Kd)[0], (*cb.Kd)[1]);
  if (cb.kD1) std::tie(o.box.kD1_lo, o.box.kD1_hi) = std::pair((*cb.kD1)[0], (*cb.kD1)[1]);
  if (o.box.alpha_lo <= 0) o.box.alpha_lo = 1e-3;
  o.box.alpha_lo = std::max(o.box.alpha_lo, std::min(o.alpha_floor, o.box.alpha_hi));
  double rate_mu = 0;
  const double box_kp_hi = o.box.kp_hi, box_kd_hi = o.box.kd_hi;
  if (c.control_rate > 0) {
    // the smallest inertia along the reference: gains that break the caps with it have an
    // unstable sampled mode there (a necessary condition; no λm{M} search needed)
    // in the certificate's coordinates: the modes of M_x = S M S (coordinates.hpp)
    const double mu = min_inertia_along(build_model(c.robot), c.reference, 64, c.coordinates);
    rate_mu = mu;
    std::ostringstream m;
    if (mu > 0) {
      const auto [kp_max, kd_max] = rate_gain_caps(c.control_rate, mu, o.margin);
      o.box.kp_hi = std::min(o.box.kp_hi, kp_max);
      o.box.kd_hi = std::min(o.box.kd_hi, kd_max);
      m << "control rate " << c.control_rate << " Hz, min_t lambda_min(" << (c.coordinates.identity() ? "M" : "S M S")
        << "(q_d(t))) = " << mu << (c.coordinates.identity() ? " kg m^2" : "") << ": lambda_min(Kd" << (c.coordinates.identity() ? "" : "_x") << ") <= " << kd_max
        << " (zero-order-hold stability of the fastest mode, kd T/mu < 2), lambda_min(Kp" << (c.coordinates.identity() ? "" : "_x") << ") <= " << kp_max
        << " (its natural frequency below 1/20 of the sampling frequency)";
    } else {
      m << "control rate " << c.control_rate << " Hz stated, but M(q_d(t)) is singular on the reference: no cap";
    }
    s.gain_caps.push_back(m.str());
  }
  auto say = [&](const std::string& text) {
    if (o.progress) o.progress(text);
  };
  for (const std::string& cap : s.gain_caps) say(cap);
  CertifyOptions co;
  co.source = o.constants;
  co.bounds = o.bounds;
  co.form = o.form;
  co.given_bounds = o.given_bounds;
  co.bounds_file = o.bounds_file;
  if (same_constants) {
    // the same robot, reference and constants options (another rate or α floor): nothing to search again
    s.constants = same_constants->constants;
    s.qd = same_constants->qd;
    s.qdd = same_constants->qdd;
  } else {
    say(o.given_bounds ? "bound constants from " + o.bounds_file : "certifying the bound constants");
    s.constants = design_constants(c, co, &s.qd, &s.qdd);
  }
  s.design = certify_gains(s.constants, gain_scalars(c.gains), o.constants).design();
  s.sim = case_simulation(c);
  s.torque_margin = o.torque_margin >= 0 ? o.torque_margin : (s.sim.torque_margin > 0 ? s.sim.torque_margin : 0.01);
  {
    DiagnosisInputs di;
    for (const UsedConstant& k : s.constants) {
      if (k.name == "kg") di.kg = k.value;
      else if (k.name == "kM") di.kM = k.value;
      else if (k.name == "kc1") di.kc1 = k.value;
      else if (k.name == "kc2") di.kc2 = k.value;
      else if (k.name == "lambda_max_M") di.lambda_max_M = k.value;
    }
    di.qd_norm = s.qd.upper;
    di.qdd_norm = s.qdd.upper;
    di.alpha_lo = o.box.alpha_lo;
    di.alpha_hi = o.box.alpha_hi;
    di.kp_hi = box_kp_hi;  // the diagnosis applies the rate's caps itself
    di.kd_hi = box_kd_hi;
    di.margin = o.margin;
    di.torque_margin = s.torque_margin;
    di.control_rate = c.control_rate;
    di.mu = rate_mu;
    di.coordinates = c.coordinates;
    if (o.constants == ConstantsSource::Certified || (c.reported.kg && c.reported.kM && c.reported.kc1 && c.reported.kc2)) {
      say("checking the necessary conditions");
      s.diagnosis = diagnose(s.sim, di);
    }
  }
  return s;
}

TuneResult TuneSetup::result() const {
  TuneResult r;
  r.torque_limits = sim.loop.torque_limits;
  r.diagnosis = diagnosis;
  r.gain_caps = gain_caps;
  return r;
}

Certificate TuneSetup::certificate(const Gains& g) const {
  Certificate cert = certify_gains(constants, gain_scalars(g), options.constants);
  cert.qd_dot = qd;
  cert.qd_ddot = qdd;
  cert.bounds_file = options.given_bounds ? options.bounds_file : "";
  cert.coordinates = g.coordinates;
  return cert;
}

VerifyOptions TuneSetup::verify_options(const Certificate& cert) const {
  VerifyOptions vo;
  vo.check_agreement = options.verify_agreement;
  vo.torque_margin = torque_margin;
  vo.max_wall_seconds = max_wall_seconds;
  // the certificate made from the setup's constants for exactly these gains; its γ is held to the
  // L2 gain measured from the equilibrium (Proposition 4)
  vo.certificate = cert;
  vo.measure_l2 = options.verify_agreement && cert.certified && cert.gamma;
  return vo;
}

std::vector<double> minimize_gamma_simulated(const Case& c, const TuneSetup& setup, TuneResult& res) {
  const TuneOptions& o = setup.options;
  const DesignScalars& dc = setup.design;
  const CaseSimulation& cs = setup.sim;
  const double tm = setup.torque_margin;
  const int n = c.robot.dof();
  auto say = [&](const std::string& text) {
    if (o.progress) o.progress(text);
  };
  // Ipopt on the smooth surrogate, cuts refined by simulation
  // The initial instant of every scenario gives exact cuts before any simulation: there the
  // integrator and oscillators are at rest, so u(0) = −Kp q̃(0) − Kd q̃̇(0) − kD1‖q̃̇(0)‖q̃̇(0).
  std::vector<TorqueCut> cuts = initial_torque_cuts(c, cs, tm);
  std::vector<double> best_x, last;
  SolverSummary best_solver;
  double best_gamma = std::numeric_limits<double>::infinity();
  std::vector<double> closest_peak;
  double closest_excess = std::numeric_limits<double>::infinity();
  for (int it = 1; it <= o.max_outer; ++it) {
    SolverSummary s = minimize_gamma(dc, o.box, o.margin, cuts, "ipopt", o.diagonal, n, last);
    res.solver = s;
    res.outer_iterations = it;
    if (s.x.empty()) break;
    last = s.x;
    Gains g = gains_from(c.gains, s.x, dc.kc1, o.margin, o.diagonal, n);
    // a candidate counts only when it keeps the margins on (38)–(40) and δ > 0
    Certificate cand = setup.certificate(g);  // with the bounds file and norms recorded (a closest attempt is written)
    const bool conditions_ok = cand.certified && s.success && short_of_margin(cand, o.margin).empty();
    TorqueCheck tc = check_torques(cs, g, tm);
    tc.ok = tc.ok && conditions_ok;
    double gamma = cand.gamma ? *cand.gamma : std::numeric_limits<double>::infinity();
    double excess = 0;
    for (int i = 0; i < n; ++i) excess = std::max(excess, tc.peak[i] / ((1 - tm) * cs.loop.torque_limits[i]));
    std::ostringstream m;
    m << "iteration " << it << ": gamma " << gamma << (tc.ok ? " feasible" : " infeasible") << ", peak torques";
    for (double p : tc.peak) m << " " << p;
    m << " (" << cuts.size() << " cuts; " << s.solver << ": " << s.status << ")";
    if (std::isfinite(best_gamma) || tc.ok) m << "; best feasible gamma " << std::min(best_gamma, tc.ok ? gamma : best_gamma);
    say(m.str());
    if (excess < closest_excess || res.gains.Kp.empty()) {
      closest_excess = excess;
      closest_peak = tc.peak;
      res.gains = g;
      res.certificate = cand;
      res.have_attempt = true;
    }
    // The first iterate that meets the limits in simulation solves the surrogate with every cut
    // so far: stop there (Kelley's cutting planes; a cut taken on the iterate's own trajectory
    // is exact at that iterate, so an infeasible iterate is always cut off).
    bool settled = false;
    if (tc.ok) {
      settled = true;
      if (gamma < best_gamma) {
        best_gamma = gamma;
        best_x = s.x;
        best_solver = s;
      }
    }
    if (settled) break;
    std::size_t before = cuts.size();
    add_cuts(tc, cs.loop.gains, cs.loop.torque_limits, tm, c.reference.period(), cuts);
    if (tc.ok && cuts.size() == before) break;  // nothing binds: the smooth optimum is feasible
    if (!tc.ok && cuts.size() == before) break;  // no cut to add: give up
  }
  if (best_x.empty()) {
    res.success = false;
    if (res.have_attempt) {  // shown, never returned as a success: no agreement run, status "failed"
      say("simulating the closest attempt");
      VerifyOptions vo;
      vo.check_agreement = false;
      vo.torque_margin = tm;
      vo.certificate = res.certificate;
      res.verification = verify(c, res.gains, vo);
    }
    res.peak_torque = closest_peak;
    std::ostringstream m;
    m << "no gain set meets (38)-(40) with the margin " << o.margin << " and the torque limits (margin " << tm
      << ") in simulation";
    if (res.have_attempt) {
      m << "; the closest attempt (alpha " << res.certificate.gains.alpha << ", lambda_min(Kp) " << res.certificate.gains.kp
        << ", lambda_min(Kd) " << res.certificate.gains.kd << ") had peak torques";
      for (int i = 0; i < n; ++i) m << " " << (closest_peak.empty() ? 0.0 : closest_peak[i]) << "/" << cs.loop.torque_limits[i];
      m << " N m";
      for (const Condition* cd : short_of_margin(res.certificate, o.margin))
        m << "; (" << cd->id << ") short: " << cd->lhs << " against " << (1 + o.margin) * cd->rhs << " with the margin";
    }
    res.message = m.str();
    return {};
  }
  res.solver = best_solver;
  return best_x;
}

void certify_and_verify(const Case& c, const TuneSetup& setup, const std::vector<double>& x, bool diagonal, TuneResult& res) {
  const TuneOptions& o = setup.options;
  auto say = [&](const std::string& text) {
    if (o.progress) o.progress(text);
  };
  const int n = c.robot.dof();
  res.gains = gains_from(c.gains, x, setup.design.kc1, o.margin, diagonal, n);
  if (x.size() >= 3 && x[1] >= o.box.kp_hi * (1 - 1e-6)) res.at_box.push_back("Kp");
  if (x.size() >= 3 && x[2] >= o.box.kd_hi * (1 - 1e-6)) res.at_box.push_back("Kd");
  res.certificate = setup.certificate(res.gains);
  say("verifying in simulation");
  res.verification = verify(c, res.gains, setup.verify_options(res.certificate));
  res.peak_torque = res.verification->scenarios.front().peak_torque;
  const bool margins_ok = res.certificate.certified && short_of_margin(res.certificate, o.margin).empty();
  res.success = margins_ok && res.verification->pass() && res.solver.success;
  if (!res.success) {
    std::ostringstream m;
    if (!res.solver.success) m << "the solver did not converge (" << res.solver.status << "); ";
    if (!margins_ok) {
      m << "the result does not keep the requested " << o.margin << " margin on (38)-(40):";
      for (const auto& cd : res.certificate.conditions) m << " (" << cd.id << ") ratio " << cd.ratio();
      m << "; ";
    }
    if (!res.verification->pass()) {
      m << "the result failed verification in simulation";
      if (res.verification->l2 && !res.verification->l2->ok())
        m << " (the measured L2 gain " << res.verification->l2->max_ratio() << " exceeds the certificate's gamma "
          << res.verification->l2->gamma << ": a failed certificate)";
    }
    res.message = m.str();
  }
}

namespace {

/// One tuning run with the options' box (tune below adds the search on α's lower end).
TuneResult tune_with_setup(const Case& c, const TuneSetup& setup) {
  const auto t0 = std::chrono::steady_clock::now();
  const TuneOptions& o = setup.options;
  const DesignScalars& dc = setup.design;
  const CaseSimulation& cs = setup.sim;
  const double tm = setup.torque_margin;
  const int n = c.robot.dof();
  TuneResult res = setup.result();
  auto say = [&](const std::string& text) {
    if (o.progress) o.progress(text);
  };
  if (o.diagnose_only) {
    res.message = res.diagnosis.infeasible() ? "the necessary conditions fail" : "the necessary conditions hold";
    return res;
  }

  std::vector<double> x;
  if (o.target_gamma) {
    // the paper's form
    const double kp = o.kp ? *o.kp : c.gains.lambda_min_Kp_x();
    res.solver = minimize_kd(dc, kp, *o.target_gamma, o.margin, o.box, o.solver == "nlopt" ? "nlopt" : "ipopt");
    x = {res.solver.x[0], kp, res.solver.x[1]};
    res.outer_iterations = 1;
  } else if (o.solver == "nlopt") {
    // COBYLA with the simulated peak torques as constraints
    SmoothProblem P = scalar_gain_box(dc, o.box, o.margin);
    const double m1 = 1 + o.margin;
    P.x0 = {std::min(1.0, P.hi[0]), std::min(P.hi[1], 1.5 * P.lo[1]), 0};
    P.x0[2] = std::min(P.hi[2], 1.5 * m1 * r40(dc, P.x0[0], P.x0[1], nullptr, nullptr));
    std::map<std::vector<double>, TorqueCheck> cache;
    auto torques = [&](const double* xx) -> const TorqueCheck& {
      std::vector<double> key(xx, xx + 3);
      auto it = cache.find(key);
      if (it == cache.end()) {
        it = cache.emplace(key, check_torques(cs, gains_from(c.gains, key, dc.kc1, o.margin, false, n), tm)).first;
        std::ostringstream m;
        m << "nlopt evaluation " << cache.size() << ": alpha " << key[0] << ", Kp " << key[1] << ", Kd " << key[2]
          << ", peak torques";
        for (double p : it->second.peak) m << " " << p;
        say(m.str());
      }
      return it->second;
    };
    P.f = [dc](const double* xx, double*) { return -delta_of(dc, xx[0], xx[1], xx[2], nullptr); };
    P.constraints.push_back({"40", [dc, m1](const double* xx, double*) { return xx[2] - m1 * r40(dc, xx[0], xx[1], nullptr, nullptr); },
                             0.0, std::numeric_limits<double>::infinity()});
    for (int i = 0; i < n; ++i) {
      if (!std::isfinite(cs.loop.torque_limits[i])) continue;
      const double lim = (1 - tm) * cs.loop.torque_limits[i];
      P.constraints.push_back({"torque", [&, i, lim](const double* xx, double*) { return torques(xx).peak[i] / lim; },
                               -std::numeric_limits<double>::infinity(), 1.0});
    }
    res.solver = solve_nlopt(P, "cobyla", 1e-4, 120);
    x = res.solver.x;
    // COBYLA stops on the constraint boundary within its own tolerance, so its last point may
    // exceed a limit by a hair: take the best point it evaluated that meets every limit in
    // simulation and (40) with the margin (as the cutting-plane branch accepts only such points)
    const TorqueCheck& last = torques(x.data());
    if (!last.ok) {
      double best = -std::numeric_limits<double>::infinity();
      for (const auto& [key, tc] : cache) {
        if (!tc.ok || key[2] < m1 * r40(dc, key[0], key[1], nullptr, nullptr)) continue;
        const double d = delta_of(dc, key[0], key[1], key[2], nullptr);
        if (d > best) {
          best = d;
          x = key;
        }
      }
    }
    res.outer_iterations = res.solver.iterations;
  } else {
    // Ipopt on the smooth surrogate, cuts refined by simulation
    x = minimize_gamma_simulated(c, setup, res);
    if (x.empty()) {
      res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      return res;
    }
  }
  certify_and_verify(c, setup, x, o.diagonal && !o.target_gamma && o.solver != "nlopt", res);
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

TuneResult tune_with_box(const Case& c, const TuneOptions& options, const TuneSetup* same_constants) {
  return tune_with_setup(c, tune_setup(c, options, same_constants));
}

std::string fmt_rate(double hz) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.4g Hz", hz);
  return buf;
}

/// The gains are certified and every scenario completed within its torque limits, but some
/// scenario missed the tracking criterion (its error had not come down within the run).
bool only_tracking_missed(const TuneResult& r) {
  if (r.success || !r.certificate.certified || !r.verification) return false;
  bool missed = false;
  for (const ScenarioVerdict& s : r.verification->scenarios) {
    if (s.status != "completed" || !s.torque_ok || !s.agreement_ok) return false;
    missed = missed || !s.error_ok;
  }
  return missed;
}

}  // namespace

/// The rate remedy followed before it is printed: tune again with the case's control rate set to
/// the rate the necessary conditions need (the same constants, every scenario sampled at that rate;
/// no agreement run or L2 measurement, which do not depend on the rate), and while that fails at
/// four times the rate, up to 1 MHz. The remedy then says what happened at each rate tried:
/// checked where tune succeeded, necessary only where it did not.
void check_rate_remedy(const Case& c, const TuneOptions& options, const TuneSetup& setup, TuneResult& r) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(options.remedy_check_seconds);
  for (Remedy& m : r.diagnosis.remedies) {
    if (m.kind != "control-rate" || !(m.value > 0)) continue;
    std::ostringstream note;
    for (double rate = m.value; rate <= 1e6 * (1 + 1e-12); rate = std::min(4 * rate, rate < 1e6 ? 1e6 : 4e6)) {
      const double left = std::chrono::duration<double>(deadline - std::chrono::steady_clock::now()).count();
      if (left <= 0) {
        note << "not followed to " << fmt_rate(rate) << " (the " << options.remedy_check_seconds
             << " s budget for following the advice ran out); ";
        break;
      }
      if (options.progress) options.progress("following the diagnosis: tuning again at " + fmt_rate(rate));
      Case at = c;
      at.control_rate = rate;
      TuneOptions o = options;
      o.verify_agreement = false;
      o.check_rate_remedy = false;
      TuneSetup s = tune_setup(at, o, &setup);
      const double own = s.sim.options.max_wall_seconds;  // 0: none
      s.max_wall_seconds = s.sim.options.max_wall_seconds = own > 0 ? std::min(own, left) : left;
      const TuneResult t = tune_with_setup(at, s);
      m.tried.push_back(rate);
      if (t.success) {
        m.checked_rate = rate;
        char buf[300];
        std::snprintf(buf, sizeof buf, "checked: at %s tune certifies alpha %.4g, lambda_min(Kp_x) %.4g, lambda_min(Kd_x) %.4g and their sampled simulation passes",
                      fmt_rate(rate).c_str(), t.gains.alpha, t.certificate.gains.kp, t.certificate.gains.kd);
        note << buf;
        break;
      }
      note << "at " << fmt_rate(rate) << " tune still fails (" << t.message << "); ";
    }
    m.check = note.str();
    if (m.checked_rate == 0) m.check += "necessary only: no rate tried gave a gain set that passes";
    m.text += "; " + m.check;
  }
}

TuneResult tune(const Case& c, const TuneOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  const TuneSetup first = tune_setup(c, options);
  TuneResult r = tune_with_setup(c, first);
  if (!r.success && r.diagnosis.infeasible() && !options.diagnose_only && options.check_rate_remedy &&
      options.remedy_check_seconds > 0)
    check_rate_remedy(c, options, first, r);
  // γ is nearly flat in α (the Panda at β = 0.5 with bounds of 60 s: 0.0214 at α = 0.5, 0.0250 at 2),
  // while α is the rate at which the memory learns: ż0 = q̃̇ + αq̃ drives the integrator and the
  // oscillators, so at the γ-optimal α on the box's lower end the error of a real arm may still be
  // coming down when the run ends. Then α's lower end is raised fourfold at a time and the whole
  // tuning repeated (certified and verified as before), until a result passes or the box ends.
  if (options.target_gamma || !only_tracking_missed(r)) return r;
  double floor = r.gains.alpha;
  const double hi = c.tuning_bounds.alpha ? (*c.tuning_bounds.alpha)[1] : options.box.alpha_hi;
  std::vector<double> tried;
  while (only_tracking_missed(r) && 4 * floor <= hi) {
    floor *= 4;
    tried.push_back(floor);
    if (options.progress) options.progress("the tracking error had not converged: alpha >= " + std::to_string(floor));
    TuneOptions o = options;
    o.alpha_floor = floor;
    TuneResult next = tune_with_box(c, o, &first);
    if (next.success || only_tracking_missed(next)) r = std::move(next);
    else break;
  }
  r.alpha_floors = std::move(tried);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace rcgain
