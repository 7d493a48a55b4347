// Certified bound constants: the paper arm against closed forms, random robots against dense
// sampling refined by local search (the certified bound must never be below), and the identity
// ∂M_ij/∂q_k = c_kij + c_kji (so kM ≤ 2·kc1).
//
// Closed forms for the paper arm (rods and a tip load; notation of test_paper_closed_form.cpp):
//   M11 = I1 + a c2² + b c2 c23 + c c23²,  a = m2 l2²/3 + (m3 + m) l2², b = (m3 + 2m) l2 l3,
//   c = m3 l3²/3 + m l3²;  M22 = const + d c3, M23 = const + (d/2) c3, d = (m3 + 2m) l2 l3.
// * kg: ∂g2/∂q2 = −g0(A s2 + B s23) reaches g0(A + B) at q2 = π/2, q3 = 0 and every other
//   entry is at most g0 B, so kg = 3 g0 (A + B).
// * kM: ∂M11/∂q2 = −(a sin 2q2 + b sin(2q2 + q3) + c sin(2q2 + 2q3)), whose modulus is at most
//   a + b + c, reached at q3 = 0, q2 = π/4; ∂M11/∂q3 ≤ b + c, ∂M22/∂q3 ≤ d < a + b + c, so
//   kM = 9(a + b + c).
// * kc1: c_121 = ½ ∂M11/∂q2 gives (a + b + c)/2; the planar symbols are at most d/2 and those
//   with ∂M11/∂q3 at most (b + c)/2: kc1 = 9(a + b + c)/2.
// * kc2: ∂c_121/∂q2 = ½ ∂²M11/∂q2² = −(a cos 2q2 + b cos(2q2 + q3) + c cos(2q2 + 2q3)), at most
//   a + b + c; mixed and planar second derivatives are smaller (b + 2c, d/2): kc2 = 27(a + b + c).
// * λM{M}: M is block diagonal, M11 ≤ I1 + a + b + c (q2 = q3 = 0) and the planar block is
//   largest at c3 = 1: λM{M} = max(I1 + a + b + c, λmax(P(q3 = 0))).
#include <cmath>
#include <random>

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include "rcgain/bounds.hpp"
#include "rcgain/derivatives.hpp"
#include "rcgain/error.hpp"
#include "random_robots.hpp"
#include "test_util.hpp"

namespace rcgain {
namespace {

constexpr double I1 = 0.35, m2 = 17.4, m3 = 4.8, m = 0.5, l2 = 0.4318, l3 = 0.4331, g0 = 9.8;
constexpr double A = m2 * l2 / 2 + (m3 + m) * l2, B = m3 * l3 / 2 + m * l3;
constexpr double a = m2 * l2 * l2 / 3 + (m3 + m) * l2 * l2, b = (m3 + 2 * m) * l2 * l3, c = m3 * l3 * l3 / 3 + m * l3 * l3;

double planar_lambda_max_at_zero() {
  double P22 = m2 * l2 * l2 / 3 + m3 * (l2 * l2 + l3 * l3 / 3 + l2 * l3) + m * std::pow(l2 + l3, 2);
  double P23 = m3 * (l3 * l3 / 3 + l2 * l3 / 2) + m * (l3 * l3 + l2 * l3);
  double P33 = m3 * l3 * l3 / 3 + m * l3 * l3;
  double tr = P22 + P33, det = P22 * P33 - P23 * P23;
  return 0.5 * (tr + std::sqrt(tr * tr - 4 * det));
}

class PaperBounds : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    BoundsOptions o;
    o.form = BoundForm::Paper;  // the paper's (8)-(9): what these tests assert
    o.tolerance = 1e-6;
    o.lambda_min_tolerance = 1e-6;
    report = new BoundsReport(compute_bounds(load_robot(test::data_path("robots/paper-3dof.json")), o));
  }
  static void TearDownTestSuite() { delete report; }
  static void expect_closed_form(const std::string& name, double exact) {
    const BoundConstant& k = report->get(name);
    EXPECT_TRUE(k.complete) << name;
    EXPECT_GE(k.bound, exact) << name << ": the certified bound is below the true maximum";
    EXPECT_LE(k.bound, exact * (1 + 1e-6)) << name;
    EXPECT_LE(k.attained, exact * (1 + 1e-12)) << name << ": attained more than the maximum";
    EXPECT_GE(k.attained, exact * (1 - 1e-6)) << name;
    EXPECT_LE(k.gap, 1e-6) << name;
  }
  static BoundsReport* report;
};
BoundsReport* PaperBounds::report = nullptr;

