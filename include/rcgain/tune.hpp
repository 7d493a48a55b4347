// Gain tuning: the smallest certified L2 gain γ(α, λm{Kp}, λm{Kd}) (52)–(53) subject to the
// stability conditions (38)–(40) with a relative margin, box bounds on every gain, and the
// actuator limits peak |u_i(t)| ≤ (1 − margin)·τmax_i over the case's simulation scenarios.
//
// Solvers. Ipopt (default): an outer loop on a smooth surrogate of the torque constraint. Each
// pass simulates the current gains and, at the instants of the largest torques, freezes the
// closed-loop state: there u_i = −Kp_i q̃_i − Kd_i q̃̇_i − kD1‖q̃̇‖q̃̇_i − (KI z0 + Σ Qk ż_k)_i is
// linear in the gains, so each instant gives a linear cut |u_i| ≤ (1 − margin)τmax_i; Ipopt
// solves the smooth problem (exact gradients) with all cuts so far; the loop stops when the
// simulated torques meet the limits and γ has settled. Only gains that met the limits in
// simulation are ever returned. NLopt: COBYLA (derivative-free) on the problem with the
// simulated torques themselves as constraints (slower: one simulation per evaluation). The smooth
// problems (no torque constraint, or the paper's form) are solved by Ipopt or NLopt SLSQP.
// kD1 enters only (38) and the torques, so it is set to its smallest admissible value
// (1 + margin)·α·kc1; KI, Qk and N come from the case.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "rcgain/case.hpp"
#include "rcgain/certificate.hpp"
#include "rcgain/optimize.hpp"
#include "rcgain/case_simulation.hpp"
#include "rcgain/simulate.hpp"
#include "rcgain/tune_diagnosis.hpp"
#include "rcgain/verify.hpp"

