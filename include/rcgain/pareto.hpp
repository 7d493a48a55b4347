// The design trade-off between the certified L2 gain γ (52)–(53) and the tracking error: the
// front of gain sets that are certified by (38)–(40) with the margin, meet the actuator limits in
// simulation, and of which none has both a smaller γ and a smaller final-period error.
//
// Method (the ε-constraint method, Haimes et al. 1971), on the scalar gains (α, λm{Kp}, λm{Kd})
// with kD1 = (1 + margin)·α·kc1 and KI, Qk, N from the case, as tune sets them:
//  1. the γ end: tune's torque-constrained γ minimum (Ipopt on the smooth problem with simulated
//     torque cuts, minimize_gamma_simulated);
//  2. a starting grid, simulated as one batch (batch.hpp): α and λm{Kp} geometric over the box,
//     λm{Kd} geometric between (40)'s lower end and the largest value that meets every torque limit
//     at the initial instant (where u(0) is exact: the integrator and oscillators are at rest);
//  3. the error end: NLopt COBYLA (derivative-free) minimising log e(α, λm{Kp}, λm{Kd}), where e is
//     the largest final-period max |q − q_d| over the case's scenarios, simulated with the case's
//     friction and control rate, subject to (40) with the margin, λm{Kp} ≥ (1 + margin)c1 (39) and
//     α ≤ kD1's upper end/((1 + margin)kc1) (38) as bounds, the simulated peak torques
//     |u_i| ≤ (1 − torque margin)τmax_i and the exact initial-instant torques; from the best grid
//     two best grid points. No surrogate stands in for e or the torques: each evaluation is a simulation.
//  4. between the ends, γ caps spaced quadratically from γ_min to γ_max (the error falls fastest
//     just above γ_min); at each cap the same COBYLA problem
//     with γ(α, λm{Kp}, λm{Kd}) ≤ cap (analytic), from the best candidate so far under the cap.
//     The caps' problems are independent and run on all cores.
//  5. the front: at each cap the least-error feasible gain set among every simulated candidate
//     with γ ≤ cap (so a point never loses to one another cap's run found), duplicates removed;
//     each is certified (certify_gains) and verified as tune verifies (verify: all scenarios,
//     the RK4 agreement run, the L2 gain measured from the equilibrium against its γ).
#pragma once

#include <atomic>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "rcgain/case.hpp"
#include "rcgain/tune.hpp"

namespace rcgain {

struct ParetoOptions {
  TuneOptions tune;      ///< margins, constants source and bounds, progress (scalar gains only)
  int points = 10;       ///< γ caps, both ends included (≥ 2)
  int grid = 5;          ///< starting-grid values per axis of α and λm{Kp} (λm{Kd} gets grid − 1)
  int max_evals = 40;    ///< COBYLA evaluations (simulations) per cap
  int threads = 0;       ///< 0: every hardware thread
  bool verify_agreement = true;  ///< the RK4 run and the L2 measurement of each point
  /// When set (by another thread), the remaining simulations are skipped and pareto returns
  /// without points, message "cancelled" (rcgain serve stopping while its front is computed).
  const std::atomic<bool>* cancel = nullptr;
};

/// One simulated candidate.
struct ParetoCandidate {
  double alpha = 0, kp = 0, kd = 0;
  double gamma = 0;   ///< certified γ (∞ where δ ≤ 0)
  double error = 0;   ///< largest final-period max error over the scenarios, rad
  std::vector<double> peak_torque;
  bool feasible = false;  ///< (40) with the margin, δ > 0, the torque limits, every run completed
  std::string origin;     ///< "gamma-min", "grid", "error-min", "cap k"
};

struct ParetoPoint {
  std::string role;        ///< "gamma-min" (the γ end: tune's point, or a simulated point at or below its γ), "error-min", or "gamma <= cap"
  double gamma_cap = 0;    ///< the cap it was chosen under (∞ for the error end)
  std::string method;      ///< how its candidate was found, in words
  ParetoCandidate candidate;
  TuneResult result;       ///< gains, certificate, solver summary, verification: as tune's result
  std::vector<double> torque_fraction;  ///< verified peak |u_i| / τmax_i (largest over scenarios)
  double error = 0;        ///< the verification's final-period max error (largest over scenarios)
};

struct ParetoResult {
  bool success = false;  ///< every point certified and verified, and at least 8 of them
  std::string message;
  std::vector<ParetoPoint> points;          ///< γ ascending (error descending)
  std::vector<ParetoCandidate> candidates;  ///< every simulated candidate, for the plot
  std::vector<double> caps;                 ///< the γ caps, ascending
  std::vector<std::string> gain_caps;       ///< the control rate's caps (tune.hpp), in words
  Diagnosis diagnosis;
  int simulations = 0;
  double seconds = 0;
};

/// The front (see above). Throws InputError for options out of range.
ParetoResult pareto(const Case& c, const ParetoOptions& options);

/// The front as JSON (data/schema/pareto.schema.json); each point holds its gain set as tune
/// writes it (gainset_json) under "gain_set".
nlohmann::json pareto_json(const Case& c, const ParetoResult& r);

/// The indices of the candidates no other feasible candidate dominates (γ and error both no
/// larger, one smaller), γ ascending.
std::vector<std::size_t> nondominated(const std::vector<ParetoCandidate>& candidates);

}  // namespace rcgain
