// Controller gains of (11)–(13): u = −Kp q̃ − Kd q̃̇ − kD1‖q̃̇‖q̃̇ − KI z0 − Σ_k Qk ż_k.
#pragma once

#include <algorithm>
#include <optional>
#include <vector>

#include "rcgain/json_field.hpp"

namespace rcgain {

struct Gains {
  double alpha = 1;             ///< α, s⁻¹
  std::vector<double> Kp, Kd;   ///< diagonals, N·m and N·m·s
  double kD1 = 0;               ///< N·m·s²
  std::vector<double> KI;       ///< diagonal
  std::vector<std::vector<double>> Q;  ///< Q[k−1] diagonal for k = 1..N
  int N = 0;                    ///< number of oscillators

  double lambda_min_Kp() const { return *std::min_element(Kp.begin(), Kp.end()); }
  double lambda_min_Kd() const { return *std::min_element(Kd.begin(), Kd.end()); }
};

/// Gains for computed torque u = M(q)(q̈_d − Kd q̃̇ − Kp q̃) + C q̇ + g.
struct CtGains {
  std::vector<double> Kp, Kd;
};

/// Reads {"alpha", "Kp": [..] | v, "Kd": [..] | v, "kD1", "KI": [..] | v, "Q": [..] | v | [[..] per k], "N"}
/// for n joints (a scalar v means v·I).
Gains parse_gains(const Field& f, int n);
CtGains parse_ct_gains(const Field& f, int n);
/// A diagonal given as a scalar (v·I) or as n values.
std::vector<double> parse_diagonal(const Field& f, int n);

}  // namespace rcgain
