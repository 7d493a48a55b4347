// Certified bound constants of Property 2 (docs/soundness.md), in one of two forms (BoundForm):
//   the paper's entrywise form, expressions (8)–(9):
//     kg  = n  · max |∂g_i/∂q_j|,        kM  = n² · max |∂M_ij/∂q_k|,
//     kc1 = n² · max |c_ijk|,             kc2 = n³ · max |∂c_ijk/∂q_l|,
//   the norm form (the default; the proof that Property 2 holds with it is below, at BoundForm):
//     kg  = sup_q ‖∂g/∂q‖_F,  kM  = sup_q ‖∂M/∂q‖_F,  kc1 = sup_q ‖c‖_F,  kc2 = sup_q ‖∂c/∂q‖_F
//     (Frobenius norms of the 2-, 3- and 4-index tensors, each ≥ the tensor's multilinear operator
//     norm, which is what Property 2 needs, and ≤ the paper's form),
//   and in both  λM{M} = max λmax(M(q)),  λm{M} = min λmin(M(q)),
// maxima over all indices and the whole torus (boxes [−π⁺, π⁺]ⁿ with π⁺ the double above π, so
// the periodic functions are covered exactly) and over the payload-mass range.
// In coordinates x = S⁻¹q (coordinates.hpp) the same constants are those of the scaled model
// M_x = SMS, g_x = Sg: every entry of a derivative tensor times the product of s over its indices
// (s_i s_j ∂g_i/∂q_j, s_i s_j s_k ∂M_ij/∂q_k, …), λM{SMS} and λm{SMS}; the searches are the same,
// on the weighted entries (the weights are interval products, so the rounding is enclosed).
// Each is a branch and bound over boxes of joint angles giving a sound upper bound (a sound lower
// bound for λm{M}), the best value attained and where, and the relative gap. By default the
// entries are exact trigonometric polynomials (trig_poly.hpp) bounded by Taylor forms
// (trig_max.hpp); the alternative evaluates the templated dynamics code in interval-gradient
// arithmetic (mean-value forms). Both are sound; the first is orders of magnitude faster.
#pragma once

#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "rcgain/coordinates.hpp"
#include "rcgain/robot.hpp"

