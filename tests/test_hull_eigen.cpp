// The eigenvalue bound over the convex hull of a matrix family (hull_eigen.hpp) against the exact
// eigenvalues of its members, of random points of its hull and of members moved within their
// errors; the shape check; and the climb of the attained value (eigen_ascent.hpp) against dense
// sampling and central differences. The search that uses both is checked on a 7-joint arm.
#include <cmath>
#include <random>
#include <tuple>

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include "rcgain/bounds.hpp"
#include "rcgain/eigen_ascent.hpp"
#include "rcgain/hull_eigen.hpp"
#include "random_robots.hpp"
#include "test_util.hpp"

namespace rcgain {
namespace {

/// A family of n×n matrices R[J] = A + spread·P[J] on base^(n−1) indices, row k's entries a
/// function of the digits k.. of J only (as the mass matrix's), with storage that MatrixFamily views.
struct RandomFamily {
  int n, base;
  long count = 1;
  std::vector<std::vector<double>> values;  // per entry, on its own digits
  std::vector<std::vector<int>> index;
  MatrixFamily family;

  RandomFamily(int n_, int base_, double spread, double error, std::mt19937& rng) : n(n_), base(base_) {
    for (int l = 0; l + 1 < n; ++l) count *= base;
    std::normal_distribution<double> N(0.0, 1.0);
    Eigen::MatrixXd B = Eigen::MatrixXd::NullaryExpr(n, n, [&] { return N(rng); });
    const Eigen::MatrixXd A = B * B.transpose() / n + Eigen::MatrixXd::Identity(n, n);
    family.n = n;
    family.base = base;
    family.count = count;
    for (int k = 0; k < n; ++k) {
      long low = 1;
      for (int l = 0; l < k; ++l) low *= base;
      for (int j = k; j < n; ++j) {
        std::vector<double> v(count / low);
        for (double& x : v) x = A(k, j) + spread * N(rng);
        std::vector<int> ix(count);
        for (long J = 0; J < count; ++J) ix[J] = static_cast<int>(J / low);
        double mag = 0;
        for (double x : v) mag = std::max(mag, std::fabs(x));
        values.push_back(std::move(v));
        index.push_back(std::move(ix));
        family.error.push_back(error);
        family.magnitude.push_back(mag);
      }
    }
    for (std::size_t e = 0; e < values.size(); ++e) {
      family.ratio.push_back(values[e].data());
      family.index.push_back(index[e].data());
    }
  }

