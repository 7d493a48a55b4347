#include "rcgain/tune_diagnosis.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "rcgain/control_law.hpp"
#include "rcgain/dynamics.hpp"
#include "rcgain/tune.hpp"

namespace rcgain {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// The reference with its speed (ω → sω) or its amplitude (harmonics × s) scaled.
struct Scaling {
  double speed = 1, amplitude = 1;
  Reference apply(const Reference& r) const {
    Reference out = r;
    out.omega *= speed;
    for (Harmonic& h : out.harmonics) {
      for (double& v : h.a) v *= amplitude;
      for (double& v : h.b) v *= amplitude;
    }
    return out;
  }
  /// ‖q̇_d‖_M and ‖q̈_d‖_M scale exactly: (s_w s_a, s_w² s_a).
  double qd_factor() const { return speed * amplitude; }
  double qdd_factor() const { return speed * speed * amplitude; }
};

/// The upper ends of λm{Kp}, λm{Kd} at a control rate: the case's box, capped by the rate
/// (rate_gain_caps) when one is stated.
struct Limits {
  double kp_hi = 0, kd_hi = 0;
};
Limits limits_at(const DiagnosisInputs& in, double rate) {
  Limits l{in.kp_hi, in.kd_hi};
  if (rate > 0 && in.mu > 0) {
    const auto [kp_max, kd_max] = rate_gain_caps(rate, in.mu, in.margin);
    l.kp_hi = std::min(l.kp_hi, kp_max);
    l.kd_hi = std::min(l.kd_hi, kd_max);
  }
  return l;
}

/// A lower bound of (40)'s right-hand side over α ∈ [a0, a1], λm{Kp} ∈ [k0, k1] (k0 > c1): with
/// D = kp − c1, r40 = c1²/(4αD) + c1c2/D + αc2²/D + αλM + c2, each term monotone in α and in D.
double r40_lower(const DesignScalars& d, double a0, double a1, double k1) {
  const double D = k1 - d.c1;
  return d.c1 * d.c1 / (4 * a1 * D) + d.c1 * d.c2 / D + a0 * d.c2 * d.c2 / D + a0 * d.lambda_max_M + d.c2;
}

/// A lower bound of min |kp e + (kd + (1+m) α kc1 ν) ė| over the admissible (α, kp, kd): the
/// (α, kp) range cut into cells (α log-spaced, kp denser near its bound); on each cell kp and
/// K = kd + kD1 ν range over intervals (K's lower end from r40_lower), so |u| is bounded below by
/// its corners (0 when they straddle 0). Cells where even the lower end of (40) exceeds the box are
/// empty. Not a sampled minimum: every admissible gain set lies in some cell.
double min_initial_torque(double e, double ed, double nu, const DesignScalars& ds, const DiagnosisInputs& in,
                          const Limits& lim) {
  if (e == 0 && ed == 0) return 0;
  const double m1 = 1 + in.margin, kp_lo = m1 * ds.c1;
  if (!(kp_lo < lim.kp_hi)) return kInf;  // reported as a kp-box finding
  double best = kInf;
  constexpr int kA = 240, kK = 200;
  auto alpha_at = [&](int i) { return in.alpha_lo * std::pow(in.alpha_hi / in.alpha_lo, i / double(kA)); };
  auto kp_at = [&](int i) { return kp_lo + (lim.kp_hi - kp_lo) * std::pow(i / double(kK), 3); };
  for (int ia = 0; ia < kA; ++ia) {
    const double a0 = alpha_at(ia), a1 = alpha_at(ia + 1);
    for (int ik = 0; ik < kK; ++ik) {
      const double k0 = kp_at(ik), k1 = kp_at(ik + 1);
      const double kd_lo = m1 * r40_lower(ds, a0, a1, k1);
      if (!(kd_lo <= lim.kd_hi)) continue;
      const double K0 = kd_lo + m1 * a0 * in.kc1 * nu, K1 = lim.kd_hi + m1 * a1 * in.kc1 * nu;  // kd + kD1 ν
      // u(0) of (11) with the oscillators at rest, kD1 ν folded into the damping: affine in (Kp, K),
      // so its extremes over the cell are at the corners
      const double c[4] = {joint_torque(k0, K0, 0.0, e, ed, nu, 0.0), joint_torque(k0, K1, 0.0, e, ed, nu, 0.0),
                           joint_torque(k1, K0, 0.0, e, ed, nu, 0.0), joint_torque(k1, K1, 0.0, e, ed, nu, 0.0)};
      const double lo = *std::min_element(c, c + 4), hi = *std::max_element(c, c + 4);
      best = std::min(best, lo <= 0 && hi >= 0 ? 0.0 : std::min(std::fabs(lo), std::fabs(hi)));
    }
  }
  return best * (1 - 1e-12);  // the corners' rounding
}

/// min over α ∈ [α_lo, α_hi] of (40)'s right-hand side at λm{Kp} = kp: A/α + Bα + C with
/// A = c1²/(4D), B = c2²/D + λM, C = c1c2/D + c2 (D = kp − c1), minimised at α = √(A/B) clamped.
double min_r40_over_alpha(const DesignScalars& d, double kp, double alpha_lo, double alpha_hi) {
  const double D = kp - d.c1;
  const double A = d.c1 * d.c1 / (4 * D), B = d.c2 * d.c2 / D + d.lambda_max_M;
  const double a = B > 0 ? std::clamp(std::sqrt(A / B), alpha_lo, alpha_hi) : alpha_hi;
  return condition40_rhs(d, a, kp);
}

std::string joint_name(int i) { return "joint " + std::to_string(i + 1); }

std::string fmt(double v, int prec = 4) {
  std::ostringstream s;
  s.precision(prec);
  s << v;
  return s.str();
}

/// Findings of the necessary conditions for a scaled reference under the gain limits `lim`.
std::vector<Finding> findings_for(const CaseSimulation& cs, const DiagnosisInputs& in, const Scaling& sc, const Limits& lim) {
  std::vector<Finding> out;
  const int n = static_cast<int>(cs.loop.torque_limits.size());
  const double qn = in.qd_norm * sc.qd_factor(), qqn = in.qdd_norm * sc.qdd_factor();
  const double c1 = in.kg + in.kM * qqn + in.kc2 * qn * qn, c2 = in.kc1 * qn;
  const DesignScalars ds{c1, c2, in.kc1, in.lambda_max_M};
  const double m1 = 1 + in.margin;
  if (!(m1 * c1 < lim.kp_hi)) {
    Finding f;
    f.kind = "kp-box";
    f.needed = m1 * c1;
    f.limit = lim.kp_hi;
    f.text = "(39) with the margin needs lambda_min(Kp) >= " + fmt(f.needed) + " (c1 = " + fmt(c1) +
             "), above the gain box's Kp <= " + fmt(lim.kp_hi);
    out.push_back(f);
    return out;  // nothing else is meaningful without an admissible Kp
  }
  {
    // r40 falls as kp grows: its least value in the box is at kp_hi, at the best α
    const double kd_min = m1 * min_r40_over_alpha(ds, lim.kp_hi, in.alpha_lo, in.alpha_hi) * (1 - 1e-12);
    if (!(kd_min <= lim.kd_hi)) {
      Finding f;
      f.kind = "kd-box";
      f.needed = kd_min;
      f.limit = lim.kd_hi;
      f.text = "(40) with the margin needs lambda_min(Kd) >= " + fmt(kd_min) + " at best, above the gain box's Kd <= " +
               fmt(lim.kd_hi);
      out.push_back(f);
      // no gain set in the box meets (38)-(40): a least start torque over that empty set (∞) says
      // nothing; the exact-tracking torques below still do
    }
  }
  const bool admissible = out.empty();
  const Reference ref = sc.apply(cs.loop.reference);
  std::vector<double> limit(n);
  for (int i = 0; i < n; ++i) limit[i] = (1 - in.torque_margin) * cs.loop.torque_limits[i];
  // the torque at t = 0 of every scenario
  for (const Scenario& s0 : cs.scenarios) {
    if (!admissible) break;
    const Scenario s = s0.initial == "state" ? s0 : scenario_state(s0.name, s0.initial, ref);
    std::vector<double> qr(n), vr(n);
    ref.eval(0.0, qr.data(), vr.data(), static_cast<double*>(nullptr));
    // in x = S⁻¹q: joint i's u(0) = −(kp_x e_i + kd_x ė_i + kD1 ν ė_i)/s_i², ν = ‖S⁻¹ė‖
    Gains metric;
    metric.coordinates = in.coordinates;
    std::vector<double> ed(n);
    for (int i = 0; i < n; ++i) ed[i] = s.qd0[i] - vr[i];
    const double nu = damping_norm(metric, n, ed.data());
    for (int i = 0; i < n; ++i) {
      if (!std::isfinite(limit[i])) continue;
      const double w = damping_weight(metric, i);
      const double u = min_initial_torque(w * (s.q0[i] - qr[i]), w * ed[i], nu, ds, in, lim);
      if (u > limit[i]) {
        Finding f;
        f.kind = "initial-torque";
        f.scenario = s0.name;
        f.joint = i;
        f.needed = u;
        f.limit = limit[i];
        f.text = "scenario '" + s0.name + "', " + joint_name(i) + ": every gain set meeting (38)-(40) needs |u(0)| >= " +
                 fmt(u) + " N m (position error " + fmt(s.q0[i] - qr[i]) + " rad, velocity error " +
                 fmt(s.qd0[i] - vr[i]) + " rad/s at t = 0), above " + fmt(limit[i]) + " N m";
        out.push_back(f);
      }
    }
  }
  // the torque of exact tracking, over one period
  Data data(n);
  constexpr int kSamples = 1440;
  std::vector<double> peak(n, 0.0), at(n, 0.0), q(n), v(n), acc(n);
  for (int k = 0; k < kSamples; ++k) {
    const double t = ref.period() * k / kSamples;
    ref.eval(t, q.data(), v.data(), acc.data());
    const std::vector<double>& tau = rnea(cs.loop.plant_model, data, q.data(), v.data(), acc.data());
    for (int i = 0; i < n; ++i) {
      double ti = tau[i];
      if (cs.options.friction == FrictionMode::On) {
        ti += cs.options.Fv[i] * v[i];
        if (v[i] != 0) ti += cs.options.Fc[i] * (v[i] > 0 ? 1.0 : -1.0);
      }
      if (std::fabs(ti) > peak[i]) {
        peak[i] = std::fabs(ti);
        at[i] = t;
      }
    }
  }
  for (int i = 0; i < n; ++i)
    if (peak[i] > limit[i]) {
      Finding f;
      f.kind = "tracking-torque";
      f.joint = i;
      f.needed = peak[i];
      f.limit = limit[i];
      f.at_t = at[i];
      f.text = joint_name(i) + ": tracking the reference exactly takes |tau| = " + fmt(peak[i]) + " N m at t = " +
               fmt(at[i], 3) + " s (inertia, Coriolis, gravity, friction), above " + fmt(limit[i]) + " N m";
      out.push_back(f);
    }
  return out;
}

/// The largest s in (0, 1] with no finding when `which` scales the reference by s; 0 if none.
double largest_scale(const CaseSimulation& cs, const DiagnosisInputs& in, bool speed) {
  auto ok = [&](double s) {
    Scaling sc;
    (speed ? sc.speed : sc.amplitude) = s;
    return findings_for(cs, in, sc, limits_at(in, in.control_rate)).empty();
  };
  double lo = 1e-3;
  if (!ok(lo)) return 0;
  double hi = 1;
  for (int it = 0; it < 30 && hi - lo > 1e-4; ++it) {
    const double mid = 0.5 * (lo + hi);
    (ok(mid) ? lo : hi) = mid;
  }
  return lo;
}

}  // namespace