namespace rcgain {

/// How the constants are searched (both ways are sound; the second is the independent check).
enum class BoundMethod {
  Trigonometric,     ///< exact trigonometric-polynomial form of M and g, Taylor-form boxes (fast)
  IntervalDynamics,  ///< the dynamics in interval-gradient arithmetic, mean-value forms (the second algorithm)
};

/// Which quantity kg, kM, kc1 and kc2 bound (λM{M} and λm{M} are the same in both forms). Both
/// satisfy Property 2, so both certify; the norm form is never larger (on the bundled 6- and 7-joint
/// arms 5–150× smaller) and is the default everywhere but the paper's own case.
enum class BoundForm {
  Paper,  ///< n^k times the largest entry of the derivative tensor (the paper's (8)–(9))
  Norm,   ///< Frobenius norms of ∂g/∂q, ∂M/∂q, c and ∂c/∂q
};

/// Why the norm form satisfies Property 2 (docs/soundness.md repeats it).
/// Property 2 asks, with Euclidean norms, for all x, y, z, v, w ∈ ℝⁿ:
///   (a) ‖g(x) − g(y)‖ ≤ kg‖x − y‖,           (b) ‖(M(x) − M(y))z‖ ≤ kM‖x − y‖‖z‖,
///   (c) ‖C(x, y)z‖ ≤ kc1‖y‖‖z‖,              (d) ‖C(x, z)w − C(y, v)w‖ ≤ kc1‖z − v‖‖w‖ + kc2‖z‖‖x − y‖‖w‖.
/// For a tensor T with k indices, |Σ T_{i1…ik} u1_{i1}⋯uk_{ik}| ≤ ‖T‖_F ‖u1‖⋯‖uk‖ (Cauchy–Schwarz on
/// T and u1 ⊗ … ⊗ uk, whose Frobenius norm is the product of the norms). Along q_s = y + s(x − y)
/// (the functions are 2π-periodic, so their sup over ℝⁿ is the sup over the torus the searches cover):
///   (a) g(x) − g(y) = ∫₀¹ ∂g/∂q(q_s)(x − y) ds, so kg = sup ‖∂g/∂q‖₂ serves, and ‖·‖₂ ≤ ‖·‖_F;
///   (b) (M(x) − M(y))z = ∫₀¹ Σ_k (x − y)_k ∂_k M(q_s) z ds, and ‖·‖ = sup_{‖u‖=1} Σ u_i ∂_kM_ij z_j (x−y)_k
///       ≤ ‖∂M(q_s)‖_F ‖x − y‖‖z‖;
///   (c) (C(x, y)z)_k = Σ_ij c_ijk(x) y_i z_j, so ‖C(x, y)z‖ ≤ ‖c(x)‖_F ‖y‖‖z‖;
///   (d) C(x, z)w − C(y, v)w = C(y, z − v)w + (C(x, z) − C(y, z))w; the first is (c), the second
///       ∫₀¹ Σ_ijl ∂_l c_ijk(q_s)(x − y)_l z_i w_j ds ≤ sup ‖∂c‖_F ‖x − y‖‖z‖‖w‖.
/// Never above the paper's form: ‖T‖_F ≤ √(entries)·max|T_…|, i.e. ≤ n^{3/2} max for ∂M and c
/// (the paper multiplies by n²), ≤ n² max for ∂c (n³), and ≤ n max for ∂g/∂q (n).
/// Each is affine in the payload mass, so its norm is convex in it: the maximum over a mass range
/// is at its ends, as for the paper's form. The sums of squares are bounded soundly, rounding
/// included (sum_of_squares.hpp), and the square root of the bound is rounded up.

/// "paper" or "norm" (the names in JSON, on the command line and in Python).
const char* to_string(BoundForm form);
/// The form named `name`; throws std::invalid_argument for any other name.
BoundForm bound_form_from_string(const std::string& name);
/// What kg, kM, kc1, kc2 are in `form`, in a few words (certificates, tables).
const char* form_summary(BoundForm form);
/// The definition of constant `name` ("kg", "kM", "kc1", "kc2", "lambda_max_M", "lambda_min_M") in
/// `form`, in words, for reports and JSON: no number without its definition.
std::string constant_definition(const std::string& name, BoundForm form);

/// The most worker threads a search may start (more only costs memory and may fail to start).
constexpr int kMaxThreads = 256;

struct BoundsOptions {
  double tolerance = 1e-6;  ///< relative gap at which each search stops
  /// Wall-clock budget of the whole call (every constant, payload mass and set-up): searches still
  /// open when it runs out stop with a sound bound and complete = false.
  double max_seconds = std::numeric_limits<double>::infinity();
  int threads = 0;          ///< 0: all hardware threads
  BoundMethod method = BoundMethod::Trigonometric;
  BoundForm form = BoundForm::Norm;  ///< the quantity kg, kM, kc1, kc2 bound
  /// The coordinates x = S⁻¹q whose model the constants are of (default S = I; a scale must have
  /// one entry per joint).
  Coordinates coordinates;
  /// λm{M} enters none of (38)–(40) nor γ: the certificate needs only M(q) ≻ 0 for every q. By
  /// default (empty) that is all that is established — by the pivot bound of mass_matrix_pivots,
  /// or, where it fails, by a search stopped as soon as its lower bound is positive — and the
  /// reported lower bound is the reflected motor inertia min_i Jm_i G_i² (M ⪰ diag(Jm G²)). Set it
  /// to search λm{M} to this relative tolerance instead (the other constants keep `tolerance`).
  std::optional<double> lambda_min_tolerance;
  /// Progress callback (constant name, current bound, attained, open boxes); may be empty.
  std::function<void(const std::string&, double, double, std::size_t)> progress;

