// Certified max over the torus of |f| for a family of trigonometric polynomials (trig_poly.hpp).
//
// One best-first branch and bound for the whole family: a single queue holds the boxes of every
// polynomial (each on its own variables, only those it depends on), and the box with the largest
// bound of any polynomial is split next, so the certified maximum falls as fast as it can and a
// search stopped by the time limit is as tight as it can be everywhere. A box narrower than
// 2·BernsteinForm::kMaxHalfWidth in every variable is bounded by the rational Bernstein enclosure
// (trig_bernstein.hpp) and split where neighbouring ratios differ most; that enclosure beat the
// Taylor form below on every box of the 6- and 7-joint searches, and took the Panda's kM from a gap
// of 1.4 after 30 s to 1e-3 in 12 s. Wider boxes (the first splits: their widest variable is split
// until all are narrow enough) and the narrowest (Σ K r_l ≤ 0.25, where the Taylor form's cubic
// convergence can win at tight tolerances) are bounded by the third-order Taylor form at c with
// the exact remainder of a trigonometric polynomial:
//   f(c + x) = f(c) + Σ g_l x_l + Σ_{l≤m} h_lm x_l x_m + Σ t_lmn x_l x_m x_n + R,
//   |R| ≤ (1/24) Σ_m |a_m| (Σ_l k_l(m) r_l)⁴,
// (k_l(m) the frequency of term m in variable l; each basis product is a sum of exponentials of
// unit total weight whose fourth directional derivative is bounded by (Σ k_l r_l)⁴). The cubic
// part is bounded by Σ|t| r r r; the quadratic by the smaller of (a) variable by variable (exact
// 1-D maxima) plus Σ_{l<m} |h_lm| r_l r_m and (b) the cross terms split into the diagonal by AM–GM.
// A new best box centre is lifted to its local maximum (Newton steps), so the stopping threshold
// attained·(1 + tol) starts near the true maximum.
//
// Soundness: the interval coefficients c_m = a_m ± ρ_m give |f − f_a| ≤ Σ ρ_m everywhere; the
// Taylor data of f_a are computed in double precision, with a priori error bound
// γ·Σ|a_m|·(1 + KΣr_l)³·4, γ = (terms + 4d + 16)·2⁻⁵² (each jet component is a sum of ≤ terms
// products of ≤ d + 1 factors, each factor within 3 ulps: glibc's sin and cos are within 1 ulp);
// both are added to every box bound. The bound of a polynomial over the whole torus, Σ|a_m| + Σρ_m,
// settles the polynomials that cannot reach the best value found.
#pragma once

#include <array>
#include <functional>
#include <limits>
#include <vector>

#include "rcgain/search_budget.hpp"
#include "rcgain/trig_poly.hpp"

namespace rcgain {

constexpr int kMaxTaylorVars = 8;
constexpr int kMaxTaylorK = 2;
/// Boxes with Σ_l K r_l at most this (K the degree per variable, r_l the half-widths) are bounded
/// by the Taylor form as well as by the Bernstein enclosure (trig_max.cpp, bounds.cpp's eigenvalues).
constexpr double kTaylorReach = 0.25;
/// Boxes too wide for the Bernstein enclosure with Σ_l K r_l above this are not Taylor-expanded.
constexpr double kTaylorWideReach = 3.0;

/// f(c + x) = f0 + Σ g_l x_l + Σ_{l≤m} h_lm x_l x_m + R with |R| ≤ remainder for |x_l| ≤ r_l
/// (remainder includes the coefficients' radius and the rounding of f0, g, h).
struct TaylorExpansion {
  int d = 0;
  double f0 = 0, remainder = 0;
  std::array<double, kMaxTaylorVars> g{};
  std::array<std::array<double, kMaxTaylorVars>, kMaxTaylorVars> h{};  ///< upper triangle (l ≤ m)
  std::array<double, kMaxTaylorVars> share{};  ///< variable l's part of the remainder (to choose a split)
};

/// The Taylor form of one trigonometric polynomial (on its own variables): the third-order jet at
/// the centre by contracting the coefficient tensor with univariate third-order jets, one variable
/// at a time. The expansion keeps the quadratic part; the cubic part is bounded by Σ|t_lmn| r_l r_m
/// r_n and added to the remainder with the fourth-order term (1/24) Σ_m |a_m| (Σ_l k_l(m) r_l)⁴
/// (each basis product is a sum of exponentials e^{iω·θ} of unit total weight, |ω·x| ≤ Σ k_l r_l).
/// Against the bare third-order remainder (1/6) Σ|a_m|(Σ k r)³ this lets boxes be several times
/// wider for the same gap, which in 6 or 7 variables is the difference between 10⁶ boxes and 10⁴.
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
  int d_ = 0, K_ = 0, P_ = 0;
  std::vector<double> a_;
  double radius_ = 0, a1_ = 0, global_ = 0, gamma_ = 0;
  // the fourth-order remainder Σ_m |a_m| (k(m)·r)⁴ grouped by frequency vector k: weights A_k
  std::vector<double> freq_weight_;
  std::vector<std::array<unsigned char, kMaxTaylorVars>> freq_;
  // jet layout: monomials of degree ≤ 3 in the variables contracted so far; contraction step q
  // (variable d−1−q) maps monomial i of step q−1 and power e to next_[q][4 i + e] (−1: degree > 3)
  std::vector<std::vector<int>> next_;
  std::vector<int> count_;  ///< monomials after each step
  std::vector<std::array<unsigned char, kMaxTaylorVars>> mono_;  ///< final monomials: power per variable
};

/// A sound upper bound of sign·f over |x_l| ≤ r_l from its expansion (sign = ±1): the quadratic
/// bounded variable by variable (exact 1-D maxima) plus Σ_{l<m} |h_lm| r_l r_m, plus the remainder.
double taylor_upper(const TaylorExpansion& t, const double* r, double sign);

struct TrigMaxOptions {
  double tolerance = 1e-6;  ///< stop when the bound is within this relative gap of the best value
  double max_seconds = std::numeric_limits<double>::infinity();
  /// If set, the time limit instead of max_seconds: the search may be paused and resumed.
  SearchBudget* budget = nullptr;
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