TEST_F(PaperBounds, GravityConstant) {
  expect_closed_form("kg", 3 * g0 * (A + B));
  EXPECT_NEAR(report->get("kg").bound, 214.655, 5e-4);  // docs/method.md: the paper's 214.65
}
TEST_F(PaperBounds, InertiaDerivativeConstant) { expect_closed_form("kM", 9 * (a + b + c)); }
TEST_F(PaperBounds, ChristoffelConstant) { expect_closed_form("kc1", 4.5 * (a + b + c)); }
TEST_F(PaperBounds, ChristoffelDerivativeConstant) { expect_closed_form("kc2", 27 * (a + b + c)); }
TEST_F(PaperBounds, LargestEigenvalue) { expect_closed_form("lambda_max_M", std::max(I1 + a + b + c, planar_lambda_max_at_zero())); }

TEST_F(PaperBounds, PaperReportsFourTimesTheTrueChristoffelMaxima) {
  // docs/method.md: the reported kc1 = 63.86 and kc2 = 383.20 are four times the true maxima.
  EXPECT_NEAR(63.86 / report->get("kc1").bound, 4.0, 1e-3);
  EXPECT_NEAR(383.20 / report->get("kc2").bound, 4.0, 1e-3);
}

TEST_F(PaperBounds, SmallestEigenvalueAgainstDenseSampling) {
  // λm{M} = min over q3 of λmin of the planar block (M11 ≥ I1 is larger): dense sampling of q3
  // gives an upper estimate of the minimum, the certified value must be below it and close.
  Robot robot = load_robot(test::data_path("robots/paper-3dof.json"));
  Model model = build_model(robot);
  Data data(3);
  double best = 1e300;
  for (int k = 0; k <= 200000; ++k) {
    double q[3] = {0, 0.3, -M_PI + 2 * M_PI * k / 200000.0};
    const auto& M = mass_matrix(model, data, q);
    Eigen::Matrix3d Mm = Eigen::Map<const Eigen::Matrix3d>(M.data());
    best = std::min(best, Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(Mm).eigenvalues()(0));
  }
  const BoundConstant& k = report->get("lambda_min_M");
  EXPECT_TRUE(k.is_lower);
  EXPECT_LE(k.bound, best);
  EXPECT_GE(k.bound, best * (1 - 2e-6));
  EXPECT_GT(k.bound, 0.0);
}

TEST_F(PaperBounds, KmAtMostTwiceKc1) {
  EXPECT_LE(report->get("kM").attained, 2 * report->get("kc1").bound * (1 + 1e-12));
}

// ---------------------------------------------------------------------------------------------
// Random robots.

using test::random_robot;
using test::sampled_max;

struct RandomCase {
  int n;
  unsigned seed;
  double tol, max_seconds;
  int samples;
};

void PrintTo(const RandomCase& rc, std::ostream* os) { *os << "n=" << rc.n << " seed=" << rc.seed; }

class RandomRobotBounds : public ::testing::TestWithParam<RandomCase> {};

TEST_P(RandomRobotBounds, CertifiedBoundIsNeverBelowSampledMaxima) {
  const RandomCase& rc = GetParam();
  std::mt19937 rng(rc.seed);
  Robot robot = random_robot(rng, rc.n);
  BoundsOptions o;
  o.form = BoundForm::Paper;  // the paper's (8)-(9): what these tests assert
  o.tolerance = rc.tol;
  o.lambda_min_tolerance = rc.tol;  // the λm{M} search itself is under test
  o.max_seconds = rc.max_seconds;
  // Each constant on its own: with a time limit a 6-joint λm{M} may stay ≤ 0 (sound but weak),
  // which compute_bounds rejects.
  BoundsReport r;
  for (const char* name : {"kg", "kM", "kc1", "kc2", "lambda_max_M", "lambda_min_M"})
    r.constants.push_back(compute_bound(robot, name, o));
  for (const auto& k : r.constants) {
    double s = sampled_max(robot, k.name, rc.samples, rng);
    if (k.is_lower) {
      EXPECT_LE(k.bound, -s) << k.name << " n=" << rc.n;
      EXPECT_LE(k.bound, k.attained) << k.name;
    } else {
      EXPECT_GE(k.bound, s) << k.name << " n=" << rc.n << " attained " << k.attained;
      EXPECT_GE(k.bound, k.attained) << k.name;
    }
    if (rc.n <= 3) {
      EXPECT_TRUE(k.complete) << k.name;
      EXPECT_LE(k.gap, rc.tol) << k.name;
    }
  }
  EXPECT_LE(r.get("kM").attained, 2 * r.get("kc1").bound * (1 + 1e-12));
}