namespace rcgain {

struct GainBox {
  double alpha_lo = 0.05, alpha_hi = 20;
  double kp_lo = 0, kp_hi = 2e4;
  double kd_lo = 1, kd_hi = 2e4;
  double kD1_lo = 0, kD1_hi = 1e5;
};

/// A linearised torque instant: u = −Kp e − Kd ė − kD1 ν ė − m on `joint`, |u| ≤ limit.
struct TorqueCut {
  int joint = 0;
  double e = 0, ed = 0, nu = 0, memory = 0, limit = 0;
};

struct TuneOptions {
  std::string solver = "ipopt";  ///< "ipopt" or "nlopt"
  bool diagonal = false;         ///< per-joint Kp, Kd
  double margin = 0.01;          ///< relative margin on (38)–(40)
  double torque_margin = -1;     ///< < 0: the case's (default 0.01)
  ConstantsSource constants = ConstantsSource::Certified;
  std::optional<double> target_gamma, kp;  ///< the paper's form: fix Kp and γ, minimise λm{Kd}
  GainBox box;
  int max_outer = 20;
  BoundsOptions bounds;                      ///< for bounds computed here (its form is `form`'s)
  std::optional<BoundForm> form;             ///< of kg, kM, kc1, kc2; unset: the case's "bounds_form"
  std::optional<BoundsReport> given_bounds;  ///< certified constants read from a bounds file instead
  std::string bounds_file;                   ///< its path (reported in the certificate)
  bool verify_agreement = true;
  bool diagnose_only = false;  ///< stop after the necessary conditions (TuneResult::diagnosis)
  /// When the necessary conditions fail and a control rate would satisfy them: follow that advice
  /// before it is printed (tune again at that rate, then at four times it up to 1 MHz, with the
  /// same constants) and say in the remedy what happened (Remedy::checked_rate, check).
  bool check_rate_remedy = true;
  /// The wall-clock budget for following it, s (each simulation of the tunes it runs gets what is
  /// left of it; a rate not reached within it is reported as not followed).
  double remedy_check_seconds = 120;
  /// A lower end on α above the box's (tune raises it when the γ-optimal α leaves the tracking
  /// unconverged within the run; 0: the box's).
  double alpha_floor = 0;
  std::function<void(const std::string&)> progress;
};

struct TuneResult {
  bool success = false;
  std::string message;
  Gains gains;
  Certificate certificate;
  SolverSummary solver;
  std::optional<VerifyReport> verification;
  std::vector<double> peak_torque, torque_limits;  ///< of the result, or of the closest attempt
  Diagnosis diagnosis;                              ///< the necessary conditions (tune_diagnosis.hpp)
  /// Upper ends the case's control rate put on the gains (rate_gain_caps), in words; empty without one.
  std::vector<std::string> gain_caps;
  /// Which upper ends of the gain box the result sits on ("Kp", "Kd"): there the torque limits did
  /// not bind and γ, which falls as the gains grow, was stopped by the box.
  std::vector<std::string> at_box;
  bool have_attempt = false;  ///< on failure: gains/certificate hold the closest attempt
  /// The lower ends on α tune tried after the γ-optimal α missed the tracking criterion (each a
  /// whole tuning run; the result is the last one's), empty when none was needed.
  std::vector<double> alpha_floors;
  int outer_iterations = 0;
  double seconds = 0;
};

/// What every tuning run derives from the case before it optimises: the options with the case's
/// gain box and the control rate's caps applied, the certified (or reported) constants with
/// ‖q̇d‖, ‖q̈d‖, the design scalars of (38)–(40) and (52)–(53), the closed loop to simulate, the
/// torque margin and the necessary-condition diagnosis. tune and pareto share it.
struct TuneSetup {
  TuneOptions options;  ///< effective: box from the case, Kp/Kd upper ends capped by the rate
  std::vector<UsedConstant> constants;
  SupNorm qd, qdd;
  DesignScalars design;
  CaseSimulation sim;
  double torque_margin = 0.01;
  std::vector<std::string> gain_caps;
  Diagnosis diagnosis;
  double max_wall_seconds = 600;  ///< of each simulation of the tuning and its verification
  /// An empty result carrying the torque limits, the diagnosis and the gain caps.
  TuneResult result() const;
  /// The certificate of `g` against these constants, with ‖q̇d‖, ‖q̈d‖ and the bounds file named.
  Certificate certificate(const Gains& g) const;
  /// How tune verifies a result: the torque margin; with options.verify_agreement, the RK4 run and
  /// the L2 gain measured from the equilibrium against `cert`'s γ where it is certified.
  VerifyOptions verify_options(const Certificate& cert) const;
};

/// `same_constants`: a setup of the same case and constants options (another control rate or α
/// floor) whose constants, ‖q̇d‖ and ‖q̈d‖ are taken instead of certified again.
TuneSetup tune_setup(const Case& c, const TuneOptions& options, const TuneSetup* same_constants = nullptr);

/// The torque-constrained γ minimum: Ipopt on the smooth problem with linear torque cuts refined by
/// simulation (Kelley's cutting planes, see above). Returns x = (α, λm{Kp}, λm{Kd}[, Kp_i, Kd_i]) of
/// the first iterate that meets the limits in simulation, res.solver its summary; empty when none
/// did (then res holds the closest attempt, its simulation and the message).
std::vector<double> minimize_gamma_simulated(const Case& c, const TuneSetup& setup, TuneResult& res);

/// Fills res with the gains of x (kD1 = (1 + margin)·α·kc1), their certificate and their
/// verification in simulation (with the agreement run and the measured L2 gain when the options
/// ask), and res.success / res.message; res.solver is kept.
void certify_and_verify(const Case& c, const TuneSetup& setup, const std::vector<double>& x, bool diagonal, TuneResult& res);

/// The conditions (38)–(40) that do not hold with the relative margin (52pd is implied by them).
std::vector<const Condition*> short_of_margin(const Certificate& cert, double margin);

/// δ = num/den of (52)–(53) (γ = 1/δ) and its gradient in (α, λm{Kp}, λm{Kd}); −1e6 where den ≤ 0.
double delta_of(const DesignScalars& c, double alpha, double kp, double kd, double* grad = nullptr);

/// The gains of x = (α, λm{Kp}, λm{Kd}[, Kp_1..n, Kd_1..n]) over `base` (KI, Qk, N kept), with
/// kD1 = (1 + margin)·α·kc1, the least value (38) admits with the margin.
Gains gains_from(const Gains& base, const std::vector<double>& x, double kc1, double margin, bool diagonal, int n);

/// The cut of `joint` at the loop state (q̃_joint = e, q̃̇ = ed[0..n)) for gains in g's coordinates:
/// u_i = −(kp_x e + kd_x ė_i + kD1 ν ė_i)/s_i² − m with ν = ‖S⁻¹q̃̇‖ (control_law.hpp), i.e. e and
/// ė_i weighted by 1/s_i², so the cut is linear in the x-space gains the optimiser varies.
TorqueCut torque_cut(const Gains& g, int joint, double e, const double* ed, int n, double memory, double limit);

/// The exact torque cuts at every scenario's initial instant, where the integrator and oscillators
/// are at rest: u(0) = −Kp q̃(0) − Kd q̃̇(0) − kD1‖q̃̇(0)‖q̃̇(0), aimed half a percent inside
/// (1 − tm)·τmax (joints without a limit have none).
std::vector<TorqueCut> initial_torque_cuts(const Case& c, const CaseSimulation& cs, double tm);

/// The smooth problem: maximise δ (minimise γ) over (α, λm{Kp}, λm{Kd}) under (39), (40) with
/// margin, the box, and linear torque cuts. Returns the solver summary; x = (α, kp, kd[, Kp_i, Kd_i]).
SolverSummary minimize_gamma(const DesignScalars& c, const GainBox& box, double margin, const std::vector<TorqueCut>& cuts,
                             const std::string& solver, bool diagonal, int n, const std::vector<double>& x0 = {});

/// The paper's form: λm{Kp} = kp fixed, γ ≤ gamma_target; minimise λm{Kd} over (α, λm{Kd}).
SolverSummary minimize_kd(const DesignScalars& c, double kp, double gamma_target, double margin, const GainBox& box,
                          const std::string& solver);

/// Upper ends on λm{Kp}, λm{Kd} from a control rate f (T = 1/f) and the smallest inertia μ on the
/// reference, min_t λmin(M(q_d(t))) (min_inertia_along).
/// With scalar gains each mode of the linearised loop μ ë = −kp e − kd ė, the torque held over T
/// (zero-order hold), has the characteristic polynomial z² − (2 − a/2 − b)z + (1 − b + a/2) with
/// a = kp T²/μ, b = kd T/μ; Jury's test gives stability iff a > 0 and a/2 < b < 2, so
///   kd < 2μ/T  and  kp < 2 kd/T   (necessary for the fastest mode of the loop frozen where the
///                                  reference is at its smallest inertia),
/// and the design rule that the fastest mode's natural frequency √(kp/μ) stay below a twentieth of
/// the sampling frequency 2πf (Franklin, Powell and Workman, Digital Control, ch. 11):
///   kp ≤ μ (2πf/20)².
/// Returns {kp_max, kd_max} with kd_max = 2μ/(T(1 + margin)).
std::pair<double, double> rate_gain_caps(double rate, double mu, double margin);

/// Tunes the case's gains (see above). Never returns unverified gains as a success. When the
/// γ-optimal gains are certified and within the torque limits but miss the tracking criterion,
/// α's lower end is raised fourfold at a time (alpha_floors) until a result passes.
TuneResult tune(const Case& c, const TuneOptions& options);

/// One S of a coordinate search: S_ii = M_ii(q_d(0))^(−β/2), its bounds and tune's result.
struct CoordinateTrial {
  double beta = 0;
  Coordinates coordinates;
  bool bounds_complete = false;
  double bounds_seconds = 0;
  TuneResult result;
};

/// tune over the one-parameter family S = diag(M_ii(q_d(0))^(−β/2)) (coordinates.hpp): for each β
/// the constants of S M S are certified (options.bounds: its tolerance, and its time limit shared
/// evenly between the β), then tuned and verified as tune does. The best is the verified result
/// with the smallest γ (`best` its index, −1 when none passed). γ of different S bound different
/// maps (from S d to S⁻¹y1), so the search also reports each β's final-period tracking error.
struct CoordinateSearch {
  std::vector<CoordinateTrial> trials;
  int best = -1;
};
CoordinateSearch tune_over_coordinates(const Case& c, const TuneOptions& options, const std::vector<double>& betas);

/// The gain set JSON (data/schema/gainset.schema.json).
nlohmann::json gainset_json(const Case& c, const TuneResult& r);

/// Why a tuning failed, as the user reads it: the necessary conditions that fail (with what they
/// need), or — when every one of them holds, so that they cannot be what failed — the closest
/// attempt's own failure, computed: the condition of (38)–(40) it misses and its first failing
/// check in simulation. Never empty for a failed result.
std::string failure_diagnosis(const TuneResult& r);

}  // namespace rcgain
