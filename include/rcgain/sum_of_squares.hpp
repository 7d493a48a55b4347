// Certified max over the torus of F(q) = Σ_e w_e f_e(q)² for a family of trigonometric polynomials
// f_e (trig_poly.hpp) with weights w_e ≥ 0: the squared Frobenius norm of a derivative tensor whose
// distinct entries are the f_e (w_e the number of places entry e stands in the tensor), for the
// norm form of the bound constants (bounds.hpp, where the proof that they satisfy Property 2 stands).
//
// A best-first branch and bound (branch_and_bound.hpp) over the joints the family depends on. On a
// box narrow enough for the rational Bernstein form (trig_bernstein.hpp) every f_e is the same
// convex combination Σ_J λ_J(q) R_e[J] of its ratios R_e[J] (each within ε_e), so with
// ‖v‖_W² = Σ w_e v_e², by the convexity of the norm,
//   √F(q) ≤ max_J ‖R[J]‖_W + ‖ε‖_W,
// which, unlike the sum of the entries' squared enclosures, sees F's own variation: the entries of
// a derivative tensor turn into one another as the joints move while the norm barely changes (a
// pair cos q, sin q has F ≡ 1), and the entrywise sum, first order in the width, took the UR5's kM
// 541,243 boxes and 128 s at 1e-3 where this takes 7,708 boxes and 1 s. On the narrowest boxes, where
// |x_l| ≤ r_l about the centre c, each f_e also has the Taylor form of trig_max.hpp,
//   f_e(c + x) = a + L(x) + Q(x) + R,   L = g·x,  Q = Σ_{l≤m} h_lm x_l x_m,  |R| ≤ ρ,
// with a, g, h exact doubles and ρ covering the coefficients' radius, the rounding of a, g, h and the
// cubic and fourth-order terms. Then exactly
//   f_e² = a² + 2aL + (L² + 2aQ) + E,   E = 2LQ + Q² + 2(a + L + Q)R + R²,
//   |E| ≤ 2ℓκ + κ² + 2(|a| + ℓ + κ)ρ + ρ²,   ℓ = Σ|g_l| r_l ≥ |L|,  κ = Σ|h_lm| r_l r_m ≥ |Q|,
// so F has the second-order Taylor model Σ w_e (a² + 2aL + L² + 2aQ) with remainder Σ w_e |E|
// plus the rounding of its coefficients, at most γ Σ w_e (|a| + ℓ + κ)², γ = (E + 16)·2⁻⁵² (each
// coefficient a sum of E products of two or three doubles). Its maximum over the box is bounded by
// taylor_upper (trig_max.hpp). Near the maximiser F's gradient vanishes, so the bound converges
// like the search of max |f| (second order). Boxes too wide for the Bernstein form (the first
// splits) take the torus-wide Σ w_e G_e².
//
// Entries too small to matter are not expanded: when Σ over the smallest entries of w_e G_e²
// (G_e = Σ|coefficients| + radius ≥ max |f_e| over the torus) is at most `tail_fraction` × a value
// F attains, those entries enter every box with the constant w_e G_e² (sound: it bounds them
// everywhere; it loosens the bound by at most that fraction).
#pragma once

#include <vector>

#include "rcgain/branch_and_bound.hpp"
#include "rcgain/trig_poly.hpp"

namespace rcgain {

struct SumOfSquaresOptions {
  /// Joints the search branches over, ascending: every variable of every f_e must be among them.
  std::vector<int> free;
  int n_joints = 0;  ///< length of the joint vector `at` reports (joints outside `free` are 0)
  /// The smallest entries whose constant bound may loosen F by at most this fraction of F's
  /// attained value (0: every entry expanded on every box).
  double tail_fraction = 0;
};

/// max over q of Σ_e weights[e] · functions[e](q)², certified (upper ≥ the maximum, whatever the
/// rounding), with the value attained and where. Throws std::invalid_argument for a negative or
/// non-finite weight, mismatched sizes, or a variable outside options.free.
BranchAndBoundSummary max_sum_of_squares(const std::vector<TrigPoly>& functions, const std::vector<double>& weights,
                                         const SumOfSquaresOptions& options, const BranchAndBoundOptions& search);

}  // namespace rcgain
