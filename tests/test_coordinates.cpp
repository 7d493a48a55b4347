// Coordinates x = S⁻¹q (coordinates.hpp): the scaled model's certified constants against dense
// sampling of the automatic-differentiation derivatives weighted independently, the second
// search algorithm and a closed form (a uniform S = c·I scales each constant by c^rank); S = I
// given explicitly against the unscaled certificate, bit for bit; the joint-space law against the
// law run in x; a bounds file of another S refused.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "rcgain/bounds.hpp"
#include "rcgain/bounds_json.hpp"
#include "rcgain/case.hpp"
#include "rcgain/certificate.hpp"
#include "rcgain/controller.hpp"
#include "rcgain/coordinates.hpp"
#include "rcgain/error.hpp"
#include "rcgain/io.hpp"
#include "rcgain/pareto.hpp"
#include "rcgain/simulate.hpp"
#include "rcgain/tune.hpp"
#include "random_robots.hpp"
#include "test_util.hpp"

namespace rcgain {
namespace {

using test::data_path;
using test::random_robot;
using test::sampled_max;

const char* const kNames[] = {"kg", "kM", "kc1", "kc2", "lambda_max_M"};

BoundsReport bounds_of(const Robot& r, const Coordinates& c, BoundForm form, double tol = 1e-3,
                       BoundMethod method = BoundMethod::Trigonometric) {
  BoundsOptions o;
  o.tolerance = tol;
  o.threads = 1;  // the same boxes in the same order: results comparable bit for bit
  o.form = form;
  o.coordinates = c;
  o.method = method;
  return compute_bounds(r, o);
}

std::vector<double> log_uniform_scale(std::mt19937& rng, int n, double lo, double hi) {
  std::uniform_real_distribution<double> u(std::log(lo), std::log(hi));
  std::vector<double> s(n);
  for (double& v : s) v = std::exp(u(rng));
  return s;
}

TEST(Coordinates, ExplicitIdentityIsTheUnscaledCertificateBitForBit) {
  const Robot paper = load_robot(data_path("robots/paper-3dof.json"));
  std::mt19937 rng(11);
  const Robot random4 = random_robot(rng, 4);
  for (const Robot* r : {&paper, &random4})
    for (BoundForm form : {BoundForm::Norm, BoundForm::Paper}) {
      const BoundsReport plain = bounds_of(*r, joint_coordinates(), form);
      const BoundsReport ones = bounds_of(*r, explicit_coordinates(std::vector<double>(r->dof(), 1.0)), form);
      for (const char* name : {"kg", "kM", "kc1", "kc2", "lambda_max_M", "lambda_min_M"}) {
        SCOPED_TRACE(std::string(r->name) + " " + to_string(form) + " " + name);
        EXPECT_EQ(plain.get(name).bound, ones.get(name).bound);
        EXPECT_EQ(plain.get(name).attained, ones.get(name).attained);
        EXPECT_EQ(plain.get(name).boxes, ones.get(name).boxes);
      }
    }
  // the whole certificate of the paper case: its coordinates given as S = I explicitly
  nlohmann::json doc = parse_json(read_file(data_path("cases/paper.json")), "paper.json");
  doc.erase("bounds");
  const Case plain = case_from_json(doc, "paper.json", data_path("cases"));
  doc["coordinates"] = {{"scale", {1.0, 1.0, 1.0}}};
  const Case ones = case_from_json(doc, "paper.json", data_path("cases"));
  EXPECT_FALSE(ones.coordinates.scale.empty());
  CertifyOptions co = case_certify_options(plain);
  co.bounds.tolerance = 1e-4;
  co.bounds.threads = 1;
  const Certificate a = certify(plain, co), b = certify(ones, co);
  ASSERT_TRUE(a.gamma && b.gamma);
  EXPECT_EQ(*a.gamma, *b.gamma);
  EXPECT_EQ(a.value("c1"), b.value("c1"));
  EXPECT_EQ(a.value("c2"), b.value("c2"));
  EXPECT_EQ(a.gains.kp, b.gains.kp);
  EXPECT_EQ(a.gains.kd, b.gains.kd);
}

TEST(Coordinates, ScaledConstantsBoundTheSampledScaledModel) {
  // very uneven S (1e-3..1e3), both forms, against the AD derivatives weighted entry by entry
  std::mt19937 rng(5);
  for (int trial = 0; trial < 4; ++trial) {
    const int n = 3 + trial % 2;
    const Robot r = random_robot(rng, n);
    const Coordinates c = explicit_coordinates(log_uniform_scale(rng, n, 1e-3, 1e3));
    for (BoundForm form : {BoundForm::Norm, BoundForm::Paper}) {
      const BoundsReport b = bounds_of(r, c, form);
      for (const char* name : kNames) {
        SCOPED_TRACE(c.describe() + " " + to_string(form) + " " + name);
        const BoundConstant& k = b.get(name);
        const double sampled = sampled_max(r, name, 400, rng, 8, form, &c);
        EXPECT_LE(sampled, k.bound * (1 + 1e-12));
        EXPECT_LE(k.attained, k.bound);
        // tight: the search's gap is its tolerance, and sampling with a climb finds the maximum
        if (k.complete) {
          EXPECT_GE(sampled, k.bound * (1 - 2e-2));
        }
      }
    }
  }
}

TEST(Coordinates, TheSecondAlgorithmAgrees) {
  std::mt19937 rng(8);
  const Robot r = random_robot(rng, 3);
  const Coordinates c = explicit_coordinates(log_uniform_scale(rng, 3, 1e-2, 1e2));
  const BoundsReport trig = bounds_of(r, c, BoundForm::Norm, 1e-3);
  const BoundsReport dyn = bounds_of(r, c, BoundForm::Norm, 1e-2, BoundMethod::IntervalDynamics);
  for (const char* name : kNames) {
    SCOPED_TRACE(name);
    // each bound is at least the other's attained value, and both are within their tolerances
    EXPECT_GE(trig.get(name).bound, dyn.get(name).attained * (1 - 1e-12));
    EXPECT_GE(dyn.get(name).bound, trig.get(name).attained * (1 - 1e-12));
    EXPECT_NEAR(trig.get(name).bound, dyn.get(name).bound, 2e-2 * trig.get(name).bound);
  }
}

TEST(Coordinates, AUniformScaleMultipliesEachConstantByItsPower) {
  // S = 2·I: every entry of a rank-k tensor doubles k times, exactly in floating point
  std::mt19937 rng(3);
  const Robot r = random_robot(rng, 3);
  const BoundsReport one = bounds_of(r, joint_coordinates(), BoundForm::Norm);
  const BoundsReport two = bounds_of(r, explicit_coordinates({2.0, 2.0, 2.0}), BoundForm::Norm);
  const std::pair<const char*, double> powers[] = {{"kg", 4}, {"kM", 8}, {"kc1", 8}, {"kc2", 16}, {"lambda_max_M", 4}};
  for (const auto& [name, p] : powers) {
    SCOPED_TRACE(name);
    EXPECT_NEAR(two.get(name).bound, p * one.get(name).bound, 1e-12 * p * one.get(name).bound);
    EXPECT_NEAR(two.get(name).attained, p * one.get(name).attained, 1e-12 * p * one.get(name).attained);
  }
}

TEST(Coordinates, TheJointSpaceLawIsTheLawInXMappedBack) {
  // a controller in x (S = I, x-gains, x_d = S⁻¹q_d, fed x = S⁻¹q) against the joint-space one
  // (joint_space_gains, fed q): u = S⁻¹u_x at every sample, the bank included
  const Case c = load_case(data_path("cases/paper.json"));
  const Coordinates S = explicit_coordinates({0.5, 2.0, 8.0});
  Gains gx = c.gains;
  gx.Kp = {900, 1300, 700};
  gx.Kd = {300, 200, 500};
  gx.KI = {40, 60, 80};
  for (auto& q : gx.Q) q = {5, 9, 13};
  const Gains gq = joint_space_gains(gx, S);
  EXPECT_EQ(gq.lambda_min_Kp_x(), 700);  // λm{S Kp S}: the x gains back (powers of two)
  ControllerOptions o;
  o.sample_time = 1e-3;
  RepetitiveController in_x(gx, scaled_reference(c.reference, S), o), in_q(gq, c.reference, o);
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  for (int k = 0; k < 200; ++k) {
    std::vector<double> q(3), qd(3), x(3), xd(3), qr(3), vr(3);
    c.reference.eval(k * 1e-3, qr.data(), vr.data(), static_cast<double*>(nullptr));
    for (int i = 0; i < 3; ++i) {
      q[i] = qr[i] + u(rng);
      qd[i] = vr[i] + u(rng);
      x[i] = q[i] / S.s(i);
      xd[i] = qd[i] / S.s(i);
    }
    const double* ux = in_x.update(x.data(), xd.data());
    const double* uq = in_q.update(q.data(), qd.data());
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(uq[i], ux[i] / S.s(i), 1e-9 * (1 + std::fabs(uq[i]))) << "sample " << k;
  }
}

TEST(Coordinates, ScaledReferenceAndRateInertiaAgainstSampling) {
  const Case c = load_case(data_path("cases/ur5.json"));
  const Model m = build_model(c.robot);
  const Coordinates S = inertia_coordinates(m, c.reference);
  // S_ii = M_ii(q_d(0))^(-1/2): S M S has unit diagonal at the reference's start
  std::vector<double> q0(6);
  c.reference.eval(0.0, q0.data(), static_cast<double*>(nullptr), static_cast<double*>(nullptr));
  Data d(6);
  const std::vector<double>& M0 = mass_matrix(m, d, q0.data());
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(S.s(i) * S.s(i) * M0[i * 6 + i], 1.0, 1e-14);
  // ‖S⁻¹q̇_d‖ sampled densely, against the certified sup norm of the scaled reference
  const Reference x = scaled_reference(c.reference, S);
  const SupNorm v = reference_sup_norm(x, 1);
  double sampled = 0;
  for (int k = 0; k < 20000; ++k) {
    std::vector<double> qd(6);
    c.reference.eval(c.reference.period() * k / 20000, static_cast<double*>(nullptr), qd.data(), static_cast<double*>(nullptr));
    double s2 = 0;
    for (int i = 0; i < 6; ++i) s2 += (qd[i] / S.s(i)) * (qd[i] / S.s(i));
    sampled = std::max(sampled, std::sqrt(s2));
  }
  EXPECT_LE(sampled, v.upper);
  EXPECT_GE(sampled, v.upper * (1 - 1e-6));
  // the rate's inertia: the UR5 wrist's 3.4e-4 kg m^2 becomes about 0.27 in x
  const double mu = min_inertia_along(m, c.reference), mu_x = min_inertia_along(m, c.reference, 64, S);
  EXPECT_NEAR(mu, 3.4e-4, 0.1e-4);
  EXPECT_GT(mu_x, 0.2);
  EXPECT_LT(mu_x, 1.0);
}

TEST(Coordinates, ABoundsFileOfAnotherScaleIsRefused) {
  // the UR5 case names its bounds file; the same case in joint coordinates with that file fails
  nlohmann::json doc = parse_json(read_file(data_path("cases/ur5.json")), "ur5.json");
  ASSERT_TRUE(doc.contains("coordinates"));
  doc.erase("coordinates");
  try {
    case_from_json(doc, "ur5.json", data_path("cases"));
    FAIL() << "accepted a bounds file of other coordinates";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/bounds"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("coordinates"), std::string::npos) << e.what();
  }
  // the file itself states its S
  const BoundsReport b = load_bounds_file(data_path("bounds/ur5.json"), sha256_hex(read_file(data_path("robots/ur5.urdf"))));
  EXPECT_EQ(b.coordinates.kind, CoordinatesKind::Inertia);
  ASSERT_EQ(b.coordinates.scale.size(), 6u);
  // and a certificate asked for another S refuses it naming the field
  const Case joint = [&] {
    nlohmann::json d = doc;
    d.erase("bounds");
    return case_from_json(d, "ur5.json", data_path("cases"));
  }();
  CertifyOptions co;
  co.given_bounds = b;
  co.bounds_file = "ur5.json";
  try {
    certify(joint, co);
    FAIL() << "certified with bounds of other coordinates";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/coordinates"), std::string::npos) << e.what();
  }
}

TEST(Coordinates, CaseFieldsAreValidated) {
  nlohmann::json doc = parse_json(read_file(data_path("cases/paper.json")), "paper.json");
  doc.erase("bounds");
  auto fails = [&](const nlohmann::json& coords, const std::string& pointer) {
    nlohmann::json d = doc;
    d["coordinates"] = coords;
    try {
      case_from_json(d, "paper.json", data_path("cases"));
      ADD_FAILURE() << "accepted " << coords.dump();
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(pointer), std::string::npos) << e.what();
    }
  };
  fails("inertial", "/coordinates");
  fails({{"scale", {1.0, 2.0}}}, "/coordinates/scale");
  fails({{"scale", {1.0, -2.0, 1.0}}}, "/coordinates/scale/1");
  fails({{"scale", "inertia"}, {"beta", 2}}, "/coordinates/beta");
  fails({{"scale", {1.0, 1.0, 1.0}}, {"beta", 0.5}}, "/coordinates/beta");
  // β = 0 is S = I numerically; β = 1 makes S M(q_d(0)) S's diagonal one
  nlohmann::json d = doc;
  d["coordinates"] = {{"scale", "inertia"}, {"beta", 0}};
  const Case c0 = case_from_json(d, "paper.json", data_path("cases"));
  for (double s : c0.coordinates.scale) EXPECT_EQ(s, 1.0);
  EXPECT_TRUE(c0.coordinates.identity());
}

}  // namespace
}  // namespace rcgain