  Eigen::MatrixXd member(long J) const {
    Eigen::MatrixXd R(n, n);
    for (int i = 0, e = 0; i < n; ++i)
      for (int j = i; j < n; ++j, ++e) R(i, j) = R(j, i) = values[e][index[e][J]];
    return R;
  }
};

double lambda_max(const Eigen::MatrixXd& A) {
  return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(A, Eigen::EigenvaluesOnly).eigenvalues().maxCoeff();
}

/// U for the peel: the eigenvectors of A, the extreme one (largest for σ = 1) first.
Eigen::MatrixXd peel_basis(const Eigen::MatrixXd& A, double sigma) {
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(A);
  const int n = static_cast<int>(A.rows());
  Eigen::MatrixXd U(n, n);
  for (int k = 0; k < n; ++k) U.col(k) = es.eigenvectors().col(sigma > 0 ? n - 1 - k : k);
  return U;
}

TEST(HullEigen, OneMatrixGivesItsExtremeEigenvalues) {
  std::mt19937 rng(11);
  for (int n : {1, 2, 5, 7}) {
    RandomFamily f(n, 3, 0.0, 0.0, rng);  // every member the same matrix A
    ASSERT_TRUE(follows_digits(f.family));
    const Eigen::MatrixXd A = f.member(0);
    const Eigen::VectorXd ev = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(A).eigenvalues();
    // in A's own eigenvectors C is diagonal up to rounding: the peel is exact up to its a-priori
    // rounding margin (about 1e-11 relative at n = 7)
    const double up = hull_lambda_max(f.family, peel_basis(A, 1), 1);
    EXPECT_GE(up, ev(n - 1)) << n;
    EXPECT_LE(up, ev(n - 1) + 1e-10 * ev(n - 1)) << n;
    const double low = -hull_lambda_max(f.family, peel_basis(A, -1), -1);
    EXPECT_LE(low, ev(0)) << n;
    EXPECT_GE(low, ev(0) - 1e-10 * ev(n - 1)) << n;
  }
}

TEST(HullEigen, BoundsEveryPointOfTheHullAndEveryMemberWithinItsError) {
  std::mt19937 rng(12);
  for (const auto& [n, spread, error] : {std::tuple{3, 0.05, 1e-3}, std::tuple{5, 0.05, 1e-3}, std::tuple{7, 0.05, 1e-3},
                                         std::tuple{5, 1e-3, 1e-5}, std::tuple{7, 1e-3, 1e-5}}) {
    RandomFamily f(n, 3, spread, error, rng);
    ASSERT_TRUE(follows_digits(f.family));
    Eigen::MatrixXd mean = Eigen::MatrixXd::Zero(n, n);
    double members_max = -1e300, members_min = 1e300;
    for (long J = 0; J < f.count; ++J) {
      mean += f.member(J) / static_cast<double>(f.count);
      members_max = std::max(members_max, lambda_max(f.member(J)));
      members_min = std::min(members_min, -lambda_max(-f.member(J)));
    }
    HullRows rows_up, rows_low;
    const Eigen::MatrixXd Uup = peel_basis(mean, 1), Ulow = peel_basis(mean, -1);
    const double up = hull_lambda_max(f.family, Uup, 1, &rows_up);
    const double low = -hull_lambda_max(f.family, Ulow, -1, &rows_low);
    ASSERT_EQ(rows_up.lo.rows(), 2);
    ASSERT_EQ(rows_up.lo.cols(), n);
    EXPECT_GE(up, members_max + error) << n;
    EXPECT_LE(low, members_min - error) << n;
    if (spread < 1e-2) {
      // tight: within the errors' own effect (‖|U|ᵀErr|U|‖∞ ≤ n²·error) and the peel's excess,
      // second order in the members' spread
      EXPECT_LE(up, members_max + n * n * error + 1e-4) << n;
      EXPECT_GE(low, members_min - n * n * error - 1e-4) << n;
    }
    std::uniform_real_distribution<double> U01(0.0, 1.0);
    std::uniform_int_distribution<long> pick(0, f.count - 1);
    for (int s = 0; s < 300; ++s) {
      // a random point of the hull (a few members, random weights), each entry moved by ±error
      Eigen::MatrixXd X = Eigen::MatrixXd::Zero(n, n);
      double total = 0;
      for (int m = 0; m < 4; ++m) {
        const double w = U01(rng);
        X += w * f.member(pick(rng));
        total += w;
      }
      X /= total;
      for (int i = 0; i < n; ++i)
        for (int j = i; j < n; ++j) {
          const double e = (U01(rng) < 0.5 ? -error : error);
          X(i, j) += e;
          if (j != i) X(j, i) += e;
        }
      EXPECT_LE(lambda_max(X), up) << n;
      EXPECT_GE(-lambda_max(-X), low) << n;
      // the first two rows of ±UᵀXU lie in the reported ranges
      const Eigen::MatrixXd Cu = Uup.transpose() * X * Uup, Cl = -(Ulow.transpose() * X * Ulow);
      for (int m = 0; m < 2; ++m)
        for (int l = 0; l < n; ++l) {
          EXPECT_GE(Cu(m, l), rows_up.lo(m, l));
          EXPECT_LE(Cu(m, l), rows_up.hi(m, l));
          EXPECT_GE(Cl(m, l), rows_low.lo(m, l));
          EXPECT_LE(Cl(m, l), rows_low.hi(m, l));
        }
    }
  }
}

// The members that differ only in digit 0 are peeled together, eight lanes at a time, with the
// last group partly filled: one member far above the rest must be found wherever it sits (the
// first lane, the last, a lane of the partial group, the last member), and the lanes compute the
// one-member peel to the bit, so the bound is the same wherever that member is.
TEST(HullEigen, EveryLaneOfTheGroupedPeelCountsAndGivesTheSameBits) {
  std::mt19937 rng(16);
  for (const auto& [n, base] : {std::tuple{2, 5}, std::tuple{3, 8}, std::tuple{4, 11}, std::tuple{5, 9}, std::tuple{7, 5}}) {
    RandomFamily f(n, base, 0.0, 1e-9, rng);  // every member A; then member J* gets +100 at (0, 0)
    ASSERT_TRUE(follows_digits(f.family));
    const Eigen::MatrixXd A = f.member(0);
    Eigen::MatrixXd Ab = A;
    Ab(0, 0) += 100;
    f.family.magnitude[0] = std::fabs(Ab(0, 0));
    const double exact = lambda_max(Ab);
    const Eigen::MatrixXd U = peel_basis(Ab, 1);  // exact for the bumped member: the others are far below
    double first = 0;
    const long last = f.count - 1;
    for (long digit0 : {0L, 7L % base, static_cast<long>(base - 1), 8L % base}) {
      for (long J : {digit0, last - (base - 1) + digit0}) {  // in the first and the last run of digit 0
        f.values[0][J] += 100;  // entry (0, 0) follows every digit: member J alone
        const double up = hull_lambda_max(f.family, U, 1);
        f.values[0][J] -= 100;
        EXPECT_GE(up, exact + 1e-9) << n << " base " << base << " J " << J;
        EXPECT_LE(up, exact + n * n * 1e-9 + 1e-9 * exact) << n << " base " << base << " J " << J;
        if (first == 0) first = up;
        EXPECT_EQ(up, first) << n << " base " << base << " J " << J;
      }
    }
    // without the bump every member is A, whose peel in Ab's eigenvectors is far below
    EXPECT_LT(hull_lambda_max(f.family, U, 1), exact - 50) << n;
  }
}

TEST(HullEigen, RefusesMalformedFamiliesAndNonFiniteValues) {
  std::mt19937 rng(13);
  RandomFamily f(4, 3, 0.05, 0.0, rng);
  const Eigen::MatrixXd U = peel_basis(f.member(0), 1);
  ASSERT_TRUE(std::isfinite(hull_lambda_max(f.family, U, 1)));
  // row 1's entries may not follow digit 0
  std::vector<int> bad = f.index[f.n];  // entry (1, 1)
  bad[1] = bad[0] + 1;
  MatrixFamily g = f.family;
  g.index[f.n] = bad.data();
  EXPECT_FALSE(follows_digits(g));
  g = f.family;
  g.count = f.count - 1;
  EXPECT_FALSE(follows_digits(g));
  EXPECT_TRUE(std::isinf(hull_lambda_max(g, U, 1)));
  f.values[2][1] = std::nan("");  // entry (0, 2) at J = 1
  EXPECT_TRUE(std::isinf(hull_lambda_max(f.family, U, 1)));
  EXPECT_TRUE(std::isinf(hull_lambda_max(f.family, Eigen::MatrixXd::Identity(3, 3), 1)));
}

TEST(EigenAscent, ClimbsToALocalMaximumAboveDenseSampling) {
  const Robot robot = load_robot(test::data_path("robots/panda.json"));
  const Model model = build_model<double>(robot, 0.0);
  DataTpl<double> data(model.n);
  std::mt19937 rng(14);
  std::uniform_real_distribution<double> U(-M_PI, M_PI);
  for (bool top : {true, false}) {
    double sampled = -1e300;
    std::vector<double> best(model.n, 0.0);
    for (int s = 0; s < 20000; ++s) {
      std::vector<double> q(model.n);
      for (double& x : q) x = U(rng);
      const double v = extreme_eigenvalue(model, data, q, top);
      if (v > sampled) {
        sampled = v;
        best = q;
      }
    }
    std::vector<double> q = best;
    const double v = climb_extreme_eigenvalue(model, data, q, top);
    EXPECT_GE(v, sampled) << top;
    EXPECT_EQ(v, extreme_eigenvalue(model, data, q, top));
    for (int j = 1; j < model.n; ++j) {
      EXPECT_LE(std::fabs(q[j]), M_PI) << j;
      // a local maximum: the central difference vanishes, the second difference is ≤ 0
      std::vector<double> a = q, b = q;
      const double h = 1e-4;
      a[j] += h;
      b[j] -= h;
      const double fa = extreme_eigenvalue(model, data, a, top), fb = extreme_eigenvalue(model, data, b, top);
      EXPECT_LE(std::fabs(fa - fb) / (2 * h), 1e-3) << j << " top " << top;
      EXPECT_LE(fa + fb - 2 * v, 1e-12) << j << " top " << top;
    }
    if (top) {
      EXPECT_GT(v, 3.875);  // λmax{M} of the Panda: 3.8755693 (an independent compass search)
    }
  }
  // the joint M does not depend on stays where it was
  std::vector<double> q(model.n, 0.3);
  climb_extreme_eigenvalue(model, data, q, true);
  EXPECT_EQ(q[0], 0.3);
}

// The eigenvalue search on a 7-joint arm stopped early: sound against sampling (and the climb),
// the attained value a true local maximum's.
TEST(HullEigen, SevenJointLargestEigenvalueIsSoundWhenStoppedEarly) {
  const Robot robot = load_robot(test::data_path("robots/panda.json"));
  BoundsOptions o;
  o.form = BoundForm::Paper;  // the paper's (8)-(9): what these tests assert
  o.tolerance = 1e-3;
  o.max_seconds = 8;
  const BoundConstant c = compute_bound(robot, "lambda_max_M", o);
  std::mt19937 rng(15);
  const double s = test::sampled_max(robot, "lambda_max_M", 20000, rng);
  EXPECT_GE(c.bound, s);
  EXPECT_GE(c.bound, c.attained);
  ASSERT_EQ(c.at_q.size(), 7u);
  const Model model = build_model<double>(robot, 0.0);
  DataTpl<double> data(model.n);
  EXPECT_NEAR(c.attained, extreme_eigenvalue(model, data, c.at_q, true), 1e-12 * c.attained);
  EXPECT_GT(c.attained, 3.8);  // the centres alone stayed at 3.81 after 40 s
}

}  // namespace
}  // namespace rcgain
