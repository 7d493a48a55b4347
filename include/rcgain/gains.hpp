// Controller gains of (11)–(13): u = −Kp q̃ − Kd q̃̇ − kD1‖q̃̇‖q̃̇ − KI z0 − Σ_k Qk ż_k, in joint
// space; in coordinates x = S⁻¹q (coordinates.hpp) the damping term is kD1‖S⁻¹q̃̇‖S⁻²q̃̇ and the
// gains the conditions see are S Kp S, S Kd S.
#pragma once

#include <algorithm>
#include <optional>
#include <vector>

#include "rcgain/coordinates.hpp"

namespace rcgain {

struct Gains {
  double alpha = 1;             ///< α, s⁻¹
  std::vector<double> Kp, Kd;   ///< diagonals, N·m and N·m·s
  double kD1 = 0;               ///< N·m·s²
  std::vector<double> KI;       ///< diagonal
  std::vector<std::vector<double>> Q;  ///< Q[k−1] diagonal for k = 1..N
  int N = 0;                    ///< number of oscillators
  /// The coordinates the gains were designed in: S enters the damping term's metric, and the
  /// certificate reads λm{S Kp S}, λm{S Kd S}. Default S = I.
  Coordinates coordinates;

  /// λm{Kp}, λm{Kd} in joint space.
  double lambda_min_Kp() const { return *std::min_element(Kp.begin(), Kp.end()); }
  double lambda_min_Kd() const { return *std::min_element(Kd.begin(), Kd.end()); }
  /// λm{S Kp S} = min s_i² Kp_i, λm{S Kd S}, rounded down (what (38)–(40) see).
  double lambda_min_Kp_x() const { return scaled_min_diagonal(coordinates, Kp); }
  double lambda_min_Kd_x() const { return scaled_min_diagonal(coordinates, Kd); }
};

/// Gains for computed torque u = M(q)(q̈_d − Kd q̃̇ − Kp q̃) + C q̇ + g.
struct CtGains {
  std::vector<double> Kp, Kd;
};

/// The joint-space gains of gains stated in coordinates x = S⁻¹q (coordinates.hpp):
/// Kp, Kd, KI ← S⁻¹(·)S⁻¹, Qk ← S⁻¹Qk; α, kD1, N kept; the result carries `coordinates`.
Gains joint_space_gains(Gains x_gains, const Coordinates& coordinates);
}  // namespace rcgain
