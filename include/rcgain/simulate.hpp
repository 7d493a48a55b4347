// Closed-loop simulation of the robot (1) under the repetitive controller (11)–(13), PID or
// computed torque, with friction, actuator limits and model mismatch; metrics of the tracking.
//
// Coulomb friction with the exact sign is a discontinuous right-hand side. rcgain integrates it
// as an event-driven switched system: each joint has a friction mode s_i ∈ {−1, 0, +1} held
// constant within a step (so the right-hand side is smooth there and the adaptive step size
// never fights the discontinuity); a step in which some q̇_i changes sign is cut at the zero
// crossing (located on the step's interpolant) and redone up to it; there the joint either slips
// through (mode −s_i) or sticks (mode 0: the friction torque, within [−Fc, Fc], is the one that
// keeps q̈_i = 0), and a stuck joint breaks away when holding it would need more than Fc. No
// sign chattering, no step-size collapse. A smooth tanh(q̇/ε) law is available instead.
#pragma once

#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "rcgain/gains.hpp"
#include "rcgain/model.hpp"
#include "rcgain/reference.hpp"
#include "rcgain/sample_table.hpp"

namespace rcgain {

enum class ControllerKind { RC, PID, CT, None };
enum class FrictionMode { On, Off, Compensated };
/// Fixed-step RK4; adaptive Dormand–Prince 5(4) (explicit); adaptive Rosenbrock–W ROS34PW2
/// (linearly implicit, L-stable: its step is set by accuracy, not by the stiff PD modes).
enum class Integrator { RK4, Dopri5, RosenbrockW };

/// A periodic disturbance term A·sin(kωt + φ) on one joint (added to d).
struct DisturbanceTerm {
  int joint = 0;  ///< 0-based
  int k = 1;
  double amplitude = 0, phase = 0;
  /// rad/s; < 0: kω. With 0 and phase π/2 the term is a step of `amplitude` at t = 0.
  double frequency = -1;
  double at(double t, double omega) const { return amplitude * std::sin((frequency < 0 ? k * omega : frequency) * t + phase); }
};

/// An initial state: q(0), q̇(0); integrator and oscillators start at rest.
struct Scenario {
  std::string name = "rest";
  std::string initial = "rest";  ///< "rest" (q_d(0), 0), "moving" (q_d(0), q̇_d(0)) or "state" (given q0, qd0)
  std::vector<double> q0, qd0;
  double t_end = 0;  ///< 0: the simulation's t_end
  /// Oscillator-bank states at t = 0 (z0: n; z, ż: N·n, oscillator k's joint i at [k·n + i]);
  /// empty: at rest. verify's L2-gain runs start the bank on its equilibrium (l2_measure.hpp).
  std::vector<double> z0, z, zd;
};

/// A fixed-step integrator's step that changes over a run: dt[k] from t[k] on (t increasing,
/// t[0] = 0). verify's RK4 cross-check steps by it (rk4_schedule in verify.hpp), at the loop's
/// fastest rate as it changes along the run.
struct StepSchedule {
  std::vector<double> t, dt;
  bool empty() const { return t.empty(); }
  /// dt[k] of the last t[k] ≤ time, at most `cap`.
  double at(double time, double cap) const;
  /// The steps a run of [0, t_end] takes, each at most `cap`.
  double steps(double t_end, double cap) const;
};

struct SimulationOptions {
  ControllerKind controller = ControllerKind::RC;
  FrictionMode friction = FrictionMode::On;
  std::vector<double> Fv, Fc;     ///< joint-side viscous and Coulomb friction, per joint
  double friction_smoothing = 0;  ///< ε > 0: tanh(q̇/ε) instead of sign(q̇)
  bool saturate = false;          ///< clip u at the torque limits
  bool gravity = true;            ///< plant gravity (false for energy checks)
  std::vector<DisturbanceTerm> disturbance;
  /// Rosenbrock–W by default: on the stiff PD loop its step follows accuracy, not stability (the
  /// paper case, 50 s at rtol 1e-6: 5997 steps and 2.0e-7 rad from a tight reference, against
  /// Dormand–Prince's 103300 steps and 1.3e-9 rad; reports/benchmarks.md).
  Integrator integrator = Integrator::RosenbrockW;
  double dt = 1e-4;               ///< RK4 step (with rk4_schedule: its cap)
  StepSchedule rk4_schedule;      ///< RK4: the step from each time on, at most dt (empty: dt throughout)
  double rtol = 1e-6, atol = 1e-8;
  double t_end = 50;
  int samples_per_period = 1000;  ///< metric grid (dense output)
  long max_steps = 20'000'000;
  double divergence_limit = 1e6;  ///< |state| beyond this: diverged
  /// Wall-clock budget of one run, s: status "time_limit" when it runs out (0: none).
  double max_wall_seconds = 600;
  /// Hz. 0: the controller is continuous in time (the paper's analysis). > 0: sampled-data: the
  /// controller (controller.hpp for RC and PID; computed torque evaluated at the sample) runs at
  /// this rate with the torque held between samples; the plant is integrated as before, the
  /// integrator restarted at every sample.
  double control_rate = 0;
  /// false: the metrics only (periods, peaks, status); the per-sample vectors of the result stay
  /// empty. Batches of runs (batch.hpp) keep only metrics by default.
  bool keep_samples = true;
  /// false: no search for the torque peaks between samples (peak_torque then holds the samples'
  /// largest |u_i| only). For runs read for their trajectory alone, such as verify's reference runs,
  /// whose fixed or tight steps make the per-step search a tenth of their cost.
  bool peak_search = true;
};

/// "continuous" or "sampled at R Hz (zero-order hold)": how every report names the controller's timing.
std::string timing_name(const SimulationOptions& o);

/// Everything a simulation needs beyond the options.
struct ClosedLoop {
  Model controller_model;   ///< the model computed torque uses (the certified robot)
  Model plant_model;        ///< the simulated robot (may differ: model mismatch)
  Reference reference;
  Gains gains;
  std::optional<CtGains> ct_gains;
  std::vector<double> torque_limits;  ///< per joint, +∞ where none
};

struct PeriodMetrics {
  double max_error = 0, rms_error = 0;              ///< of ‖q̃‖
  std::vector<double> max_per_joint, rms_per_joint;  ///< of |q̃_i|
};

struct SimulationResult {
  /// completed | diverged | step_size_underflow | max_steps | stalled (steps of ~1e-13 s piling up
  /// at friction events) | time_limit (the wall-clock budget ran out)
  std::string status = "completed";
  std::string message;
  double t_final = 0;
  long steps = 0, rejected = 0, events = 0;
  double wall_seconds = 0;
  // samples on the metric grid
  std::vector<double> t;
  SampleTable q, q_ref, error, u;  ///< [sample][joint]
  SampleTable error_rate;          ///< q̃̇ [sample][joint]
  SampleTable u_memory;            ///< KI z0 + Σ Qk ż_k, the controller's memory part of −u
  // metrics
  std::vector<PeriodMetrics> periods;
  double final_period_max_error = 0;
  std::vector<double> final_period_max_error_per_joint;
  /// max |u_i| commanded over the whole run: maximised over every integration step (on the step's
  /// interpolant, with a golden-section search of interior maxima), not read off the samples
  std::vector<double> peak_torque;
  std::vector<double> peak_torque_time;     ///< when
  /// The loop's state at each joint's peak (for the tuner's torque cuts): q̃, q̃̇ and the memory
  /// term KI z0 + Σ Qk ż_k, each [joint][n].
  std::vector<std::vector<double>> peak_error, peak_error_rate, peak_memory;
  std::vector<double> saturation_fraction;  ///< fraction of time |u_i| ≥ τmax_i
  double convergence_rate = 0;              ///< fitted λ in ‖q̃‖_period ≈ C e^{−λ t}, 1/s
  std::vector<double> final_state;
  /// On the metric grid: the torque d the plant received besides u (friction and injected
  /// disturbances), [sample][joint].
  SampleTable disturbance;
  double control_rate = 0;  ///< the run's (0: continuous)
  long control_samples = 0;

