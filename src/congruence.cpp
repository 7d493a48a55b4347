// congruence.hpp: the error analysis is in the header.
#include "rcgain/congruence.hpp"

#include <cmath>

#include "rcgain/interval.hpp"

namespace rcgain {

namespace {

/// g = (4n + 8)u: at least twice γ_{2n+1} (n ≤ 64).
double rounding_factor(Eigen::Index n) { return std::ldexp(4.0 * static_cast<double>(n) + 8.0, -53); }

}  // namespace

Eigen::MatrixXd abs_congruence_upper(const Eigen::MatrixXd& V, const Eigen::MatrixXd& P) {
  const Eigen::MatrixXd A = V.cwiseAbs();
  Eigen::MatrixXd S = A.transpose() * (P * A);
  // the exact S ≤ fl(S)/(1 − γ_{2n+1}) ≤ fl(S)(1 + g); every product of the sums may also have
  // lost up to 2⁻¹⁰⁷⁴ to gradual underflow (at most 2n² of them: far below 1e-290)
  const Interval inflate = Interval(1.0) + Interval(rounding_factor(V.rows()));
  for (Eigen::Index k = 0; k < S.rows(); ++k)
    for (Eigen::Index l = 0; l < S.cols(); ++l) S(k, l) = (Interval(S(k, l)) * inflate + Interval(1e-290)).upper();
  return S;
}

CongruenceEnclosure congruence_enclosure(const Eigen::MatrixXd& V, const Eigen::MatrixXd& mid, const Eigen::MatrixXd& rad) {
  CongruenceEnclosure e;
  e.centre = V.transpose() * (mid * V);
  const Eigen::MatrixXd S = abs_congruence_upper(V, mid.cwiseAbs()), R = abs_congruence_upper(V, rad);
  const Interval g(rounding_factor(V.rows()));
  e.half.resize(e.centre.rows(), e.centre.cols());
  for (Eigen::Index k = 0; k < e.half.rows(); ++k)
    for (Eigen::Index l = 0; l < e.half.cols(); ++l)
      e.half(k, l) = (Interval(R(k, l)) + g * Interval(S(k, l)) + Interval(1e-290)).upper();
  return e;
}

double CongruenceEnclosure::lower(int k, int l) const { return (Interval(centre(k, l)) - Interval(half(k, l))).lower(); }
double CongruenceEnclosure::upper(int k, int l) const { return (Interval(centre(k, l)) + Interval(half(k, l))).upper(); }

}  // namespace rcgain
