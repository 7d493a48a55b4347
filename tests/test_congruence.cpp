// The rounding-aware congruences (congruence.hpp) against the same products in long double
// (64-bit significands: 2¹¹ times finer than the double rounding the bounds must cover), on
// matrices chosen for cancellation, and against the radius term's closed form.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "rcgain/congruence.hpp"

namespace rcgain {
namespace {

using LD = long double;

/// (VᵀXV)_kl in long double.
LD congruence_ld(const Eigen::MatrixXd& V, const Eigen::MatrixXd& X, int k, int l) {
  LD s = 0;
  for (int i = 0; i < V.rows(); ++i)
    for (int j = 0; j < V.rows(); ++j) s += static_cast<LD>(V(i, k)) * static_cast<LD>(X(i, j)) * static_cast<LD>(V(j, l));
  return s;
}

TEST(Congruence, EnclosesEveryMatrixInTheBoxWithCancellation) {
  std::mt19937 rng(21);
  std::normal_distribution<double> N(0.0, 1.0);
  std::uniform_real_distribution<double> U01(0.0, 1.0);
  for (int n : {1, 3, 7, 8}) {
    for (int trial = 0; trial < 40; ++trial) {
      Eigen::MatrixXd V = Eigen::MatrixXd::NullaryExpr(n, n, [&] { return N(rng); });
      Eigen::MatrixXd mid(n, n), rad(n, n);
      for (int i = 0; i < n; ++i)
        for (int j = i; j < n; ++j) {
          // large entries of both signs (every product cancels to a small sum) and, in half the
          // trials, no radius at all: then only the rounding term keeps the exact value inside
          mid(i, j) = mid(j, i) = std::ldexp(N(rng), static_cast<int>(40 * U01(rng)) - 20);
          rad(i, j) = rad(j, i) = trial % 2 == 0 ? 0.0 : 1e-3 * U01(rng);
        }
      const CongruenceEnclosure e = congruence_enclosure(V, mid, rad);
      const Eigen::MatrixXd S = abs_congruence_upper(V, mid.cwiseAbs()), R = abs_congruence_upper(V, rad);
      for (int s = 0; s < 20; ++s) {
        Eigen::MatrixXd X = mid;
        for (int i = 0; i < n; ++i)
          for (int j = i; j < n; ++j) {
            const double t = s == 0 ? 0.0 : (s % 2 ? (U01(rng) < 0.5 ? -1.0 : 1.0) : 2 * U01(rng) - 1);
            X(i, j) = X(j, i) = mid(i, j) + t * rad(i, j);
          }
        for (int k = 0; k < n; ++k)
          for (int l = 0; l < n; ++l) {
            const LD exact = congruence_ld(V, X, k, l);
            EXPECT_LE(static_cast<LD>(e.lower(k, l)), exact) << n << " " << trial << " " << k << l;
            EXPECT_GE(static_cast<LD>(e.upper(k, l)), exact) << n << " " << trial << " " << k << l;
          }
      }
      for (int k = 0; k < n; ++k)
        for (int l = 0; l < n; ++l) {
          // |V|ᵀP|V| in long double: the upper bounds hold it and exceed it by no more than the
          // rounding factor; the half-width is the radius term plus at most (4n + 8)u of S
          LD r = 0, m = 0;
          for (int i = 0; i < n; ++i)
            for (int j = 0; j < n; ++j) {
              const LD w = std::fabs(static_cast<LD>(V(i, k))) * std::fabs(static_cast<LD>(V(j, l)));
              r += w * rad(i, j);
              m += w * std::fabs(mid(i, j));
            }
          EXPECT_GE(static_cast<LD>(R(k, l)), r);
          EXPECT_GE(static_cast<LD>(S(k, l)), m);
          EXPECT_LE(static_cast<LD>(S(k, l)), m * (1 + 1e-13L) + 1e-280L);
          EXPECT_LE(e.half(k, l), (R(k, l) + (4.0 * n + 9) * std::ldexp(S(k, l), -53)) * (1 + 1e-15) + 1e-280);
        }
    }
  }
}

}  // namespace
}  // namespace rcgain
