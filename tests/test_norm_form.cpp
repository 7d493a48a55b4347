// The norm form of the bound constants (bounds.hpp): the sum-of-squares search against closed
// forms and dense sampling, the constants of the paper arm against a closed form and against
// dense sampling of the automatic-differentiation derivatives (an algorithm the searches do not
// use), the trigonometric and interval-dynamics searches against each other, and the norm form
// never above the paper's on the bundled arms and on random robots.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "rcgain/bounds.hpp"
#include "rcgain/case.hpp"
#include "rcgain/derivatives.hpp"
#include "rcgain/error.hpp"
#include "rcgain/io.hpp"
#include "rcgain/bounds_json.hpp"
#include "rcgain/sum_of_squares.hpp"
#include "random_robots.hpp"
#include "test_util.hpp"

namespace rcgain {
namespace {

using test::random_robot;
using test::sampled_max;

/// A polynomial in the given joints (degree K per joint) with the given coefficients.
TrigPoly poly(std::vector<int> vars, int K, std::vector<double> c) {
  TrigPoly p;
  p.vars = std::move(vars);
  p.K = K;
  for (double x : c) p.c.emplace_back(x);
  return p;
}

TEST(SumOfSquares, ARotatingPairHasAConstantNorm) {
  // f1 = 3 cos q1, f2 = 3 sin q1 (basis 1, cos, sin): F ≡ 9 however the entries move, the case
  // where a sum of squared entry enclosures cannot close and the convex-hull bound must
  const std::vector<TrigPoly> fs{poly({1}, 1, {0, 3, 0}), poly({1}, 1, {0, 0, 3})};
  SumOfSquaresOptions so;
  so.free = {1};
  so.n_joints = 2;
  BranchAndBoundOptions bo;
  bo.tolerance = 1e-9;
  const BranchAndBoundSummary s = max_sum_of_squares(fs, {1.0, 1.0}, so, bo);
  EXPECT_TRUE(s.complete);
  EXPECT_GE(s.upper, 9.0);
  EXPECT_LE(s.upper, 9.0 * (1 + 1e-9));
  EXPECT_NEAR(s.attained, 9.0, 1e-12);
  EXPECT_LT(s.boxes, 20000);  // 9054 measured
}

TEST(SumOfSquares, WeightedFamilyAgainstAClosedForm) {
  // f1 = 1 + cos q1 cos q2 (weight 2), f2 = sin q2 (weight 1): F = 2(1 + c1 c2)² + s2², largest
  // at q1 = q2 = 0 where it is 8 (2·4 against 2(1 + c2)² + 1 − c2² ≤ 8 everywhere)
  TrigPoly f1 = poly({1, 2}, 1, std::vector<double>(9, 0.0));
  f1.c[0] = Interval(1.0);
  f1.c[1 + 3 * 1] = Interval(1.0);  // cos q1 · cos q2 (index m1 + 3 m2)
  const TrigPoly f2 = poly({2}, 1, {0, 0, 1});
  SumOfSquaresOptions so;
  so.free = {1, 2};
  so.n_joints = 3;
  BranchAndBoundOptions bo;
  bo.tolerance = 1e-8;
  const BranchAndBoundSummary s = max_sum_of_squares({f1, f2}, {2.0, 1.0}, so, bo);
  EXPECT_TRUE(s.complete);
  EXPECT_GE(s.upper, 8.0);
  EXPECT_LE(s.upper, 8.0 * (1 + 1e-8));
  EXPECT_NEAR(s.attained, 8.0, 1e-9);
}

TEST(SumOfSquares, RefusesWhatItCannotBound) {
  SumOfSquaresOptions so;
  so.free = {1};
  so.n_joints = 3;
  BranchAndBoundOptions bo;
  EXPECT_THROW(max_sum_of_squares({poly({2}, 1, {0, 1, 0})}, {1.0}, so, bo), std::invalid_argument);  // joint outside free
  EXPECT_THROW(max_sum_of_squares({poly({1}, 1, {0, 1, 0})}, {-1.0}, so, bo), std::invalid_argument);
  EXPECT_THROW(max_sum_of_squares({poly({1}, 1, {0, 1, 0})}, {}, so, bo), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// The paper arm (rods and a tip load; test_bounds.cpp has the notation): M11 = I1 + a c2² +
// b c2 c23 + c c23², M22 = const + d c3, M23 = const + (d/2) c3, d = b; the rest constant. Then
//   ∂M11/∂q2 = −(a sin 2q2 + b sin(2q2 + q3) + c sin(2q2 + 2q3)),
//   ∂M11/∂q3 = −(b/2)(sin(2q2 + q3) + sin q3) − c sin(2q2 + 2q3),
//   ∂M22/∂q3 = −d s3, ∂M23/∂q3 = ∂M32/∂q3 = −(d/2) s3,
// so ‖∂M‖_F² = (∂M11/∂q2)² + (∂M11/∂q3)² + (3/2) d² s3², a function of (q2, q3) maximised here on
// a dense grid refined by compass search.
constexpr double m2 = 17.4, m3 = 4.8, m = 0.5, l2 = 0.4318, l3 = 0.4331;
constexpr double a = m2 * l2 * l2 / 3 + (m3 + m) * l2 * l2, b = (m3 + 2 * m) * l2 * l3, c = m3 * l3 * l3 / 3 + m * l3 * l3;

double frobenius_dM_closed_form(double q2, double q3) {
  const double d2 = -(a * std::sin(2 * q2) + b * std::sin(2 * q2 + q3) + c * std::sin(2 * q2 + 2 * q3));
  const double d3 = -(b / 2) * (std::sin(2 * q2 + q3) + std::sin(q3)) - c * std::sin(2 * q2 + 2 * q3);
  const double s3 = std::sin(q3);
  return std::sqrt(d2 * d2 + d3 * d3 + 1.5 * b * b * s3 * s3);
}

/// max over (q2, q3) of f: a 361² grid, then compass search from its best point.
template <class F>
double max_over_two_joints(F f) {
  double best = -1, b2 = 0, b3 = 0;
  for (int i = 0; i < 361; ++i)
    for (int j = 0; j < 361; ++j) {
      const double q2 = -M_PI + 2 * M_PI * i / 360, q3 = -M_PI + 2 * M_PI * j / 360;
      const double v = f(q2, q3);
      if (v > best) best = v, b2 = q2, b3 = q3;
    }
  for (double step = 1e-2; step > 1e-12;) {
    bool improved = false;
    for (auto [x, y] : {std::pair{step, 0.0}, {-step, 0.0}, {0.0, step}, {0.0, -step}}) {
      const double v = f(b2 + x, b3 + y);
      if (v > best) best = v, b2 += x, b3 += y, improved = true;
    }
    if (!improved) step /= 2;
  }
  return best;
}

class PaperNormBounds : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    BoundsOptions o;
    o.form = BoundForm::Norm;
    o.tolerance = 1e-7;
    robot = new Robot(load_robot(test::data_path("robots/paper-3dof.json")));
    report = new BoundsReport(compute_bounds(*robot, o));
    o.form = BoundForm::Paper;
    paper = new BoundsReport(compute_bounds(*robot, o));
  }
  static void TearDownTestSuite() {
    delete report;
    delete paper;
    delete robot;
  }
  /// The AD derivatives' Frobenius norm at (0, q2, q3), the paper arm's only joints that matter.
  static double sampled(const std::string& name) {
    const Model model = build_model<double>(*robot, robot->payload.present ? robot->payload.mass_max : 0.0);
    DynamicsDerivatives<double> der(model);
    return max_over_two_joints([&](double q2, double q3) { return test::sample(name, model, der, {0.0, q2, q3}, BoundForm::Norm); });
  }
  static Robot* robot;
  static BoundsReport* report;
  static BoundsReport* paper;
};
Robot* PaperNormBounds::robot = nullptr;
BoundsReport* PaperNormBounds::report = nullptr;
BoundsReport* PaperNormBounds::paper = nullptr;

TEST_F(PaperNormBounds, KmAgainstTheClosedForm) {
  const double exact = max_over_two_joints(frobenius_dM_closed_form);
  const BoundConstant& k = report->get("kM");
  EXPECT_EQ(k.form, BoundForm::Norm);
  EXPECT_TRUE(k.complete);
  EXPECT_GE(k.bound, exact) << "the certified bound is below the true maximum";
  EXPECT_LE(k.bound, exact * (1 + 2e-7));
  EXPECT_NEAR(k.attained, exact, 1e-9 * exact);
}

TEST_F(PaperNormBounds, EveryConstantAgainstDenseSamplingOfTheDerivatives) {
  for (const char* name : {"kg", "kM", "kc1", "kc2"}) {
    const double s = sampled(name);
    const BoundConstant& k = report->get(name);
    EXPECT_TRUE(k.complete) << name;
    EXPECT_GE(k.bound, s) << name << ": the certified bound is below a sampled value";
    EXPECT_LE(k.bound, s * (1 + 2e-7)) << name << ": the bound is looser than its tolerance";
    EXPECT_LE(k.attained, s * (1 + 1e-9)) << name;
  }
}

TEST_F(PaperNormBounds, NeverAboveThePapersFormAndFarBelowIt) {
  // measured: kg 74.05 against 214.66, kM 3.680 against 31.93, kc1 3.187 against 15.97, kc2 6.847
  // against 95.80
  for (const char* name : {"kg", "kM", "kc1", "kc2"}) {
    EXPECT_LE(report->get(name).bound, paper->get(name).bound) << name;
    EXPECT_EQ(paper->get(name).form, BoundForm::Paper);
  }
  EXPECT_LT(report->get("kg").bound, 0.35 * paper->get("kg").bound);
  EXPECT_LT(report->get("kc2").bound, 0.08 * paper->get("kc2").bound);
  // λM{M} is the same quantity in both forms
  EXPECT_EQ(report->get("lambda_max_M").bound, paper->get("lambda_max_M").bound);
}

TEST_F(PaperNormBounds, TrigonometricAndIntervalDynamicsSearchesAgree) {
  BoundsOptions o;
  o.form = BoundForm::Norm;
  o.method = BoundMethod::IntervalDynamics;
  o.tolerance = 1e-3;
  for (const char* name : {"kg", "kM", "kc1", "kc2"}) {
    const BoundConstant k = compute_bound(*robot, name, o);
    const BoundConstant& t = report->get(name);
    EXPECT_GE(k.bound, t.attained) << name;
    EXPECT_GE(t.bound, k.attained) << name;
    EXPECT_LE(k.bound, t.bound * (1 + 2e-3)) << name;
  }
}

// ---------------------------------------------------------------------------------------------
// Random robots and the bundled arms.

struct RandomNormCase {
  int n;
  unsigned seed;
  double tol, max_seconds;
  int samples;
};

void PrintTo(const RandomNormCase& rc, std::ostream* os) { *os << "n=" << rc.n << " seed=" << rc.seed; }

class RandomRobotNormBounds : public ::testing::TestWithParam<RandomNormCase> {};

TEST_P(RandomRobotNormBounds, NeverBelowSampledNormsNorAboveThePapersForm) {
  const RandomNormCase& rc = GetParam();
  std::mt19937 rng(rc.seed);
  const Robot robot = random_robot(rng, rc.n);
  BoundsOptions o;
  o.tolerance = rc.tol;
  o.max_seconds = rc.max_seconds;
  for (const char* name : {"kg", "kM", "kc1", "kc2"}) {
    o.form = BoundForm::Norm;
    const BoundConstant k = compute_bound(robot, name, o);
    o.form = BoundForm::Paper;
    const BoundConstant p = compute_bound(robot, name, o);
    const double s = sampled_max(robot, name, rc.samples, rng, 10, BoundForm::Norm);
    EXPECT_GE(k.bound, s) << name << " n=" << rc.n;
    EXPECT_GE(k.bound, k.attained) << name;
    // the norm is at most the paper's n^k times the largest entry, so two complete searches keep
    // that order; a search the time limit stopped is sound but may be looser than the other's
    // (the sanitizers' n = 6: kg 1838 against 1424, both stopped at 3 s)
    if (k.complete && p.complete) {
      EXPECT_LE(k.bound, p.bound) << name << " n=" << rc.n << ": the norm form above the paper's";
    }
    if (rc.n <= 4) {
      EXPECT_TRUE(k.complete) << name;
      EXPECT_LE(k.gap, rc.tol) << name;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Seeds, RandomRobotNormBounds,
                         ::testing::Values(RandomNormCase{2, 11, 1e-6, 60, 20000}, RandomNormCase{3, 12, 1e-5, 60, 20000},
                                           RandomNormCase{4, 13, 1e-3, 60, 20000}, RandomNormCase{6, 14, 1e-3, 3, 3000}),
                         [](const auto& pinfo) {
                           return "n" + std::to_string(pinfo.param.n) + "_seed" + std::to_string(pinfo.param.seed);
                         });

TEST(NormForm, BundledBoundsFilesHoldBothFormsAndTheNormFormIsSmaller) {
  for (const char* r : {"puma560", "ur5", "panda"}) {
    const std::string robot_file = std::string(r) == "ur5" ? "robots/ur5.urdf" : "robots/" + std::string(r) + ".json";
    const std::string sha = sha256_hex(read_file(test::data_path(robot_file)));
    const BoundsReport norm = load_bounds_file(test::data_path("bounds/" + std::string(r) + ".joint.json"), sha);
    EXPECT_TRUE(norm.coordinates.identity()) << r;
    const BoundsReport paper = load_bounds_file(test::data_path("bounds/" + std::string(r) + ".paper.json"), sha);
    EXPECT_EQ(norm.form, BoundForm::Norm) << r;
    EXPECT_EQ(paper.form, BoundForm::Paper) << r;
    for (const char* name : {"kg", "kM", "kc1", "kc2"}) {
      EXPECT_LE(norm.get(name).bound, paper.get(name).bound) << r << " " << name;
      EXPECT_LE(norm.get(name).attained, norm.get(name).bound) << r << " " << name;
    }
    // the 6- and 7-joint arms' kc2 falls by two orders of magnitude (ur5: 7.75 against 774.6)
    EXPECT_LT(norm.get("kc2").bound, 0.05 * paper.get("kc2").bound) << r;
  }
}

TEST(NormForm, ACaseRefusesABoundsFileOfTheOtherForm) {
  const std::string dir = test::data_path("cases");
  const std::string text = read_file(test::data_path("cases/ur5.json"));
  nlohmann::json doc = nlohmann::json::parse(text);
  doc.erase("coordinates");  // joint coordinates, the bounds files' of both forms
  doc["bounds"] = "../bounds/ur5.paper.json";
  try {
    case_from_json(doc, "ur5-case.json", dir);
    FAIL() << "a norm-form case took paper-form bounds";
  } catch (const InputError& e) {
    EXPECT_EQ(e.pointer(), "/bounds");
    EXPECT_NE(std::string(e.what()).find("paper form"), std::string::npos) << e.what();
  }
  doc["bounds_form"] = "paper";
  const Case k = case_from_json(doc, "ur5-case.json", dir);
  EXPECT_EQ(k.bounds_form, BoundForm::Paper);
  EXPECT_EQ(k.bounds->form, BoundForm::Paper);
  doc["bounds_form"] = "frobenius";
  EXPECT_THROW(case_from_json(doc, "ur5-case.json", dir), InputError);
}

TEST(NormForm, NamesRoundTrip) {
  EXPECT_EQ(bound_form_from_string(to_string(BoundForm::Norm)), BoundForm::Norm);
  EXPECT_EQ(bound_form_from_string(to_string(BoundForm::Paper)), BoundForm::Paper);
  EXPECT_THROW(bound_form_from_string("spectral"), std::invalid_argument);
  EXPECT_NE(constant_definition("kc2", BoundForm::Paper).find("n^3"), std::string::npos);
  EXPECT_NE(constant_definition("kc2", BoundForm::Norm).find("Frobenius"), std::string::npos);
}

}  // namespace
}  // namespace rcgain
