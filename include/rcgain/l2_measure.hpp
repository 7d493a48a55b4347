// The L2 gain of Proposition 4, measured in simulation (docs/method.md (52)–(53)).
//
// The theorem: from zero storage, the map from the disturbance w to y1 = q̃̇ + αq̃ satisfies (in
// coordinates x = S⁻¹q: from S w to S⁻¹y1, coordinates.hpp, which is what is measured)
// ‖y1‖₂ ≤ γ‖w‖₂ over every horizon. Zero storage is the equilibrium of the loop on the
// reference: q = q_d, q̇ = q̇_d and the oscillator bank producing the feedforward
// τ_d(t) = M(q_d)q̈_d + C(q_d, q̇_d)q̇_d + g(q_d) (on the plant) in its harmonics 0..N:
//   y2* = KI z0* + Σ Qk ż_k* = −τ_d,N(t),
//   z0* = −A0/KI,  z_k*(0) = B_k/(Qk kω),  ż_k*(0) = −A_k/Qk
// (τ_d,N = A0 + Σ_k A_k cos kωt + B_k sin kωt; each z_k* is a free oscillation of (12), so it
// stays on the equilibrium). What the bank cannot represent, r = τ_d − τ_d,N, enters the error
// dynamics like a disturbance, so the theorem's w is
//   w(t) = d(t) − r(t),   d the friction and injected torque the plant received.
// Each experiment starts there, integrates to its horizon (continuous controller) and reports
// ‖y1‖₂/‖w‖₂ by the trapezoidal rule on the simulation's sample grid.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "rcgain/l2_linearised.hpp"
#include "rcgain/case_simulation.hpp"
#include "rcgain/simulate.hpp"

namespace rcgain {

struct L2Experiment {
  std::string name;          ///< "friction", "sine 3.2 rad/s", "step"
  std::string status;        ///< the simulation's
  double horizon = 0;        ///< s
  double y1_norm = 0, w_norm = 0;
  double residual_norm = 0;  ///< ‖r‖₂, the feedforward the bank cannot represent (part of w)
  double ratio = 0;          ///< ‖y1‖₂ / ‖w‖₂
  /// Re-run with the integrator's tolerances a hundredfold tighter (RK4: a quarter of the step)
  /// and twice the samples, until the ratio changed by less than kL2Resolution; `tightenings` runs
  /// were made, the last changing it by `ratio_change` (relative). Only the experiments that
  /// decide the verdict are tightened: the largest ratio and any above γ.
  int tightenings = 0;
  double ratio_change = 0;
  bool resolved = true;  ///< false: still changing by more than kL2Resolution after kL2MaxTightenings
  bool completed() const { return status == "completed"; }  ///< a run that did not has no norms and no ratio
};

constexpr double kL2Resolution = 0.01;
constexpr int kL2MaxTightenings = 3;

struct L2Measurement {
  double gamma = 0;   ///< the certificate's bound (0: none given)
  std::string constants;  ///< "certified" or "reported": where γ's constants came from
  std::vector<L2Experiment> experiments;
  /// The sweep's planned top frequency 4√(max s²Kp/μ_x) and, when that is beyond what the metric
  /// grid can sample (40 samples a cycle, at most kMaxSamples a run), the frequency it stopped at.
  double sweep_top = 0, sweep_cap = 0;
  /// With the default sweep: the frozen-time linearisation's figure (l2_linearised.hpp), whose worst
  /// direction and frequency are also run as the experiment "worst direction".
  std::optional<LinearisedGain> linearised;
  double max_ratio() const;  ///< over the runs that completed (0: none did; null in the JSON)
  /// Every run completed and, when γ is given, every ratio ≤ γ — a ratio above γ counts only once
  /// it is resolved (a numerically unresolved figure fails as unresolved, never as the theorem).
  bool ok() const;
  /// Some ratio above γ did not settle under tightening: the measurement, not the certificate, failed.
  bool unresolved() const;
};

struct L2MeasureOptions {
  /// Sine frequencies, rad/s; empty: 12 from ω/4 to 4√(λM{Kp}/μ) (μ the smallest inertia on the
  /// path), logarithmically spaced (the loop's position mode sits near √(Kp/μ)), then six
  /// golden-section steps in log ν around the largest ratio.
  std::vector<double> frequencies;
  double amplitude = 0;  ///< per joint, N m; 0: 5% of the smallest finite torque limit, else 1 N m
  double horizon = 0;    ///< s; 0: one reference period, or 20 cycles of the sine up to 4 periods
};

/// The harmonics 0..N of the plant's feedforward τ_d on the reference, as coefficients
/// A[k][i], B[k][i] (k = 0..N; B[0] = 0), from 4096 samples of a period (exact for harmonics below 2048).
struct FeedforwardHarmonics {
  std::vector<std::vector<double>> A, B;
};
FeedforwardHarmonics feedforward_harmonics(const Model& plant, const Reference& reference, int N);

/// The scenario at the loop's equilibrium (q_d(0), q̇_d(0), the bank at z*) for gains with N oscillators.
Scenario equilibrium_scenario(const ClosedLoop& loop, const FeedforwardHarmonics& h);

/// Runs the experiments (friction alone with the case's friction; sines and a step on every
/// joint with friction off; with the default sweep, a sine along the linearisation's worst
/// direction at its worst frequency) from the equilibrium.
L2Measurement measure_l2_gain(const CaseSimulation& cs, double gamma, const L2MeasureOptions& options = {});

nlohmann::json l2_measurement_json(const L2Measurement& m);
std::string l2_measurement_text(const L2Measurement& m);

}  // namespace rcgain