// n ≤ 3 to tolerance; larger n with a time limit (the bound stays sound when stopped early); a
// 7-joint robot at 1e-2 with 20 s per constant (in Release each completes within it).
// 30,000 samples (and the compass search from the 10 best) at n = 5, 6: the sampling of the
// Christoffel derivatives is what these two cost (80 s of the Release suite at 100,000, 300 s
// under the sanitizers), and their bounds, stopped at 2 s, sit 5 % to 100 % above any maximum.
INSTANTIATE_TEST_SUITE_P(Seeds, RandomRobotBounds,
                         ::testing::Values(RandomCase{2, 1, 1e-6, 60, 100000}, RandomCase{2, 2, 1e-6, 60, 100000},
                                           RandomCase{3, 3, 1e-5, 60, 100000}, RandomCase{3, 4, 1e-5, 60, 100000},
                                           RandomCase{4, 5, 1e-3, 2, 100000}, RandomCase{5, 6, 1e-3, 2, 30000},
                                           RandomCase{6, 7, 1e-3, 2, 30000}, RandomCase{7, 2, 1e-2, 20, 10000}),
                         [](const auto& pinfo) {
                           return "n" + std::to_string(pinfo.param.n) + "_seed" + std::to_string(pinfo.param.seed);
                         });

TEST(Bounds, PayloadRangeCoversEveryMass) {
  Robot robot = load_robot(test::data_path("robots/paper-3dof.json"));
  robot.payload.mass_min = 0.0;
  robot.payload.mass_max = 2.0;
  BoundsOptions o;
  o.form = BoundForm::Paper;  // the paper's (8)-(9): what these tests assert
  o.tolerance = 1e-5;
  BoundsReport range = compute_bounds(robot, o);
  for (double mass : {0.0, 0.7, 2.0}) {
    Robot fixed = robot;
    fixed.payload.mass_min = fixed.payload.mass_max = mass;
    for (const char* name : {"kg", "kM", "kc2", "lambda_max_M", "lambda_min_M"}) {
      BoundConstant k = compute_bound(fixed, name, o);
      if (k.is_lower) EXPECT_LE(range.get(name).bound, k.attained) << name << " mass " << mass;
      else EXPECT_GE(range.get(name).bound, k.attained) << name << " mass " << mass;
    }
  }
  // kg grows with the load: g0(A + B) with A, B affine in the mass; the range's worst is 2 kg
  double A2 = m2 * l2 / 2 + (m3 + 2.0) * l2, B2 = m3 * l3 / 2 + 2.0 * l3;
  EXPECT_GE(range.get("kg").bound, 3 * g0 * (A2 + B2));
  EXPECT_LE(range.get("kg").bound, 3 * g0 * (A2 + B2) * (1 + 1e-5));
}

TEST(Bounds, TimeLimitKeepsTheBoundSound) {
  // the interval-dynamics search on the paper arm, the trigonometric one on puma560 (the paper
  // arm's finishes within any such limit)
  Robot paper = load_robot(test::data_path("robots/paper-3dof.json"));
  BoundsOptions o;
  o.form = BoundForm::Paper;  // the paper's (8)-(9): what these tests assert
  o.tolerance = 1e-12;
  o.max_seconds = 0.05;
  o.method = BoundMethod::IntervalDynamics;
  BoundConstant k = compute_bound(paper, "kc2", o);
  EXPECT_FALSE(k.complete);
  EXPECT_GE(k.bound, 27 * (a + b + c));
  Robot puma = load_robot(test::data_path("robots/puma560.json"));
  o.method = BoundMethod::Trigonometric;
  o.max_seconds = 0.3;
  o.tolerance = 1e-9;
  for (const char* name : {"kc2", "lambda_max_M"}) {
    BoundConstant p = compute_bound(puma, name, o);
    EXPECT_FALSE(p.complete) << name;
    std::mt19937 rng(3);
    EXPECT_GE(p.bound, sampled_max(puma, name, 300, rng)) << name;
  }
}

/// The two searches are independent algorithms on the same quantity: each certified bound must be
/// at least the other's attained value, and both within the tolerance of each other.
class MethodAgreement : public ::testing::TestWithParam<int> {};