namespace rcgain {
namespace {

TEST(Coordinates, TheSearchOverBetaTunesEachAndKeepsTheSmallestVerifiedGamma) {
  // the paper case (its reported gains' box, continuous controller) over β ∈ {0, 1}: β = 0 is the
  // joint-coordinate tuning with bounds of the same tolerance, and the best is the smaller γ
  nlohmann::json doc = parse_json(read_file(test::data_path("cases/paper.json")), "paper.json");
  doc.erase("bounds");
  doc["bounds_form"] = "norm";
  const Case c = case_from_json(doc, "paper.json", test::data_path("cases"));
  TuneOptions o;
  o.verify_agreement = false;
  o.bounds.tolerance = 1e-3;
  o.bounds.threads = 1;
  o.bounds.max_seconds = 60;
  const CoordinateSearch s = tune_over_coordinates(c, o, {0.0, 1.0});
  ASSERT_EQ(s.trials.size(), 2u);
  EXPECT_TRUE(s.trials[0].coordinates.identity());
  EXPECT_FALSE(s.trials[1].coordinates.identity());
  TuneOptions j = o;
  BoundsOptions bo = o.bounds;
  bo.form = BoundForm::Norm;
  bo.max_seconds = 30;  // the search's share per β: the same complete searches
  j.given_bounds = compute_bounds(c.robot, bo);
  const TuneResult plain = tune(c, j);
  ASSERT_TRUE(plain.success && s.trials[0].result.success) << plain.message << s.trials[0].result.message;
  EXPECT_EQ(*plain.certificate.gamma, *s.trials[0].result.certificate.gamma);
  int best = -1;
  for (int k = 0; k < 2; ++k) {
    const TuneResult& r = s.trials[static_cast<std::size_t>(k)].result;
    EXPECT_TRUE(same_scale(r.gains.coordinates, s.trials[static_cast<std::size_t>(k)].coordinates));
    if (r.success && (best < 0 || *r.certificate.gamma < *s.trials[static_cast<std::size_t>(best)].result.certificate.gamma)) best = k;
  }
  EXPECT_EQ(s.best, best);
}

}  // namespace
}  // namespace rcgain