  /// Ceres-style validation: tolerance finite in [1e-12, 1] (below 1e-12 the boxes reach the
  /// width that double precision can split before any gap closes), max_seconds > 0 (+inf: no
  /// limit), threads in [0, 256]. compute_bound(s) throw std::invalid_argument with `why`.
  bool is_valid(std::string* why) const;
};

/// One certified constant.
struct BoundConstant {
  std::string name;      ///< "kg", "kM", "kc1", "kc2", "lambda_max_M", "lambda_min_M"
  BoundForm form = BoundForm::Paper;  ///< the quantity bounded (constant_definition)
  bool is_lower = false;  ///< true for lambda_min_M: `bound` is a certified lower bound
  double bound = 0;       ///< certified upper bound (lower bound when is_lower)
  double attained = 0;    ///< value attained at at_q (with the payload mass at_mass)
  std::vector<double> at_q;
  double at_mass = 0;     ///< payload mass where attained (0 without payload)
  double gap = 0;         ///< |bound − attained| / |attained|
  /// Met the tolerance: |bound − attained| ≤ tolerance·|attained| + absolute_floor. False when the
  /// time limit (or boxes too thin to split) stopped the search first; the bound is sound either way.
  bool complete = true;
  double absolute_floor = 0;  ///< tolerance·2⁻⁴⁰·(the quantity's own scale): the test is relative in any units
  long boxes = 0;
  double seconds = 0;
  std::vector<int> free_joints;  ///< joints the search branched on (others provably irrelevant)
  std::string method;            ///< how this constant was bounded, in words (for reports and JSON)
  /// "tolerance": searched to the relative tolerance; "positivity" (λm{M} only): only M(q) ≻ 0 was
  /// asked for, and `complete` means it is proven.
  std::string target = "tolerance";
};

/// M(q) ≻ 0 for every q, proven without a search. Eliminating the joints from the tip (the
/// innovations factorization of Rodriguez, Jain and Kreutz-Delgado, 1991; the articulated-body
/// recursion), q̇ᵀM(q)q̇ = Σ_i D_i(q) (q̇_i + e_i(q, q̇_1..q̇_{i−1}))² with e_i linear and pivots
/// D_i = S_iᵀ P_i S_i + Jm_i G_i², P_i = I_i + Π_{i+1} the articulated inertia (Π_{i+1} ⪰ 0 the
/// outboard chain's projected inertia). So D_i ≥ z_iᵀ I_i z_i + Jm_i G_i² — link i's own moment of
/// inertia about joint i's axis plus its reflected motor inertia, which no joint angle changes —
/// and all of them positive gives q̇ᵀMq̇ = 0 only for q̇ = 0 (q̇_1 = 0, then q̇_2 = 0, …).
struct PositivityProof {
  bool proved = false;
  double min_pivot = 0;  ///< certified lower bound of min_i (z_iᵀ I_i z_i + Jm_i G_i²), kg·m²
  int joint = -1;        ///< the joint attaining it
};

/// The pivot bound above, in interval arithmetic on the robot's model at its lightest payload
/// (a payload only adds inertia).
PositivityProof mass_matrix_pivots(const Robot& robot);

struct BoundsReport {
  std::vector<BoundConstant> constants;  ///< kg, kM, kc1, kc2, lambda_max_M, lambda_min_M
  double tolerance = 0;
  BoundMethod method = BoundMethod::Trigonometric;
  BoundForm form = BoundForm::Paper;  ///< the form of kg, kM, kc1, kc2
  Coordinates coordinates;            ///< the S the constants are for (S = I: joint coordinates)
  std::optional<double> lambda_min_tolerance;  ///< as asked (BoundsOptions), for the record
  double seconds = 0;
  PositivityProof positivity;  ///< the pivot bound (mass_matrix_pivots)
  bool complete() const;
  /// M(q) ≻ 0 proven: by the pivot bound or by a positive certified λm{M}.
  bool mass_matrix_positive() const;
  /// Names of the constants whose tolerance (or positivity target) was not met.
  std::vector<std::string> incomplete() const;
  const BoundConstant& get(const std::string& name) const;
};

/// Computes all six constants within options.max_seconds (a search stopped by it keeps a sound
/// bound, complete = false). Throws InputError when M(q) is proven not positive definite: the pivot
/// bound fails and a completed search finds λm{M} ≤ 0.
BoundsReport compute_bounds(const Robot& robot, const BoundsOptions& options);

/// One constant by name (for tests and benchmarks).
BoundConstant compute_bound(const Robot& robot, const std::string& name, const BoundsOptions& options);

}  // namespace rcgain
