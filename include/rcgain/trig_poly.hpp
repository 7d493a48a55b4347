// Trigonometric polynomials in joint angles, with interval coefficients.
//
// For a chain of revolute joints every entry of M(q) is a trigonometric polynomial of degree ≤ 2
// in each joint angle, and the potential energy U(q) (so g(q) = ∂U/∂q) one of degree ≤ 1:
// expressed in the frame of joint min(i, j), M_ij = Σ_k [m_k (z_i × r_ik)·(z_j × r_jk) +
// z_iᵀ R_k I_k R_kᵀ z_j] + δ_ij Jm_i G_i², where each joint's rotation (entries in span{1, cos q_l,
// sin q_l}, Rodrigues) enters each of the two factors of a product at most once (a rotation about
// z_j leaves z_j fixed, so z_j × R_j w = R_j (z_j × w)); U = Σ_k m_k gᵀ p_ck holds each rotation
// once. Derivatives, the Christoffel symbols and their derivatives are then polynomials of the
// same degrees, with coefficients that are exact linear maps of M's.
//
// Basis per variable θ: φ_0 = 1, φ_{2k−1} = cos kθ, φ_{2k} = sin kθ (k = 1..K); a polynomial in
// d variables is the tensor Σ_m c_m Π_l φ_{m_l}(θ_l), index Σ_l m_l (2K+1)^l. Coefficients are
// recovered from values on the grid θ_t = 2πt/(2K+1) by the discrete Fourier transform, which is
// exact (no aliasing) for degree ≤ K; done in interval arithmetic on interval values at interval
// nodes, the coefficients are enclosures of the true ones.
#pragma once

#include <functional>
#include <vector>

#include "rcgain/interval.hpp"

namespace rcgain {

struct TrigPoly {
  std::vector<int> vars;  ///< the joints, one tensor dimension each
  int K = 2;              ///< highest frequency per variable
  std::vector<Interval> c;  ///< (2K+1)^vars.size() coefficients

  int basis() const { return 2 * K + 1; }
  /// Value at the joint vector q (full length; only `vars` are read), in interval arithmetic.
  Interval operator()(const std::vector<Interval>& q) const;
};

/// Coefficients of E functions, each a trigonometric polynomial of degree ≤ K in the joints
/// `vars`, from `values(theta, out)`: enclosures of the E values with joint vars[l] at the
/// interval node theta[l] (others 0). Returns one polynomial per function.
std::vector<TrigPoly> interpolate_trig(const std::vector<int>& vars, int K, int E,
                                       const std::function<void(const std::vector<Interval>&, std::vector<Interval>&)>& values);

/// ∂p/∂q_joint (the zero polynomial on p's variables when p does not involve the joint).
TrigPoly derivative(const TrigPoly& p, int joint);

/// Σ w_i p_i for polynomials on the same variables and degree.
TrigPoly combine(const std::vector<std::pair<double, const TrigPoly*>>& terms);

/// Sets to exactly 0 every coefficient that varies with one of `joints` (a dependence ruled out
/// by a separate argument, e.g. M_ij's invariance in the joints up to min(i, j)).
void drop_dependence(TrigPoly& p, const std::vector<int>& joints);

/// The same polynomial on only the variables it depends on (some coefficient of nonzero
/// frequency in that variable is not exactly 0).
TrigPoly compact(const TrigPoly& p);

/// The family with its members equal up to sign and rounding merged, for a search of max |p| over
/// the family: members on the same variables and degree whose coefficients' midpoints agree, after
/// matching signs (|p| = |−p|), within `relative` × the larger's largest magnitude become one, the
/// coefficient-wise hull of both (±), which contains each of their coefficient sets: a sound
/// bound of max |p| for the merged member bounds each original's. origin[k] (if not null): the
/// index in `family` of output k's first member. (The bound constants' families repeat the same
/// function under different indices, mathematically equal and differing only in rounding: kc2 of
/// a random 7-joint robot has 798 non-zero members, 497 of them distinct.)
/// assignment[e] (if not null): the output that family member e went into.
std::vector<TrigPoly> merge_equal_up_to_sign(const std::vector<TrigPoly>& family, double relative,
                                             std::vector<int>* origin = nullptr, std::vector<int>* assignment = nullptr);

/// Half-turn symmetries of the spectrum: M(q + π e_l) = D M(q) D for a sign matrix D when every
/// entry M_ij with D_iD_j = 1 has no odd-frequency terms in joint l (cos q_l, sin q_l change sign
/// under the half turn, cos 2q_l, sin 2q_l do not) and every entry with D_iD_j = −1 has only those.
/// Proven up to what the interval coefficients leave open: with Δ = D M(q + π e_l) D − M(q), whose
/// entries are twice the wrong-parity part, |Δ_ij| ≤ δ_ij (its coefficients' magnitudes summed), so
/// λ(M(q + π e_l)) is within ‖δ‖∞ of λ(M(q)) at every q (Weyl). The eigenvalue searches then take
/// q_l over half the circle and add ‖δ‖∞ per halved joint to the bound.
struct HalfTurn {
  int joint;
  double slack;  ///< ‖δ‖∞, rounded up
};

/// For M (n×n row-major, entries of degree ≤ 2 per joint): the joints l ≥ 1 whose half turn is
/// such a symmetry with ‖δ‖∞ ≤ 10⁻³·tolerance·(M's largest coefficient): the bundled arms' shoulder joint (their wrists' too on the iiwa, Puma and UR5), up
/// to the small offsets of their identified centres of mass (‖δ‖∞ ≈ 2e-9).
std::vector<HalfTurn> half_turn_symmetries(const std::vector<TrigPoly>& M, int n, double tolerance);

}  // namespace rcgain
