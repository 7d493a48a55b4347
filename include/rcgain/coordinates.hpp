// The coordinates x = S⁻¹q the stability theorem is applied in: S a constant diagonal matrix ≻ 0
// (docs/coordinates.md has the argument in full).
//
// Premultiplying (1) by S and writing q = Sx gives a mechanical system in x:
//     M_x(x) ẍ + C_x(x, ẋ) ẋ + g_x(x) = S u + S d,
//     M_x = S M(Sx) S,   C_x = S C(Sx, Sẋ) S,   g_x = S g(Sx) = ∇_x U(Sx).
// M_x is symmetric positive definite, C_x is built from the Christoffel symbols of M_x (they are
// s_i s_j s_k c_ijk: the symbols are linear in ∂M and ∂/∂x_k = s_k ∂/∂q_k), so Ṁ_x − 2C_x is skew
// and Properties 1–2 hold for (M_x, C_x, g_x) with the constants of their derivatives:
//     (∂g_x/∂x)_ij = s_i s_j ∂g_i/∂q_j,              ∂(M_x)_ij/∂x_k = s_i s_j s_k ∂M_ij/∂q_k,
//     (c_x)_ijk = s_i s_j s_k c_ijk,                  ∂(c_x)_ijk/∂x_l = s_i s_j s_k s_l ∂c_ijk/∂q_l,
// each maximised over all x, which is all q (x ↦ Sx is onto). The reference in x is x_d = S⁻¹q_d,
// again a trigonometric polynomial of period 2π/ω, and (38)–(40) with these constants and
// ‖ẋ_d‖, ‖ẍ_d‖ give global asymptotic stability of x̃ = S⁻¹q̃ (hence of q̃) under the
// controller (11)–(13) written in x, and the L2 gain γ from S d to S⁻¹(q̃̇ + αq̃).
//
// That controller, read in joint coordinates (u = S⁻¹u_x), is the same law (11)–(13) with
//     Kp = S⁻¹Kp_x S⁻¹,  Kd = S⁻¹Kd_x S⁻¹,  KI = S⁻¹KI_x S⁻¹,  Qk = S⁻¹Qk_x   (diagonal),
// the same α, and the nonlinear damping kD1‖S⁻¹q̃̇‖ S⁻²q̃̇ (control_law.hpp). The bank: in x,
// ż0_x = S⁻¹w and z̈_k + k²ω²z_k = Qk_x S⁻¹w with w = q̃̇ + αq̃, and u_x's memory part is
// KI_x z0_x + Σ Qk_x ż_k; with z0 = S z0_x and the oscillators' states kept, ż0 = w and the
// joint-space memory S⁻¹(KI_x z0_x + Σ Qk_x ż_k) = (S⁻¹KI_x S⁻¹) z0 + Σ (S⁻¹Qk_x) ż_k, while
// the oscillators' input is (Qk_x S⁻¹) w = (S⁻¹Qk_x) w: one diagonal Qk at both ends, as (12)
// has it. Gains therefore stay joint-space numbers everywhere (what runs on the robot) and carry
// S with them (Gains::coordinates); λm{Kp_x} = min_i s_i² Kp_i is what the conditions see.
//
// With S = I every formula above is the paper's. With S_ii = M_ii(q_d(0))^(−1/2) the gains are
// proportional to each joint's inertia (Kp_i = λm{Kp_x}·M_ii), as arms are tuned in practice, and
// the zero-order-hold limit is set by μ_x = min_t λmin(S M(q_d(t)) S) instead of the lightest
// joint's inertia.
#pragma once

#include <string>
#include <vector>

#include "rcgain/interval.hpp"
#include "rcgain/model.hpp"
#include "rcgain/reference.hpp"

namespace rcgain {

/// How S was chosen (for reports and for the check that a bounds file fits a case).
enum class CoordinatesKind {
  Joint,     ///< S = I: the paper's joint coordinates
  Inertia,   ///< S_ii = M_ii(q_d(0))^(−β/2), at the reference's start
  Explicit,  ///< S given
};

struct Coordinates {
  CoordinatesKind kind = CoordinatesKind::Joint;
  double beta = 0;             ///< Inertia only: the exponent (1: gains proportional to inertia)
  std::vector<double> scale;   ///< S's diagonal; empty: S = I

  /// S = I (no scale, or every s_i exactly 1).
  bool identity() const;
  /// s_i (1 when the scale is empty).
  double s(int i) const { return scale.empty() ? 1.0 : scale[static_cast<std::size_t>(i)]; }
  /// "joint", "inertia" or "explicit".
  const char* kind_name() const;
  /// One line for reports: "joint (S = I)", "inertia (beta = 1): S = diag(...)".
  std::string describe() const;
};

/// S = I.
Coordinates joint_coordinates();
/// S_ii = M_ii(q_d(0))^(−β/2) on `model` (β in [0, 1]; 0 is S = I numerically).
Coordinates inertia_coordinates(const Model& model, const Reference& reference, double beta = 1.0);
/// S given (n positive finite values; std::invalid_argument otherwise).
Coordinates explicit_coordinates(std::vector<double> scale);

/// The same S (both identity, or the same values exactly): what a bounds file and a gain set must
/// share with the case they certify.
bool same_scale(const Coordinates& a, const Coordinates& b);

/// The reference in x: x_d = S⁻¹q_d (each joint's coefficients divided by s_i).
Reference scaled_reference(const Reference& reference, const Coordinates& coordinates);

/// Π s_{i_m} over the indices of a tensor entry, in interval arithmetic (so an enclosure of the
/// exact product): the chain-rule weight of that entry of the scaled model's derivatives.
Interval entry_weight(const Coordinates& coordinates, const int* index, int count);

/// The weights of every entry of a flat row-major tensor with `rank` indices over n joints
/// (entry e has the base-n digits of e as its indices), in interval arithmetic.
std::vector<Interval> tensor_weights(const Coordinates& coordinates, int n, int rank);

/// min_i s_i² v_i rounded down: λm{S V S} of a diagonal V ≻ 0 (a certified lower bound).
double scaled_min_diagonal(const Coordinates& coordinates, const std::vector<double>& v);

}  // namespace rcgain