namespace rcgain {
namespace {

TEST(Coordinates, TheFrontIsCertifiedInTheCasesCoordinates) {
  // the UR5 in its case's inertia coordinates (the bounds file's S): every point of the front is
  // certified on λm{S Kp S}, λm{S Kd S} (recomputed here from the joint-space gains) and its gain
  // set carries S
  const Case c = load_case(test::data_path("cases/ur5.json"));
  ASSERT_FALSE(c.coordinates.identity());
  ParetoOptions o;
  o.verify_agreement = false;
  o.points = 2;
  o.grid = 2;
  o.max_evals = 5;
  o.tune.given_bounds = *c.bounds;
  o.tune.bounds_file = c.bounds_file;
  const ParetoResult r = pareto(c, o);
  ASSERT_GE(r.points.size(), 2u) << r.message;
  const nlohmann::json j = pareto_json(c, r);
  for (std::size_t k = 0; k < r.points.size(); ++k) {
    const ParetoPoint& p = r.points[k];
    SCOPED_TRACE("point " + std::to_string(k + 1));
    ASSERT_TRUE(p.result.success) << p.result.message;
    ASSERT_TRUE(p.result.certificate.certified);
    EXPECT_TRUE(same_scale(p.result.gains.coordinates, c.coordinates));
    double kp_x = 1e300, kd_x = 1e300;
    for (int i = 0; i < 6; ++i) {
      const double s2 = c.coordinates.s(i) * c.coordinates.s(i);
      kp_x = std::min(kp_x, s2 * p.result.gains.Kp[i]);
      kd_x = std::min(kd_x, s2 * p.result.gains.Kd[i]);
    }
    EXPECT_NEAR(p.result.certificate.gains.kp, kp_x, 1e-12 * kp_x);
    EXPECT_NEAR(p.result.certificate.gains.kd, kd_x, 1e-12 * kd_x);
    EXPECT_LE(p.result.certificate.gains.kp, kp_x);  // rounded down
    // joint space is S⁻¹K_x S⁻¹ (scalar gains in x: every joint's s_i² Kp_i is λm{Kp_x})
    for (int i = 0; i < 6; ++i) EXPECT_NEAR(p.result.gains.Kp[i] * c.coordinates.s(i) * c.coordinates.s(i), kp_x, 1e-9 * kp_x);
    EXPECT_EQ(j["points"][k]["gain_set"]["gains"]["coordinates"]["scale"], nlohmann::json(c.coordinates.scale));
  }
}

}  // namespace
}  // namespace rcgain
