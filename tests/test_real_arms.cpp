// Real arms end to end: the bundled cases tune or fail with a diagnosis whose numbers
// are checked against the certificate code (random admissible gain sets) and against tune itself
// (the remedy it proposes makes the case tunable); the control rate caps the gains.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <chrono>
#include <map>
#include <random>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <sys/wait.h>

#include "rcgain/bounds_json.hpp"
#include "rcgain/certificate.hpp"
#include "rcgain/controller.hpp"
#include "rcgain/gainset.hpp"
#include "rcgain/io.hpp"
#include "rcgain/tune.hpp"
#include "test_util.hpp"

namespace fs = std::filesystem;

namespace rcgain {
namespace {

/// The bundled bounds file of `robot` for case `c`: in the case's own coordinates
/// (data/bounds/ROBOT.json, the norm form), else in joint coordinates ROBOT.joint.json (norm) or
/// ROBOT.paper.json (the paper's form).
TuneOptions options_with_bounds(const Case& c, const std::string& robot, BoundForm form = BoundForm::Norm) {
  TuneOptions o;
  const bool joint = c.coordinates.identity();
  o.bounds_file = test::data_path("bounds/" + robot + (form == BoundForm::Paper ? ".paper" : joint ? ".joint" : "") + ".json");
  o.given_bounds = load_bounds_file(o.bounds_file, c.sha256.at("robot"));
  o.form = form;
  return o;
}

/// The bundled case of `robot` in joint coordinates (S = I: "coordinates" removed, its gains then
/// read as joint-space numbers) with the joint-coordinate bounds file of `form`, as a document with
/// absolute paths; written to `file` when given.
nlohmann::json joint_case_doc(const std::string& robot, BoundForm form = BoundForm::Norm) {
  nlohmann::json doc = nlohmann::json::parse(read_file(test::data_path("cases/" + robot + ".json")));
  doc.erase("coordinates");
  doc["robot"] = test::data_path("cases/" + doc["robot"].get<std::string>());
  doc["bounds"] = test::data_path("bounds/" + robot + (form == BoundForm::Paper ? ".paper" : ".joint") + ".json");
  doc["bounds_form"] = to_string(form);
  return doc;
}
Case joint_case(const std::string& robot, BoundForm form = BoundForm::Norm) {
  const nlohmann::json doc = joint_case_doc(robot, form);
  return case_from_json(doc, robot + "-joint.json", test::data_path("cases"));
}

// In joint coordinates (S = I), the norm form.
TEST(RealArms, Puma560TunesWithinTheControlRateCaps) {
  const Case c = joint_case("puma560");
  ASSERT_EQ(c.control_rate, 1000);
  const TuneResult r = tune(c, options_with_bounds(c, "puma560"));
  ASSERT_TRUE(r.success) << r.message;
  EXPECT_TRUE(r.certificate.certified);
  ASSERT_TRUE(r.verification && r.verification->pass());
  EXPECT_FALSE(r.diagnosis.infeasible());
  // the caps, recomputed here from their formula with mu on the reference
  const double mu = min_inertia_along(build_model(c.robot), c.reference);
  EXPECT_NEAR(mu, 0.1713, 1e-3);  // the attained lambda_min(M) of the bounds search is 0.171344
  const auto [kp_max, kd_max] = rate_gain_caps(1000, mu, 0.01);
  EXPECT_NEAR(kd_max, 2 * mu / (1e-3 * 1.01), 1e-9);
  EXPECT_NEAR(kp_max, mu * std::pow(2 * M_PI * 1000 / 20, 2), 1e-9);
  EXPECT_LE(r.gains.lambda_min_Kp(), kp_max * (1 + 1e-9));
  EXPECT_LE(r.gains.lambda_min_Kd(), kd_max * (1 + 1e-9));
  ASSERT_EQ(r.at_box.size(), 1u);  // the torque limits do not bind Kp: it sits at the rate's cap
  EXPECT_EQ(r.at_box[0], "Kp");
  ASSERT_EQ(r.gain_caps.size(), 1u);
  for (const auto& s : r.verification->scenarios)
    for (std::size_t i = 0; i < s.peak_torque.size(); ++i) EXPECT_LE(s.peak_torque[i], 0.99 * s.torque_limits[i]) << s.name << i;

  // Per-joint gains (--diagonal): the Puma's limits run from 20.1 N m (wrist) to 186.4 N m
  // (shoulder). gamma depends on lambda_min(Kp), lambda_min(Kd) and alpha only, so it equals the
  // scalar optimum, while the joints with headroom take a larger Kd of their own.
  TuneOptions od = options_with_bounds(c, "puma560");
  od.diagonal = true;
  const TuneResult d = tune(c, od);
  ASSERT_TRUE(d.success) << d.message;
  EXPECT_TRUE(d.certificate.certified);
  ASSERT_TRUE(d.verification && d.verification->pass());
  ASSERT_TRUE(r.certificate.gamma && d.certificate.gamma);
  EXPECT_NEAR(*d.certificate.gamma, *r.certificate.gamma, 1e-6 * *r.certificate.gamma);
  ASSERT_EQ(d.gains.Kd.size(), 6u);
  const auto [kd_lo, kd_hi] = std::minmax_element(d.gains.Kd.begin(), d.gains.Kd.end());
  EXPECT_DOUBLE_EQ(*kd_lo, d.gains.lambda_min_Kd());
  EXPECT_NEAR(*kd_lo, r.gains.lambda_min_Kd(), 1e-6 * r.gains.lambda_min_Kd());  // the wrist binds both
  EXPECT_GT(*kd_hi, 2 * *kd_lo);  // the shoulder and elbow use their own headroom
  for (double kd : d.gains.Kd) EXPECT_LE(kd, kd_max * (1 + 1e-9));
  for (double kp : d.gains.Kp) EXPECT_LE(kp, kp_max * (1 + 1e-9));
  for (const auto& s : d.verification->scenarios)
    for (std::size_t i = 0; i < s.peak_torque.size(); ++i) EXPECT_LE(s.peak_torque[i], 0.99 * s.torque_limits[i]) << s.name << i;
}

// At omega = 1 rad/s, with the paper's form of the constants, the start at rest needs about 60 N m
// on the wrist: the diagnosis finds it, its number holds against random gain sets the certificate
// accepts, and the slowdown it proposes makes tune succeed. (In the norm form the case is
// feasible at this speed: c1 = 52.4 against 571.)
TEST(RealArms, Puma560FastReferenceDiagnosisIsRightAndItsRemedyWorks) {
  const fs::path dir = test::private_temp("real_arms_fast");
  fs::create_directories(dir);
  nlohmann::json doc = joint_case_doc("puma560", BoundForm::Paper);
  doc["reference"]["omega"] = 1.0;
  const std::string fast = (dir / "fast.json").string();
  write_file_atomic(fast, doc.dump(2));
  const Case c = load_case(fast);
  TuneOptions o = options_with_bounds(c, "puma560", BoundForm::Paper);
  o.max_outer = 2;  // the search cannot succeed; the diagnosis is what is tested
  const TuneResult r = tune(c, o);
  ASSERT_FALSE(r.success);
  ASSERT_TRUE(r.diagnosis.infeasible());
  std::vector<const Finding*> wrist;
  for (const Finding& f : r.diagnosis.findings)
    if (f.kind == "initial-torque" && f.scenario == "rest") wrist.push_back(&f);
  ASSERT_EQ(wrist.size(), 3u);  // joints 4, 5, 6
  EXPECT_EQ(wrist[0]->joint, 3);

  // independent check: random admissible gain sets (the certificate's own test with the margin)
  const std::vector<UsedConstant> k = design_constants(c, [&] {
    CertifyOptions co;
    co.given_bounds = o.given_bounds;
    co.form = BoundForm::Paper;
    return co;
  }());
  const DesignScalars d = certify_gains(k, {1, 1e4, 1e4, 1e4}, ConstantsSource::Certified).design();
  std::vector<double> qr(6), vr(6);
  c.reference.eval(0.0, qr.data(), vr.data(), static_cast<double*>(nullptr));
  double nu = 0;
  for (double v : vr) nu += v * v;
  nu = std::sqrt(nu);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> U(0, 1);
  double smallest = std::numeric_limits<double>::infinity();
  int admitted = 0;
  for (int t = 0; t < 20000; ++t) {
    const double a = 0.05 * std::pow(400.0, U(rng)), kp = 1.01 * d.c1 * std::pow(20000 / (1.01 * d.c1), U(rng));
    const double kd = std::pow(20000.0, U(rng)), kD1 = 1.01 * a * d.kc1;
    const Certificate cert = certify_gains(k, {a, kp, kd, kD1}, ConstantsSource::Certified);
    bool ok = cert.certified;
    for (const auto& cd : cert.conditions)
      if (cd.id != "52pd" && !(cd.lhs >= 1.01 * cd.rhs)) ok = false;
    if (!ok) continue;
    ++admitted;
    const double u = (kd + kD1 * nu) * std::fabs(vr[3]);  // |u_4(0)| from rest on the reference
    EXPECT_GE(u, wrist[0]->needed * (1 - 1e-9)) << "alpha " << a << " kp " << kp << " kd " << kd;
    smallest = std::min(smallest, u);
  }
  EXPECT_GT(admitted, 100);
  EXPECT_LE(smallest, 1.2 * wrist[0]->needed);  // the bound is nearly attained, not loose

  // the proposed slowdown, taken 1 % further, tunes
  const Remedy* slow = nullptr;
  for (const Remedy& m : r.diagnosis.remedies)
    if (m.kind == "speed-scale") slow = &m;
  ASSERT_NE(slow, nullptr);
  EXPECT_GT(slow->value, 0.5);
  EXPECT_LT(slow->value, 0.8);
  doc["reference"]["omega"] = 0.99 * slow->value;
  const std::string slowed = (dir / "slowed.json").string();
  write_file_atomic(slowed, doc.dump(2));
  const Case cs = load_case(slowed);
  TuneOptions os = options_with_bounds(cs, "puma560", BoundForm::Paper);
  os.verify_agreement = false;
  const TuneResult rs = tune(cs, os);
  EXPECT_FALSE(rs.diagnosis.infeasible());
  EXPECT_TRUE(rs.success) << rs.message;
  fs::remove_all(dir);
}

using test::CliRun;
using test::rcgain_cli;

// UR5 (no rotor inertia in its URDF) and Panda at 1 kHz with the paper's form of the constants:
// (39) alone asks lambda_min(Kp) > c1 >= kg, far above what the rate admits on their light wrists;
// tune exits 1 naming it, with the rate that would do, and writes its diagnosis in the closest
// attempt's place.
TEST(RealArms, Ur5AndPandaAtOneKilohertzAreDiagnosedInThePapersForm) {
  const fs::path dir = test::private_temp("real_arms_cli");
  fs::create_directories(dir);
  for (const char* robot : {"ur5", "panda"}) {
    const std::string out = (dir / robot).string();
    const std::string joint = (dir / (std::string(robot) + "-joint.json")).string();
    write_file_atomic(joint, joint_case_doc(robot, BoundForm::Paper).dump(2));
    // the advice printed as necessary only (--check-advice-seconds 0): following it to 1 MHz on
    // these arms takes minutes (TheRateAdviceIsFollowedBeforeItIsPrinted follows it)
    const CliRun r = rcgain_cli(std::string("tune ") + joint + " --form paper --bounds " +
                                    test::data_path(std::string("bounds/") + robot + ".paper.json") +
                                    " --no-plots --quiet --check-advice-seconds 0 --out " + out,
                                dir);
    EXPECT_EQ(r.code, 1) << robot << r.out << r.err;
    EXPECT_NE(r.out.find("(39) with the margin needs lambda_min(Kp) >= "), std::string::npos) << r.out;
    // UR5: the rate that would do; Panda: none (its wrists' torques bind as well)
    EXPECT_NE(r.out.find(std::string(robot) == "ur5" ? "a control rate of at least " : "no control rate up to 1 MHz suffices"),
              std::string::npos)
        << r.out;
    EXPECT_NE(r.out.find("no slower reference suffices"), std::string::npos) << r.out;
    // Panda: which limit binds even at 1 MHz: a wrist's torque at the initial instant
    if (std::string(robot) == "panda") {
      EXPECT_NE(r.out.find("at 1 MHz, still scenario 'rest', joint 5: every gain set meeting (38)-(40) needs |u(0)| >= "),
                std::string::npos)
          << r.out;
    }
    EXPECT_FALSE(fs::exists(out + "/certified_gains.json"));
  }
  // the numbers: Kp's bound is 1.01 c1 and the rate is where the cap reaches it
  const Case c = joint_case("ur5", BoundForm::Paper);
  TuneOptions po = options_with_bounds(c, "ur5", BoundForm::Paper);
  po.check_rate_remedy = false;
  const TuneResult r = tune(c, po);
  ASSERT_FALSE(r.success);
  ASSERT_EQ(r.diagnosis.findings.size(), 1u);
  const Finding& f = r.diagnosis.findings[0];
  EXPECT_EQ(f.kind, "kp-box");
  const double mu = min_inertia_along(build_model(c.robot), c.reference);
  EXPECT_NEAR(f.limit, rate_gain_caps(1000, mu, 0.01).first, 1e-9 * f.limit);
  CertifyOptions co;
  co.given_bounds = options_with_bounds(c, "ur5", BoundForm::Paper).given_bounds;
  co.form = BoundForm::Paper;
  const double c1 = certify_gains(design_constants(c, co), {1, 1e4, 1e4, 1e4}, ConstantsSource::Certified).design().c1;
  EXPECT_NEAR(f.needed, 1.01 * c1, 1e-9 * c1);
  double rate = 0;
  for (const Remedy& m : r.diagnosis.remedies)
    if (m.kind == "control-rate") rate = m.value;
  // at that rate the caps admit Kp's need (and (40)'s Kd), just below it they do not
  EXPECT_GE(rate, 20 * std::sqrt(f.needed / mu) / (2 * M_PI) * (1 - 1e-9));
  EXPECT_GE(rate_gain_caps(rate, mu, 0.01).first, f.needed);
  nlohmann::json doc = joint_case_doc("ur5", BoundForm::Paper);
  for (const auto& [factor, feasible] : {std::pair{1.002, true}, std::pair{0.99, false}}) {
    doc["control"]["rate"] = rate * factor;
    const std::string f2 = (dir / "rate.json").string();
    write_file_atomic(f2, doc.dump(2));
    const Case c2 = load_case(f2);
    TuneOptions o2 = options_with_bounds(c2, "ur5", BoundForm::Paper);
    o2.diagnose_only = true;
    EXPECT_EQ(tune(c2, o2).diagnosis.infeasible(), !feasible) << rate * factor;
  }
  fs::remove_all(dir);
}

// The same arms in the norm form, in joint coordinates: c1 falls from 581 to 67 on the UR5 and the
// Panda's (39) holds at its 1 kHz cap; the UR5 still fails (39) at its wrist's rate cap, the Panda
// (40) by 8 % (Kd 9.42 needed, 8.74 allowed). The rate each diagnosis proposes, followed, removes
// every finding; 1 % below it does not.
TEST(RealArms, TheNormFormMovesBothArmsTowardTheirRate) {
  const fs::path dir = test::private_temp("real_arms_norm");
  fs::create_directories(dir);
  for (const char* robot : {"ur5", "panda"}) {
    const Case c = joint_case(robot);
    ASSERT_EQ(c.bounds_form, BoundForm::Norm);
    const TuneOptions o = options_with_bounds(c, robot);
    CertifyOptions co, cp;
    co.given_bounds = o.given_bounds;
    cp.given_bounds = options_with_bounds(c, robot, BoundForm::Paper).given_bounds;
    cp.form = BoundForm::Paper;
    const double c1 = certify_gains(design_constants(c, co), {1, 1e4, 1e4, 1e4}, ConstantsSource::Certified).design().c1;
    const double c1p = certify_gains(design_constants(c, cp), {1, 1e4, 1e4, 1e4}, ConstantsSource::Certified).design().c1;
    EXPECT_LT(c1, 0.15 * c1p) << robot;  // ur5 67.2 against 581; panda about 75 against 608
    TuneOptions od = o;
    od.diagnose_only = true;
    const TuneResult r = tune(c, od);
    ASSERT_TRUE(r.diagnosis.infeasible()) << robot;
    const Finding& f = r.diagnosis.findings.front();
    const double mu = min_inertia_along(build_model(c.robot), c.reference);
    if (std::string(robot) == "ur5") {
      EXPECT_EQ(f.kind, "kp-box");
      EXPECT_NEAR(f.needed, 1.01 * c1, 1e-9 * c1);
    } else {
      EXPECT_EQ(f.kind, "kd-box");  // (39) holds within the cap
      EXPECT_LT(1.01 * c1, rate_gain_caps(1000, mu, 0.01).first);
      EXPECT_GT(f.needed, f.limit);
      EXPECT_LT(f.needed, 1.2 * f.limit);
    }
    for (const Finding& g : r.diagnosis.findings) EXPECT_TRUE(std::isfinite(g.needed)) << robot << " " << g.text;
    double rate = 0;
    for (const Remedy& m : r.diagnosis.remedies)
      if (m.kind == "control-rate") rate = m.value;
    ASSERT_GT(rate, 1000) << robot;
    nlohmann::json doc = joint_case_doc(robot);
    for (const auto& [factor, feasible] : {std::pair{1.002, true}, std::pair{0.99, false}}) {
      doc["control"]["rate"] = rate * factor;
      const std::string f2 = (dir / (std::string(robot) + "-rate.json")).string();
      write_file_atomic(f2, doc.dump(2));
      const Case c2 = load_case(f2);
      TuneOptions o2 = options_with_bounds(c2, robot);
      o2.diagnose_only = true;
      EXPECT_EQ(tune(c2, o2).diagnosis.infeasible(), !feasible) << robot << " at " << rate * factor << " Hz";
    }
  }
  fs::remove_all(dir);
}

// Advice that holds when followed: the UR5 in joint coordinates at 1 kHz fails (39); the rate the
// necessary conditions need is followed by tune itself before it is printed (tuned again there,
// and at four times it while that fails), and the rate it reports as checked, tuned again here
// independently, certifies and passes the sampled simulation.
TEST(RealArms, TheRateAdviceIsFollowedBeforeItIsPrinted) {
  const Case c = joint_case("ur5");
  const TuneResult r = tune(c, options_with_bounds(c, "ur5"));
  ASSERT_FALSE(r.success);
  const Remedy* rate = nullptr;
  for (const Remedy& m : r.diagnosis.remedies)
    if (m.kind == "control-rate") rate = &m;
  ASSERT_NE(rate, nullptr);
  ASSERT_FALSE(rate->tried.empty());
  EXPECT_DOUBLE_EQ(rate->tried.front(), rate->value);  // the necessary rate first, then 4x at a time
  for (std::size_t k = 1; k < rate->tried.size(); ++k) EXPECT_NEAR(rate->tried[k], std::min(4 * rate->tried[k - 1], 1e6), 1e-6);
  ASSERT_GT(rate->checked_rate, 0) << rate->text;
  EXPECT_DOUBLE_EQ(rate->checked_rate, rate->tried.back());
  EXPECT_NE(rate->text.find("checked: at "), std::string::npos) << rate->text;
  EXPECT_NE(failure_diagnosis(r).find("checked: at "), std::string::npos);
  EXPECT_TRUE(r.diagnosis.json()["remedies"].back().contains("followed")) << r.diagnosis.json().dump();
  // followed independently: the case at the checked rate tunes, certifies and passes sampled
  nlohmann::json doc = joint_case_doc("ur5");
  doc["control"]["rate"] = rate->checked_rate;
  const Case at = case_from_json(doc, "ur5-at-rate.json", test::data_path("cases"));
  TuneOptions o = options_with_bounds(at, "ur5");
  o.verify_agreement = false;
  const TuneResult t = tune(at, o);
  ASSERT_TRUE(t.success) << t.message;
  EXPECT_TRUE(t.certificate.certified);
  ASSERT_TRUE(t.verification);
  EXPECT_DOUBLE_EQ(t.verification->control_rate, rate->checked_rate);
  EXPECT_TRUE(t.verification->pass());
}

// The bundled arms in their cases' coordinates (inertia-scaled, docs/coordinates.md) at 1 kHz:
// certified, verified with the controller sampled at the rate, from rest and moving, within the
// torque limits; the gain set records S, its joint-space gains are S⁻¹K_x S⁻¹, and it loads back
// into a controller that runs at the rate.
TEST(RealArms, EveryBundledArmIsCertifiedAtItsRateInItsCoordinates) {
  const fs::path dir = test::private_temp("real_arms_scaled");
  fs::create_directories(dir);
  for (const char* robot : {"puma560", "ur5", "panda", "iiwa14"}) {
    SCOPED_TRACE(robot);
    const Case c = load_case(test::data_path(std::string("cases/") + robot + ".json"));
    ASSERT_FALSE(c.coordinates.identity());
    ASSERT_EQ(c.control_rate, 1000);
    const TuneResult r = tune(c, options_with_bounds(c, robot));
    ASSERT_TRUE(r.success) << r.message;
    EXPECT_TRUE(r.certificate.certified);
    EXPECT_TRUE(same_scale(r.certificate.coordinates, c.coordinates));
    ASSERT_TRUE(r.verification && r.verification->pass());
    EXPECT_EQ(r.verification->control_rate, 1000);
    ASSERT_EQ(r.verification->scenarios.size(), 2u);
    for (const auto& s : r.verification->scenarios)
      for (std::size_t i = 0; i < s.peak_torque.size(); ++i) EXPECT_LE(s.peak_torque[i], 0.99 * s.torque_limits[i]) << s.name << i;
    // joint space: Kp_i = λm{Kp_x}/s_i², and the conditions saw λm{S Kp S}
    const double kp_x = r.certificate.gains.kp;
    for (std::size_t i = 0; i < r.gains.Kp.size(); ++i) {
      const double s = c.coordinates.s(static_cast<int>(i));
      EXPECT_NEAR(r.gains.Kp[i] * s * s, kp_x, 1e-12 * kp_x) << i;
    }
    // the rate's caps read on S M S
    const double mu_x = min_inertia_along(build_model(c.robot), c.reference, 64, c.coordinates);
    const auto [kp_max, kd_max] = rate_gain_caps(1000, mu_x, 0.01);
    EXPECT_LE(kp_x, kp_max * (1 + 1e-9));
    EXPECT_LE(r.certificate.gains.kd, kd_max * (1 + 1e-9));
    // the light wrist no longer sets it: μ_x/μ is 2.4 (Puma, β = 0.5), 790 (UR5), 6.1 (Panda), 44 (iiwa)
    EXPECT_GT(mu_x, 2 * min_inertia_along(build_model(c.robot), c.reference));
    // the gain set round trip
    const std::string gs = (dir / (std::string(robot) + ".json")).string();
    nlohmann::json j = gainset_json(c, r);
    j["case"] = test::data_path(std::string("cases/") + robot + ".json");
    write_file_atomic(gs, j.dump(2));
    const CaseAndGains back = load_case_or_gainset(gs);
    EXPECT_TRUE(same_scale(back.gains.coordinates, c.coordinates));
    EXPECT_EQ(back.gains.Kp, r.gains.Kp);
    RepetitiveController ctl = controller_from_file(gs);
    EXPECT_EQ(ctl.sample_time(), 1e-3);
    std::vector<double> q(c.robot.dof()), qd(c.robot.dof());
    c.reference.eval(0.0, q.data(), qd.data(), static_cast<double*>(nullptr));
    const double* u = ctl.update(q.data(), qd.data());  // on the reference: no error, no torque yet
    for (int i = 0; i < c.robot.dof(); ++i) EXPECT_EQ(u[i], 0.0);
  }
  fs::remove_all(dir);
}

TEST(RealArms, ControlRateIsValidated) {
  const fs::path dir = test::private_temp("real_arms_rate");
  fs::create_directories(dir);
  nlohmann::json doc = nlohmann::json::parse(read_file(test::data_path("cases/puma560.json")));
  doc["robot"] = test::data_path("robots/puma560.json");
  doc["bounds"] = test::data_path("bounds/puma560.json");
  for (const nlohmann::json& bad : {nlohmann::json(-1.0), nlohmann::json(0.0), nlohmann::json("fast"), nlohmann::json(2e6)}) {
    doc["control"]["rate"] = bad;
    const std::string f = (dir / "bad.json").string();
    write_file_atomic(f, doc.dump(2));
    const CliRun r = rcgain_cli("certify " + f + " --constants reported --quiet", dir);
    EXPECT_EQ(r.code, 2) << bad;
    EXPECT_NE(r.err.find(f + ": /control/rate"), std::string::npos) << r.err;
  }
  fs::remove_all(dir);
}

// Not a terminal: progress still shows, one line a second at most, and each constant's bound never rises.
TEST(RealArms, ProgressWithoutATerminalIsRateLimitedAndMonotone) {
  const fs::path dir = test::private_temp("real_arms_progress");
  fs::create_directories(dir);
  const auto t0 = std::chrono::steady_clock::now();
  // a search of several seconds (4.3 s measured; at 1e-3 it now takes 1 s and shows one line)
  const CliRun r = rcgain_cli("bounds --robot " + test::data_path("robots/puma560.json") + " --tol 1e-7", dir);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(r.code, 0) << r.err;
  std::map<std::string, double> last;
  int lines = 0;
  std::istringstream in(r.err);
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("bounds: ", 0) != 0) continue;
    ++lines;
    std::istringstream w(line.substr(8));
    std::string name, rel;
    double v = 0;
    w >> name >> rel >> v;
    if (last.count(name)) {
      if (rel == "<=") EXPECT_LE(v, last[name]) << line;
      else EXPECT_GE(v, last[name]) << line;
    }
    last[name] = v;
  }
  EXPECT_GE(lines, 2) << r.err;
  EXPECT_LE(lines, secs + 1) << r.err;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace rcgain
