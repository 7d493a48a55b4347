// Verification of a gain set in simulation: on every scenario of the case, the repetitive
// controller as it will run (the case's integrator and tolerances) must keep every joint torque
// within its limit, its per-period tracking error must fall to the stated tolerance, and a fixed-
// step RK4 run must agree with a tight Dormand–Prince run (the numbers are not an integrator
// artefact). And the gains must be certified: every verdict is made on the certificate computed
// again, from the constants, at each call (never read from a gain set's record), and a gain set
// that is not certified fails whatever its simulation shows.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "rcgain/case.hpp"
#include "rcgain/certificate.hpp"
#include "rcgain/gainset.hpp"
#include "rcgain/l2_measure.hpp"
#include "rcgain/mujoco_plant.hpp"
#include "rcgain/case_simulation.hpp"
#include "rcgain/simulate.hpp"

namespace rcgain {

/// With the MuJoCo plant: rcgain's own simulation of the same gains on the same scenario (the
/// controller sampled at the same rate, the case's integrator), beside MuJoCo's run.
struct PlantComparison {
  /// max |q_mujoco,i − q_rcgain,i| over the metric samples, and when; +∞ when one run stopped
  /// early (their samples differ).
  double distance = 0, distance_time = 0;
  int distance_joint = 0;  ///< 0-based
  std::string rcgain_status;
  bool rcgain_error_measured = false;
  double rcgain_first_error = 0, rcgain_final_error = 0;
  std::vector<double> rcgain_peak_torque;
  std::vector<double> mujoco_period_errors, rcgain_period_errors;  ///< max ‖q̃‖ per period
  double mujoco_wall_seconds = 0, rcgain_wall_seconds = 0;
  long mujoco_steps = 0;
  /// The two runs along time, at most kTracePoints metric samples evenly spaced: ‖q̃‖ of each and
  /// max_i |q_mujoco,i − q_rcgain,i| (empty when the runs are not comparable).
  std::vector<double> trace_t, trace_mujoco_error, trace_rcgain_error, trace_difference;
  static constexpr std::size_t kTracePoints = 1000;
};

struct ScenarioVerdict {
  std::string name, status;
  std::vector<double> peak_torque, torque_limits;
  std::vector<TorqueViolation> violations;
  bool torque_ok = false;
  double final_period_max_error = 0, first_period_max_error = 0, error_tolerance = 0;
  bool error_ok = false;
  double integrator_difference = 0, agreement_tolerance = 0;  ///< max |q_RK4 − q_DP| over the run
  /// max |q − q_DP| between the run the verdict is read from (the case's integrator and
  /// tolerances) and the Dormand–Prince reference; agreement_ok needs both within the tolerance
  double run_difference = 0;
  bool agreement_ok = false;
  bool agreement_checked = false;  ///< false with --no-agreement
  std::string agreement_note;      ///< why the agreement failed when not by the difference (a run ended early, too stiff)
  /// The smallest and largest step of the RK4 run the agreement was read from (rk4_schedule).
  double rk4_dt = 0, rk4_dt_max = 0;
  /// The RK4 run at rk4_step's first reach (2/ρ) disagreed or ended early, and was retried at 1/ρ.
  bool rk4_retried = false;
  double convergence_rate = 0;
  /// The per-period errors and the convergence rate were measured: the run completed with at least
  /// one whole period. A diverged or stopped run has none (reported as absent, never as zeros).
  bool error_measured = false;
  /// With the MuJoCo plant (the verdict is then read from MuJoCo's run).
  std::optional<PlantComparison> mujoco;
  /// The simulation's verdict alone (the certificate is the report's: VerifyReport::pass).
  bool simulation_pass() const { return status == "completed" && torque_ok && error_ok && agreement_ok; }
};

/// The certificate a verdict stands on, made from the constants at every verification.
struct CertificationCheck {
  bool certified = false;
  std::string failing;          ///< the first condition that fails, with its two sides; "" when certified
  std::optional<double> gamma;  ///< the γ computed now (certified gains only)
  std::string constants;        ///< where the constants came from, in words
  /// A gain set's own record (none for a case): its "status" and the γ its certificate states.
  std::string recorded_status;
  std::optional<double> recorded_gamma;
  /// The record disagrees with the certificate made now: the gains were edited after tune wrote
  /// them, or the record is of other constants. The verdict follows the certificate made now.
  bool record_disagrees() const;
  /// Takes the record of the gain set `cg` was read from (nothing for a case).
  void take_record(const CaseAndGains& cg);
  /// What a verdict may rest on: certified now, and no record saying the gain set is not a result.
  bool holds() const { return certified && (recorded_status.empty() || recorded_status == "certified"); }
};

/// The check of a certificate (the first failing condition written out with its numbers).
CertificationCheck certification_check(const Certificate& cert);

/// The plant a verification simulates: rcgain's own dynamics, or MuJoCo's (mujoco_plant.hpp).
enum class Plant { Rcgain, MuJoCo };
const char* plant_name(Plant p);

struct VerifyOptions {
  Plant plant = Plant::Rcgain;
  /// The MuJoCo plant's step and integrator (plant MuJoCo only). The RK4 agreement check is
  /// rcgain's own integrators' and is not run with it: the comparison with rcgain's run takes
  /// its place.
  MujocoOptions mujoco;
  bool check_agreement = true;  ///< the RK4 run (the slow part)
  double torque_margin = -1;    ///< < 0: the case's
  /// Hz; < 0: the case's "control": {"rate"} (sampled-data when it names one); 0: continuous.
  double control_rate = -1;
  /// Measure the L2 gain from the equilibrium (l2_measure.hpp) against the γ of the certificate
  /// made here (report only when the gains are not certified).
  bool measure_l2 = false;
  /// The certificate of exactly these gains when the caller has just made it from the constants
  /// (tune, pareto: the same constants, no second search). Otherwise verify makes it with
  /// `certify_options` (unset: the case's own, case_certify_options: its bounds file, else a search).
  std::optional<Certificate> certificate;
  std::optional<CertifyOptions> certify_options;
  /// "rest" or "moving": one scenario of that start instead of the case's ("" the case's).
  std::string initial;
  double max_wall_seconds = 600;  ///< of each simulation run (SimulationOptions::max_wall_seconds)
};

struct VerifyReport {
  std::vector<ScenarioVerdict> scenarios;
  /// The input files checked against the gain set's SHA-256 (empty when verifying a case's own gains).
  std::vector<InputCheck> inputs;
  std::string timing;  ///< "continuous" or "sampled at R Hz (zero-order hold)"
  double control_rate = 0;
  /// μ = min over the path of λmin(M(q_d(t))) (64 samples), and the rate below which the sampled
  /// velocity loop breaks Kd T/μ < 2 (a necessary condition: rate > λM{Kd}/(2μ)).
  double path_min_inertia = 0, velocity_loop_min_rate = 0;  ///< in the gains' coordinates (μ_x, max Kd_x / 2μ_x)
  Coordinates coordinates;  ///< of the gains verified (coordinates.hpp)
  std::optional<L2Measurement> l2;  ///< when measured: a ratio above a certified γ fails the verification
  CertificationCheck certification;
  /// The MuJoCo plant's setup (plant MuJoCo only: its presence says which plant ran).
  struct MujocoSetup {
    std::string version;
    MujocoModelSource source;
    MujocoIntegrator integrator = MujocoIntegrator::RK4;
    double timestep = 0;
    int substeps = 0;
    /// The case runs its controller in continuous time: sampled at mujoco_default_rate for MuJoCo.
    bool rate_defaulted = false;
  };
  std::optional<MujocoSetup> mujoco;
  Plant plant() const { return mujoco ? Plant::MuJoCo : Plant::Rcgain; }
  /// Every scenario passed in simulation and the L2 measurement held (whatever the certificate).
  bool simulation_pass() const;
  /// Why the simulation failed, in one sentence with its numbers (the first failing check of the
  /// first failing scenario, else the L2 measurement); "" when it passed.
  std::string simulation_failure() const;
  /// The verdict: the gains are certified and pass in simulation.
  bool pass() const { return certification.holds() && simulation_pass(); }
};

/// The lowest controller rate at which `gains` still pass verify's simulation (agreement run off;
/// the certificate does not depend on the rate and is the report's, not the search's), found by
/// bisection on log(rate) in [lo, hi] to a relative width `rel_tol`. Verification need not be
/// monotone in the rate; the bisection keeps a passing upper and a failing lower end.
struct LowestRate {
  bool found = false;      ///< hi passed (else `pass_rate` is 0)
  double pass_rate = 0;    ///< the lowest rate seen to pass
  double fail_rate = 0;    ///< the highest rate seen to fail below it (lo when lo passes)
  bool lo_passes = false;  ///< the whole range passes
  std::string fail_reason;  ///< why fail_rate fails
  int evaluations = 0;
};
LowestRate lowest_passing_rate(const Case& c, const Gains& gains, const VerifyOptions& options, double lo = 50,
                               double hi = 1e5, double rel_tol = 0.01);
nlohmann::json lowest_rate_json(const LowestRate& r, double lo, double hi, double rel_tol);

/// The RK4 step of the agreement run: the case's rk4_dt, shortened to 1/ρ where ρ estimates the
/// closed loop's fastest rate along the reference, ρ = max(λmax(M(q0)⁻¹D0), (λM{Kd} + φ)/μ) +
/// √(λM{Kp}/μ) + Nω. μ is the smallest eigenvalue of M(q_d(t)) sampled over a period; φ = max_i
/// (Fv_i + Fc_i/ε) the friction's damping, ε the smoothing and Fc_i/ε the steepest slope of its
/// tanh (exact Coulomb friction is a located event, not a rate); D0 = Kd + φ + kD1(‖v‖I + vvᵀ/‖v‖)
/// the Jacobian of the damping at the scenario's initial state (q0, velocity error v), whose
/// nonlinear part kD1‖q̃̇‖q̃̇ adds 2kD1‖v‖ along v. RK4 is stable for |λ dt| < 2.78 on the negative
/// real axis, so dt = 1/ρ keeps every linearised mode inside it with room. With the controller
/// sampled (a control rate), the torque is held between samples and RK4 integrates the plant alone:
/// ρ = φ/μ, the friction's rate.
/// `reach` scales the step to reach/ρ: verify first runs RK4 at kRk4FirstReach/ρ, and only when that
/// run ends early or disagrees with the reference runs it again at 1/ρ. A coarser RK4 step can only
/// make agreement harder (RK4 is less accurate), never easier, so the check is as strict as before.
double rk4_step(const CaseSimulation& cs, const Gains& gains, const Scenario& sc, double reach = 1);

/// rk4_step along a run: the cross-check's RK4 steps at reach/ρ(t), where ρ(t) is rk4_step's
/// rate with the kD1 term taken at the run's own state (q, q̃̇) at its metric samples, and never
/// below rk4_step's own step (the start's). Per window of kRk4ScheduleWindow samples the step is
/// set by the largest ρ over the window and its two neighbours. The kD1‖q̃̇‖q̃̇ damping is stiff
/// only while q̃̇ is large: on the Panda from rest the start's 4.44e-5 s held for the whole run
/// (709,608 steps), where the schedule keeps it for the first 0.34 s and steps at 5.8e-5 s after
/// (544,405 steps, −23 %). The floor is what keeps a wrong run from costing the check: a run far
/// from the truth (which the check exists to catch) may show any q̃̇, and at rtol 0.3 on the paper
/// case its samples asked for 1e-6 s steps. A step only ever grows against the start-only rule,
/// and a coarser RK4 step can only make agreement harder, so the check is as strict as before;
/// its retry (at 1/ρ) is rk4_step's constant step as before. `run` is the scenario's run with its
/// samples (keep_samples); without them, or under a sampled controller (whose RK4 integrates the
/// plant alone), one step: rk4_step.
StepSchedule rk4_schedule(const CaseSimulation& cs, const Gains& gains, const Scenario& sc, const SimulationResult& run,
                          double reach = 1);
constexpr std::size_t kRk4ScheduleWindow = 16;

/// The Dormand–Prince reference's relative tolerance (absolute: 1e-2 of it): four orders below the
/// agreement tolerance it checks the runs against, and at most 1e-9. At 1e-9 (agreement 1e-5 rad)
/// the reference is within 7e-14 rad of a run at 1e-12 on the Panda case (both scenarios) and
/// 9e-13 rad on the paper case, seven orders inside the tolerance; 1e-10, the earlier choice, took
/// 30 % more steps on the Panda for nothing the check can see.
double reference_rtol(double agreement_tolerance);

/// RK4's stability region holds the left half-disc |z| ≤ 2.616 (its boundary's nearest point in
/// Re z ≤ 0; 2.785 on the negative real axis, 2.828 on the imaginary): reach 2 keeps every mode the
/// estimate ρ covers within it, with 30 % to spare for what ρ leaves out (C(q, q̇), g).
constexpr double kRk4FirstReach = 2.0;

/// The verdict of one scenario's run (status, torque peaks against the limits less `margin`, the
/// tracking error per period), the agreement left to the caller.
ScenarioVerdict scenario_verdict(const Scenario& sc, const SimulationResult& r, const CaseSimulation& cs, double margin);

/// The scenarios of `cs` run in MuJoCo and in rcgain's simulator side by side (plant MuJoCo):
/// the verdicts from MuJoCo's runs, rcgain's in PlantComparison (verify_mujoco.cpp).
void verify_in_mujoco(const CaseSimulation& cs, const VerifyOptions& vo, double margin, VerifyReport& rep);

/// The controller rate verify(c, gains, options) runs at, Hz (0: continuous): options.control_rate
/// when ≥ 0, else the case's; with the MuJoCo plant a continuous case at
/// mujoco_default_rate(max Kd / (2μ)).
double verify_control_rate(const Case& c, const Gains& gains, const VerifyOptions& options);

/// Verifies `gains` (the case's when null) on the case's scenarios.
VerifyReport verify(const Case& c, const Gains& gains, const VerifyOptions& options = {});

nlohmann::json verify_json(const VerifyReport& r);
std::string verify_text(const VerifyReport& r);

}  // namespace rcgain
