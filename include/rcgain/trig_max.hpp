// Certified max over the torus of |f| for a family of trigonometric polynomials (trig_poly.hpp).
//
// Per polynomial, a best-first branch and bound on boxes of its own variables (only those it
// depends on). A box with centre c and half-widths r is bounded by the second-order Taylor form
// at c with the exact remainder of a trigonometric polynomial:
//   f(c + x) = f(c) + Σ J_l x_l + Σ_{l≤m} J_lm x_l x_m + R,  |R| ≤ (1/6) Σ_m |a_m| (Σ_l k_l(m) r_l)³,
// (k_l(m) the frequency of term m in variable l; each basis product is a sum of exponentials of
// unit total weight whose third directional derivative is bounded by (Σ k_l r_l)³). The quadratic
// is bounded variable by variable (exact 1-D maxima) plus Σ_{l<m} |J_lm| r_l r_m. Near a maximum
// the gap shrinks like r², not r: few boxes reach 1e-6.
//
// Soundness: the interval coefficients c_m = a_m ± ρ_m give |f − f_a| ≤ Σ ρ_m everywhere; the
// Taylor data of f_a are computed in double precision, with a priori error bound
// γ·Σ|a_m|·(1 + KΣr_l)²·4, γ = (terms + 3d + 16)·2⁻⁵² (each jet component is a sum of ≤ terms
// products of ≤ d + 1 factors, each factor within 2 ulps: glibc's sin and cos are within 1 ulp);
// both are added to every box bound. The bound of a polynomial over the whole torus, Σ|a_m| + Σρ_m,
// settles the polynomials that cannot reach the best value found.
#pragma once

#include <array>
#include <functional>
#include <limits>
#include <vector>

#include "rcgain/trig_poly.hpp"

namespace rcgain {

constexpr int kMaxTaylorVars = 8;
constexpr int kMaxTaylorK = 2;

/// f(c + x) = f0 + Σ g_l x_l + Σ_{l≤m} h_lm x_l x_m + R with |R| ≤ remainder for |x_l| ≤ r_l
/// (remainder includes the coefficients' radius and the rounding of f0, g, h).
struct TaylorExpansion {
  int d = 0;
  double f0 = 0, remainder = 0;
  std::array<double, kMaxTaylorVars> g{};
  std::array<std::array<double, kMaxTaylorVars>, kMaxTaylorVars> h{};  ///< upper triangle (l ≤ m)
};

/// The second-order Taylor form of one trigonometric polynomial (on its own variables), by
/// contracting the coefficient tensor with univariate second-order jets at the centre.
class TaylorForm {
 public:
  explicit TaylorForm(const TrigPoly& p);
  /// The expansion at centre c (one per variable) valid on half-widths r.
  void expand(const double* c, const double* r, TaylorExpansion& out);
  /// Σ|a_m| + Σρ_m ≥ max |f| over the torus.
  double global_bound() const { return global_; }
  /// How much variable l contributes to the overestimation of the box bound.
  double split_weight(const TaylorExpansion& t, const double* r, int l) const;

 private:
  std::vector<int> vars_;
  int d_ = 0, K_ = 0, P_ = 0, jn_ = 1;
  std::vector<double> a_, w3_;
  double radius_ = 0, a1_ = 0, global_ = 0, gamma_ = 0;
  std::array<int, kMaxTaylorVars> lin_{};
  std::array<std::array<int, kMaxTaylorVars>, kMaxTaylorVars> quad_{};
  std::vector<double> buf_[2];
};

/// A sound upper bound of sign·f over |x_l| ≤ r_l from its expansion (sign = ±1): the quadratic
/// bounded variable by variable (exact 1-D maxima) plus Σ_{l<m} |h_lm| r_l r_m, plus the remainder.
double taylor_upper(const TaylorExpansion& t, const double* r, double sign);

struct TrigMaxOptions {
  double tolerance = 1e-6;  ///< stop when the bound is within this relative gap of the best value
  double max_seconds = std::numeric_limits<double>::infinity();
  int threads = 1;          ///< polynomials are searched in parallel
  std::function<void(double, double, std::size_t)> progress;  ///< (bound, attained, open boxes)
};

struct TrigMaxSummary {
  double upper = 0;     ///< certified: |f_e(q)| ≤ upper for every e and q
  double attained = 0;  ///< |f_e(at)| for the best e found (double evaluation)
  std::vector<double> at;  ///< joint vector (length n_joints; joints no polynomial uses are 0)
  int function = -1;       ///< the e attaining
  long boxes = 0;
  /// true only when upper − attained ≤ tolerance·attained + absolute_floor (upper sound either way)
  bool complete = true;
  double seconds = 0;
  double gap = 0;
  double absolute_floor = 0;  ///< tolerance·2⁻⁴⁰·(largest Σ|a_m| of the family): relative in any units
};

TrigMaxSummary max_abs_over_torus(const std::vector<TrigPoly>& functions, int n_joints, const TrigMaxOptions& options);

}  // namespace rcgain
