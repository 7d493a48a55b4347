// The largest eigenvalue over the convex hull of a set of symmetric matrices, soundly.
//
// On a box narrow enough for the rational Bernstein form (trig_bernstein.hpp) every entry of the
// mass matrix is the same convex combination of its ratios, M(q) = Σ_J λ_J(q) R[J], λ_J ≥ 0,
// Σ λ_J = 1. λmax is convex, so λmax(M(q)) ≤ max_J λmax(R[J]): no entry varies independently of
// the others, which is what an interval matrix of the entries' ranges would let them do.
#ifndef RCGAIN_HULL_EIGEN_HPP
#define RCGAIN_HULL_EIGEN_HPP

#include <vector>

#include <Eigen/Core>

namespace rcgain {

/// The matrices R[J], J = 0..count−1, of a symmetric n×n family, stored per entry: entry e
/// (upper triangle, row by row: (0,0), (0,1), …, (1,1), …) at index J is ratio[e][index[e][J]].
/// Each stored value is within error[e] of the exact one and at most magnitude[e] in size.
/// J is a number of n − 1 digits in `base` (count = base^(n−1)), and row k's entries depend only on
/// the digits k.. of J (as the mass matrix's M_kj depends only on the joints after k): index[e][J]
/// is the same for all J that agree in those digits. follows_digits() checks it.
struct MatrixFamily {
  int n = 0;
  int base = 5;
  long count = 0;
  std::vector<const double*> ratio;
  std::vector<const int*> index;
  std::vector<double> error;
  std::vector<double> magnitude;
};

/// A sound upper bound of λmax(σ Uᵀ A U) over every A in the convex hull of the family
/// (each member's entries anywhere within their errors), σ = ±1 (σ = −1: minus a lower bound of
/// λmin). U (n×n, nearly orthogonal: the eigenvectors of a member near the box centre) orders the
/// peel: column 0 the eigenvector of the extreme eigenvalue, then the next, and so on.
///
/// For each J, C = σ Uᵀ R[J] U (built row by row of R, the rows after k shared by every J with the
/// same digits from k on) is peeled from its last index up: with d an upper bound of λmax of
/// C's trailing block after index m, λmax of the block from m is at most
/// (C_mm + d)/2 + ‖((C_mm − d)/2, C_m,m+1..)‖₂, the larger eigenvalue of [[C_mm, ‖b‖], [‖b‖, d]]
/// (for a unit x = (x_m, y): xᵀCx ≤ C_mm x_m² + 2|x_m| ‖b‖ ‖y‖ + d ‖y‖²). That is second order in
/// the couplings where Gershgorin's discs are first order. The rounding of the congruence and of
/// the peel is bounded a priori and added (Weyl's inequality); see hull_eigen.cpp.
/// Sound ranges over the hull of the first two rows of σUᵀAU (rows 0 and 1: the extreme
/// eigenvector's and the next), min(2, n) × n.
struct HullRows {
  Eigen::MatrixXd lo, hi;
};

/// `rows` (may be null) receives HullRows, a by-product of the same pass.
/// Returns +inf when the family's sizes are wrong or a value is not finite. The digit structure
/// is the caller's to check, once per family shape (follows_digits: a pass over every index).
double hull_lambda_max(const MatrixFamily& family, const Eigen::MatrixXd& U, double sigma, HullRows* rows = nullptr);

/// Whether the family has the shape hull_lambda_max needs: count = base^(n−1), one ratio, index,
/// error and magnitude per entry, and row k's index independent of the digits below k.
bool follows_digits(const MatrixFamily& family);

}  // namespace rcgain

#endif