  bool ok() const { return status == "completed"; }
  /// The per-period errors and the convergence rate exist: the run completed a whole period. A
  /// diverged or stopped run has none (reported as absent, never as zeros).
  bool errors_measured() const { return ok() && !periods.empty(); }
};

/// A joint whose peak commanded torque exceeds its (margin-reduced) limit in a run.
struct TorqueViolation {
  int joint = 0;  ///< 0-based
  double time = 0, peak = 0, limit = 0;
  double excess() const { return peak - limit; }
};

/// The joints of run r with peak |u_i| > (1 − margin)·τmax_i (the tuner's constraint and verify's check).
std::vector<TorqueViolation> torque_violations(const SimulationResult& r, const std::vector<double>& torque_limits,
                                               double margin);

/// Least-squares slope of ln(max error per period) against time over the converging periods
/// (the periods until the error first falls within twice its final value): λ in ‖q̃‖ ≈ C e^{−λt}.
double fit_convergence_rate(const std::vector<PeriodMetrics>& periods, double period);

/// A run's per-period metrics accumulated sample by sample (period p holds samples p·per ..
/// (p + 1)·per − 1; only complete periods are kept), for rcgain's simulator and the MuJoCo plant.
class PeriodAccumulator {
 public:
  PeriodAccumulator(int n, long samples_per_period) : n_(n), per_(samples_per_period), at_limit_(n, 0) {}
  /// One metric sample: its tracking error e and commanded torque u (n values each).
  void add(const double* e, const double* u, const std::vector<double>& torque_limits);
  long recorded() const { return recorded_; }
  /// Into r: the complete periods, the final period's errors, the fraction of samples at each
  /// joint's limit and the convergence rate (fit_convergence_rate).
  void finish(SimulationResult& r, double period);

