// Range enclosure of a trigonometric polynomial over a box by its rational Bernstein form.
//
// On a box θ_l ∈ [c_l − r_l, c_l + r_l] put θ_l = c_l + x_l and t_l = tan(x_l/2) ∈ [−τ_l, τ_l],
// τ_l ≥ tan(r_l/2). Then cos x = (1 − t²)/(1 + t²), sin x = 2t/(1 + t²), and each basis function
// of degree ≤ K in θ_l, times (1 + t_l²)^K, is a polynomial of degree 2K in t_l:
//   K = 2: 1 → 1 + 2t² + t⁴, cos x → 1 − t⁴, sin x → 2t + 2t³, cos 2x → 1 − 6t² + t⁴, sin 2x → 4t − 4t³
//   K = 1: 1 → 1 + t²,       cos x → 1 − t², sin x → 2t
// (cos kθ = cos kc cos kx − sin kc sin kx, and likewise sin kθ). So f = P(t)/D(t) with
// D = Π_l (1 + t_l²)^K, and in the tensor Bernstein basis B_J of degree 2K per variable on the
// t-box, P = Σ b_J B_J and D = Σ w_J B_J with w_J = Π_l W_l[j_l] > 0 when every τ_l < 1 (a box
// narrower than π in every variable). f is then a convex combination of the ratios b_J/w_J
// (weights w_J B_J/D ≥ 0), so min_J b_J/w_J ≤ f ≤ max_J b_J/w_J over the box: the rational
// Bernstein enclosure (Farouki and Rajan 1987; Garloff's range bounds for polynomials). It is
// exact at the box corners and converges quadratically with the width, so on boxes of width
// 0.1–1.5 rad, where the Taylor form of trig_max.hpp is useless (its remainder grows with
// (Σ k_l r_l)⁴), it is the tighter bound; trig_max takes the smaller of the two on every box.
//
// The ratios come from one tensor contraction of the coefficients with a (2K+1)×(2K+1) matrix per
// variable, T_l[m][j] = (Bernstein coefficient j of (1 + t²)^K φ_m(c_l + x)) / W_l[j], computed in
// interval arithmetic (interval.hpp: sin, cos, the thirds of the degree elevation) and used at its
// midpoint. Soundness: with β_l ≥ max |mid T_l|, δ_l ≥ the radius of T_l and a1 = Σ|a_m|, every
// ratio is within a1·(Π_l(β_l + δ_l)(1 + γ) − Π_l β_l) of its computed value, γ = 2d(2K + 2)·2⁻⁵³
// for the d nested sums of 2K + 1 products; the interval coefficients add Σρ_m (|basis| ≤ 1), and
// τ_l is tan(r_l/2) rounded up by 4 ulps (glibc's tan is within 1 ulp), so the t-box covers the box.
#pragma once

#include <vector>

#include "rcgain/trig_poly.hpp"

namespace rcgain {

class BernsteinForm {
 public:
  /// Boxes with a half-width above this (τ = tan(r/2) ≈ 0.84) are not enclosed: near τ = 1 the
  /// weights W_l vanish and the ratios lose all meaning.
  static constexpr double kMaxHalfWidth = 1.4;

  explicit BernsteinForm(const TrigPoly& p);
  /// A sound enclosure lower ≤ f ≤ upper on the box centred at c (one per variable of p) with
  /// half-widths r; false (nothing written) when some r_l exceeds kMaxHalfWidth.
  /// `split_weight` (may be null; one per variable): the largest difference between neighbouring
  /// ratios along each variable, where splitting would tighten the enclosure most.
  bool enclose(const double* c, const double* r, double& lower, double& upper, double* split_weight = nullptr) const;
  /// The contraction over every variable but `cut` of a box (contract_except), with the box it was
  /// made on: enclose_piece refuses a box that differs from it in another variable.
  struct Partial {
    std::vector<double> x;  ///< the layout of the coefficients, variable `cut` still in the trigonometric basis
    std::vector<double> c, r;
    int cut = -1;
  };
  /// The pieces of one box cut along variable l share every variable but l, so the contraction
  /// over those is done once for all of them (on a box cut in halves 2d − 2 of the 2d steps are
  /// shared: d + 1 steps in place of 2d). False (nothing written) when some r_v, v ≠ l, exceeds
  /// kMaxHalfWidth.
  bool contract_except(const double* c, const double* r, int l, Partial& partial) const;
  /// enclose() on the box (c, r) from the Partial of a box that differs from this one at most in
  /// variable partial.cut: one contraction step (that variable), then the same enclosure, error
  /// bound and split weights as enclose(), equal to rounding (both within the error bound: the same
  /// d nested sums, in another order). Throws std::logic_error for a box that differs elsewhere.
  bool enclose_piece(const Partial& partial, const double* c, const double* r, double& lower, double& upper,
                     double* split_weight = nullptr) const;
  /// The least and largest of x[0..n) (n ≥ 1); a NaN or infinity among them gives −∞ and +∞, so an
  /// enclosure read from them stays sound. Vectorised: std::minmax_element had been a fifth of a
  /// 7-joint kc2 search.
  static void range(const double* x, long n, double& lo, double& hi);
  /// The largest difference between neighbouring entries along each of the d variables of a
  /// ratio tensor x (index Σ_l j_l P^l), into w[0..d).
  static void neighbour_steps(const double* x, int d, int P, double* w);
  /// The variable a branch and bound over boxes of half-widths r[0..d) should split, given the one
  /// it chose: the widest while some variable is too wide for the enclosure, and never one a million
  /// times thinner than the widest (trig_max's and the eigenvalue search's common rule).
  static int split_variable(const double* r, int d, int chosen);
  /// The pieces to cut a variable of half-width r into: 3 while it still spans the torus
  /// (r > 2 kMaxHalfWidth), else 2. Thirds (half-width π/3) are within the enclosure's reach at
  /// once, halves (π/2) are not: a d-variable box reaches its first enclosures on 3^d boxes
  /// instead of 4^d, with the 2^d between them bounded only by the torus-wide sum (729 against
  /// 4096 + 64 at d = 6). On a random 7-joint robot (seed 2) kM went from a gap of 0.93 after
  /// 11.5 s to complete at 1e-3 in 4.4 s.
  static int split_parts(double r) { return r > 2 * kMaxHalfWidth ? 3 : 2; }
  /// f(c) in double precision (an attained value; no enclosure).
  double value(const double* c) const;
  /// The ratios b_J/w_J themselves, index Σ_l j_l (2K+1)^l (j_l the Bernstein index of variable l),
  /// each within `error` of its exact value: on the box f is a convex combination of them with
  /// weights w_J B_J/D that depend on the box alone — the same for every polynomial of the same
  /// degree on the same box (a polynomial that ignores a variable is constant along its index).
  bool ratios(const double* c, const double* r, std::vector<double>& ratio, double& error) const;
  int variables() const { return d_; }
  int basis() const { return P_; }

 private:
  /// The ratios in a per-thread buffer (valid until the thread's next call), or null.
  const double* contract(const double* c, const double* r, double& error) const;
  int d_ = 0, K_ = 0, P_ = 0;
  std::vector<double> a_;  ///< midpoints of the coefficients, the tensor layout of trig_poly.hpp
  double radius_ = 0, a1_ = 0;
};

}  // namespace rcgain
