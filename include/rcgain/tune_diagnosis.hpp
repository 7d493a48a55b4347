// Why a case cannot be tuned, in numbers a designer can act on.
//
// Every gain set the tuner may return satisfies (38)–(40) with the margin m:
//   λm{Kp} ≥ (1+m) c1,   λm{Kd} ≥ (1+m) r40(α, λm{Kp}),   kD1 = (1+m) α kc1,
// with c1 = kg + kM‖q̈_d‖_M + kc2‖q̇_d‖_M², c2 = kc1‖q̇_d‖_M and r40 the right-hand side of (40).
// Two torques follow from these alone, whatever the search does:
//  * at t = 0 the integrator and the oscillators are at rest, so
//      u_i(0) = −Kp_i q̃_i(0) − (Kd_i + kD1‖q̃̇(0)‖) q̃̇_i(0),
//    and a lower bound of min over the admissible (α, Kp, Kd) of |u_i(0)| is a torque every
//    admissible gain set needs on joint i in that scenario (cells of α × λm{Kp} bounded below
//    by monotonicity, not sampled);
//  * tracking the reference exactly takes τ_d(t) = M(q_d)q̈_d + C(q_d, q̇_d)q̇_d + g(q_d) + friction,
//    whatever the controller: its largest value at 1440 instants of a period (attained, so the
//    true peak is at least that).
// A needed torque above (1 − torque margin)·τmax, or a λm{Kp} bound above the gain box, makes
// the case infeasible for the tuner. Remedies are computed with the same formulas: the largest
// factor on the reference speed (ω → sω: ‖q̇_d‖ → s‖q̇_d‖, ‖q̈_d‖ → s²‖q̈_d‖) or amplitude
// (harmonics × s) that removes every finding, the torque limits that would suffice, and starting
// on the trajectory (u(0) = 0) where the start is what binds.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "rcgain/case.hpp"
#include "rcgain/case_simulation.hpp"
#include "rcgain/simulate.hpp"

namespace rcgain {

struct GainBox;

/// The constants and limits the necessary conditions use.
struct DiagnosisInputs {
  double kg = 0, kM = 0, kc1 = 0, kc2 = 0, lambda_max_M = 0;
  double qd_norm = 0, qdd_norm = 0;  ///< ‖q̇_d‖_M, ‖q̈_d‖_M of the case's reference
  double alpha_lo = 0.05, alpha_hi = 20;
  double kp_hi = 2e4, kd_hi = 2e4;  ///< the case's gain box; the control rate caps it further
  double margin = 0.01, torque_margin = 0.01;
  /// The control rate (Hz, 0: none) and the smallest inertia on the reference (min_inertia_along)
  /// that cap kp_hi, kd_hi (rate_gain_caps).
  double control_rate = 0, mu = 0;
  /// The certificate's coordinates (coordinates.hpp): the gain bounds above, μ and ‖q̇_d‖, ‖q̈_d‖
  /// are in x = S⁻¹q, and joint i's torque carries the gains times 1/s_i².
  Coordinates coordinates;
};

/// One necessary condition that fails.
struct Finding {
  std::string kind;      ///< "initial-torque", "tracking-torque", "kp-box", "kd-box"
  std::string scenario;  ///< for initial-torque
  int joint = -1;        ///< 0-based; -1 when not per joint
  double needed = 0;     ///< N m (torques) or the gain bound
  double limit = 0;      ///< what is available: (1 − torque margin)·τmax, or the box's upper end
  double at_t = 0;       ///< tracking-torque: when, s
  std::string text;      ///< one sentence with the numbers
};

/// A change that would remove every finding (computed, not guessed).
struct Remedy {
  std::string kind;  ///< "speed-scale", "amplitude-scale", "torque-limit", "start-on-trajectory", "control-rate"
  int joint = -1;
  double value = 0;  ///< the factor (≤ 1), the torque limit in N m, or the control rate in Hz
  std::string text;
  /// A control rate followed by tune before it was printed (tune.hpp, TuneOptions::check_rate_remedy):
  /// the rates tuned at, the first at which tune succeeded (0: none, the rate is only necessary),
  /// and what happened, in words (also appended to `text`). Empty when not followed.
  std::vector<double> tried;
  double checked_rate = 0;
  std::string check;
};

struct Diagnosis {
  std::vector<Finding> findings;
  std::vector<Remedy> remedies;
  bool infeasible() const { return !findings.empty(); }
  /// Findings and remedies, one per line, indented.
  std::string text() const;
  nlohmann::json json() const;
};

/// The necessary conditions for the case's reference and scenarios, and remedies when they fail.
Diagnosis diagnose(const CaseSimulation& cs, const DiagnosisInputs& in);

}  // namespace rcgain