Diagnosis diagnose(const CaseSimulation& cs, const DiagnosisInputs& in) {
  Diagnosis d;
  d.findings = findings_for(cs, in, Scaling{}, limits_at(in, in.control_rate));
  if (d.findings.empty()) return d;
  const bool box = std::any_of(d.findings.begin(), d.findings.end(),
                               [](const Finding& f) { return f.kind == "kp-box" || f.kind == "kd-box"; });
  // start on the trajectory: every initial-torque finding of a scenario at rest disappears (u(0) = 0)
  bool start_binds = false, only_start = true;
  for (const Finding& f : d.findings) {
    if (f.kind == "initial-torque") start_binds = true;
    else only_start = false;
  }
  if (start_binds) {
    Remedy r;
    r.kind = "start-on-trajectory";
    r.value = 0;
    r.text = "start on the trajectory (scenario initial \"moving\": q = q_d(0), qdot = qdot_d(0), so u(0) = 0)" +
             std::string(only_start ? ": this alone removes every finding" : ": removes the initial-torque findings");
    d.remedies.push_back(r);
  }
  for (bool speed : {true, false}) {
    const double s = largest_scale(cs, in, speed);
    Remedy r;
    r.kind = speed ? "speed-scale" : "amplitude-scale";
    r.value = s;
    if (s > 0)
      r.text = std::string(speed ? "slow the reference to omega = " + fmt(s * cs.loop.reference.omega) + " rad/s (x" + fmt(s, 3) + ")"
                                 : "scale every harmonic's amplitude by " + fmt(s, 3)) +
               ": every necessary condition then holds";
    else {
      Scaling still;
      (speed ? still.speed : still.amplitude) = 1e-3;
      const std::vector<Finding> left = findings_for(cs, in, still, limits_at(in, in.control_rate));
      r.text = std::string(speed ? "no slower reference" : "no smaller amplitude") + " suffices: with the reference " +
               (speed ? "1000 times slower" : "1000 times smaller") + ", still " +
               (left.empty() ? std::string("infeasible") : left.front().text);
    }
    d.remedies.push_back(r);
  }
  if (box && in.control_rate > 0 && in.mu > 0) {
    // the rate whose caps (rate_gain_caps) admit a gain set meeting every necessary condition
    auto ok_at = [&](double rate) { return findings_for(cs, in, Scaling{}, limits_at(in, rate)).empty(); };
    Remedy r;
    r.kind = "control-rate";
    if (ok_at(1e6)) {
      double lo = in.control_rate, hi = 1e6;
      for (int it = 0; it < 60 && hi / lo > 1.001; ++it) {
        const double mid = std::sqrt(lo * hi);
        (ok_at(mid) ? hi : lo) = mid;
      }
      r.value = hi;
      r.text = "a control rate of at least " + fmt(hi) + " Hz (now " + fmt(in.control_rate) +
               " Hz; its gain limits use the smallest inertia on the reference, " + fmt(in.mu) +
               " kg m^2): every necessary condition then holds";
    } else {
      r.value = 0;
      // which limit binds even then: the first necessary condition still failing at 1 MHz
      const std::vector<Finding> left = findings_for(cs, in, Scaling{}, limits_at(in, 1e6));
      r.text = "no control rate up to 1 MHz suffices: at 1 MHz, still " +
               (left.empty() ? std::string("infeasible") : left.front().text);
    }
    d.remedies.push_back(r);
  }
  if (!box) {
    std::vector<double> need(cs.loop.torque_limits.size(), 0.0);
    for (const Finding& f : d.findings)
      if (f.joint >= 0) need[f.joint] = std::max(need[f.joint], f.needed / (1 - in.torque_margin));
    for (std::size_t i = 0; i < need.size(); ++i)
      if (need[i] > 0) {
        Remedy r;
        r.kind = "torque-limit";
        r.joint = static_cast<int>(i);
        r.value = need[i];
        r.text = joint_name(r.joint) + ": a torque limit of at least " + fmt(need[i]) + " N m (now " +
                 fmt(cs.loop.torque_limits[i]) + ")";
        d.remedies.push_back(r);
      }
  }
  return d;
}