 private:
  int n_;
  long per_, recorded_ = 0;
  std::vector<PeriodMetrics> acc_;  ///< rms fields hold sums of squares until finish
  std::vector<long> at_limit_;
};

/// max |q_a,i − q_b,i| over the metric samples of two runs of one scenario; +∞ when their sample
/// counts differ (one stopped early).
double max_position_difference(const SimulationResult& a, const SimulationResult& b);

/// The most metric samples one run keeps (t_end / period · samples_per_period + 1), and the most
/// steps a fixed-step run may need: requests beyond them are refused up front.
constexpr long kMaxSamples = 1'000'000;
/// The metric samples a run of t_end keeps: t = 0, ds, 2ds, ... ≤ t_end with ds = period / samples_per_period.
inline double metric_samples(double t_end, double period, int samples_per_period) {
  return std::floor(t_end / (period / samples_per_period)) + 1;
}

/// Runs one scenario. Refuses (InputError) a run whose sample store or fixed step count is known
/// to be unreasonable, with the limit in the message; every run ends in bounded time (max_steps,
/// max_wall_seconds, divergence and stall detection) with its status saying which bound struck.
SimulationResult simulate(const ClosedLoop& loop, const Scenario& scenario, const SimulationOptions& options);

/// min over t of λmin(M(q_d(t))), sampled at `samples` instants of one period: the smallest
/// inertia a mode of the loop linearised along the reference sees (an upper bound on the true
/// minimum over the path, so a condition that fails with it fails somewhere on the path).
/// With `coordinates`: of S M(q_d(t)) S, the inertia of the loop in x = S⁻¹q (coordinates.hpp).
double min_inertia_along(const Model& model, const Reference& reference, int samples = 64,
                         const Coordinates& coordinates = {});

/// The resolved initial state of a scenario on a reference (rest: q_d(0), 0; moving: q_d(0), q̇_d(0)).
Scenario scenario_state(const std::string& name, const std::string& kind, const Reference& r);

const char* controller_name(ControllerKind k);
const char* integrator_name(Integrator k);
/// "rk4", "dopri5", "rosw"; nullopt for anything else.
std::optional<Integrator> integrator_from_name(const std::string& s);
const char* friction_name(FrictionMode k);

}  // namespace rcgain