TEST_P(MethodAgreement, TrigonometricAndIntervalDynamicsSearchesAgree) {
  std::mt19937 rng(100 + GetParam());
  Robot robot = GetParam() == 0 ? load_robot(test::data_path("robots/paper-3dof.json")) : random_robot(rng, GetParam());
  BoundsOptions o;
  o.form = BoundForm::Paper;  // the paper's (8)-(9): what these tests assert
  o.tolerance = 1e-5;
  o.lambda_min_tolerance = 1e-5;  // both λm{M} searches, not just positivity
  for (const char* name : {"kg", "kM", "kc1", "kc2", "lambda_max_M", "lambda_min_M"}) {
    o.method = BoundMethod::Trigonometric;
    BoundConstant t = compute_bound(robot, name, o);
    o.method = BoundMethod::IntervalDynamics;
    BoundConstant d = compute_bound(robot, name, o);
    ASSERT_TRUE(t.complete && d.complete) << name;
    if (t.is_lower) {
      EXPECT_LE(t.bound, d.attained * (1 + 1e-12)) << name;
      EXPECT_LE(d.bound, t.attained * (1 + 1e-12)) << name;
    } else {
      EXPECT_GE(t.bound, d.attained * (1 - 1e-12)) << name;
      EXPECT_GE(d.bound, t.attained * (1 - 1e-12)) << name;
    }
    EXPECT_NEAR(t.bound, d.bound, 2.5e-5 * std::fabs(d.bound)) << name;
  }
}

INSTANTIATE_TEST_SUITE_P(Robots, MethodAgreement, ::testing::Values(0, 2, 3),
                         [](const auto& pinfo) { return pinfo.param == 0 ? std::string("paper") : "random_n" + std::to_string(pinfo.param); });


// λm{M} enters none of (38)–(40) nor γ: by default only M(q) ≻ 0 is proven, by the pivot bound
// (bounds.hpp), with no search. The pivots are each link's own moment of inertia about its joint
// axis plus its reflected motor inertia: for the paper arm link 1's 0.35 about the vertical axis,
// and the rods' m l²/3 (+ the load m l² on link 3) about their joints.
TEST(MassMatrixPositivity, PivotBoundProvesPositivityWithoutASearch) {
  Robot paper = load_robot(test::data_path("robots/paper-3dof.json"));
  const PositivityProof p = mass_matrix_pivots(paper);
  EXPECT_TRUE(p.proved);
  const double rod3 = 4.8 * 0.4331 * 0.4331 / 3 + 0.5 * 0.4331 * 0.4331;
  EXPECT_NEAR(p.min_pivot, std::min({0.35, 17.4 * 0.4318 * 0.4318 / 3, rod3}), 1e-12);
  BoundsOptions o;
  o.form = BoundForm::Paper;  // the paper's (8)-(9): what these tests assert
  o.tolerance = 1e-6;
  const BoundsReport r = compute_bounds(paper, o);
  const BoundConstant& lm = r.get("lambda_min_M");
  EXPECT_EQ(lm.target, "positivity");
  EXPECT_TRUE(lm.complete);
  EXPECT_EQ(lm.boxes, 0);
  EXPECT_EQ(lm.bound, 0.0);  // no motors: M ⪰ diag(Jm G²) = 0 is all that is claimed
  EXPECT_GT(lm.attained, 0.0);
  EXPECT_TRUE(r.mass_matrix_positive());
  // the pivot bound is a lower bound of every pivot: the LDLᵀ pivots of M (tip first) at random q
  // are never below it
  Model model = build_model(paper);
  Data data(3);
  std::mt19937 rng(3);
  for (int t = 0; t < 200; ++t) {
    std::vector<double> q = test::random_vector(rng, 3, -M_PI, M_PI);
    const auto& M = mass_matrix(model, data, q.data());
    const Eigen::Matrix3d Mq = Eigen::Map<const Eigen::Matrix3d>(M.data());
    // reverse order: pivot of joint i = Schur complement after eliminating joints > i
    Eigen::Matrix3d R = Mq.reverse();  // joints in tip-to-base order
    for (int k = 0; k < 3; ++k) {     // LDLᵀ without pivoting: R(k, k) is pivot k after elimination
      EXPECT_GE(R(k, k), p.min_pivot * (1 - 1e-12)) << "joint " << 2 - k;
      for (int i = k + 1; i < 3; ++i)
        for (int j = k + 1; j < 3; ++j) R(i, j) -= R(i, k) * R(k, j) / R(k, k);
    }
  }
  // a joint whose link has no inertia about its axis (a point mass on the axis) and no motor: the
  // proof fails, and the search then decides
  Robot bad = paper;
  bad.joints[0].link.inertia = Inertia{};
  EXPECT_FALSE(mass_matrix_pivots(bad).proved);
  EXPECT_THROW(compute_bounds(bad, o), InputError);
}

}  // namespace
}  // namespace rcgain