std::string Diagnosis::text() const {
  std::ostringstream s;
  if (!findings.empty()) s << "  necessary conditions that fail (for every gain set the theorem admits):\n";
  for (const Finding& f : findings) s << "    - " << f.text << "\n";
  if (!remedies.empty())
    s << "  what the necessary conditions need (each checked against them before it is printed; necessary, not "
         "sufficient, unless it says it was followed and checked):\n";
  for (const Remedy& r : remedies) s << "    - " << r.text << "\n";
  return s.str();
}

nlohmann::json Diagnosis::json() const {
  nlohmann::json j;
  j["feasible"] = findings.empty();
  nlohmann::json fs = nlohmann::json::array(), rs = nlohmann::json::array();
  for (const Finding& f : findings) {
    nlohmann::json x = {{"kind", f.kind}, {"needed", f.needed}, {"limit", f.limit}, {"text", f.text}};
    if (!f.scenario.empty()) x["scenario"] = f.scenario;
    if (f.joint >= 0) x["joint"] = f.joint + 1;
    if (f.kind == "tracking-torque") x["at_t"] = f.at_t;
    fs.push_back(x);
  }
  for (const Remedy& r : remedies) {
    nlohmann::json x = {{"kind", r.kind}, {"value", r.value}, {"text", r.text}};
    if (r.joint >= 0) x["joint"] = r.joint + 1;
    if (!r.tried.empty())
      x["followed"] = {{"rates_tuned", r.tried},
                       {"checked_rate", r.checked_rate > 0 ? nlohmann::json(r.checked_rate) : nlohmann::json(nullptr)},
                       {"result", r.check}};
    rs.push_back(x);
  }
  j["findings"] = fs;
  j["remedies"] = rs;
  return j;
}

}  // namespace rcgain
