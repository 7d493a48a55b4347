// Verdicts that never say PASS for gains that are not certified: verify certifies the gains again
// from the constants each time (a gain set's record is compared, never used), a closest attempt
// is refused unless asked for, the controllers refuse uncertified gains, and a bounds file that
// the robot contradicts is refused when it is read.
#include <cmath>
#include <complex>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <random>
#include <sstream>

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "rcgain/bounds_json.hpp"
#include "rcgain/bounds_spot_check.hpp"
#include "rcgain/controller.hpp"
#include "rcgain/dynamics.hpp"
#include "rcgain/error.hpp"
#include "rcgain/gainset.hpp"
#include "rcgain/io.hpp"
#include "rcgain/l2_linearised.hpp"
#include "rcgain/l2_measure.hpp"
#include "rcgain/case_simulation.hpp"
#include "rcgain/simulate.hpp"
#include "rcgain/tune.hpp"
#include "rcgain/verify.hpp"
#include "test_paper_case.hpp"
#include "test_util.hpp"

namespace rcgain {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

/// Every line of `text` starts with `prefix`.
bool every_line_starts_with(const std::string& text, const std::string& prefix) {
  std::istringstream in(text);
  std::string line;
  int lines = 0;
  while (std::getline(in, line)) {
    ++lines;
    if (line.rfind(prefix, 0) != 0) return false;
  }
  return lines > 0;
}

/// The paper case tuned once (1.3 s), its gain set written to a private directory.
class PaperGainSet : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(test::private_temp("verdicts"));
    fs::create_directories(*dir_);
    const test::CliRun r = test::rcgain_cli("tune " + test::data_path("cases/paper.json") + " --no-plots --quiet --out " +
                                                (*dir_ / "out").string(),
                                            *dir_);
    ASSERT_EQ(r.code, 0) << r.out << r.err;
    *gainset_ = json::parse(read_file((*dir_ / "out" / "certified_gains.json").string()));
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
  }
  /// The gain set with `edit` applied, written as `name`.
  static std::string write(const std::string& name, const std::function<void(json&)>& edit) {
    json j = *gainset_;
    edit(j);
    const std::string path = (*dir_ / name).string();
    write_file_atomic(path, j.dump(2));
    return path;
  }
  static fs::path* dir_;
  static json* gainset_;
};
fs::path* PaperGainSet::dir_ = nullptr;
json* PaperGainSet::gainset_ = new json;

TEST_F(PaperGainSet, VerifyRecertifiesEditedGainsAndFailsNamingTheCondition) {
  // Kp lowered by hand below c1 = 371.94 (the paper's form, computed now): (39) fails
  const std::string edited = write("edited.json", [](json& j) { j["gains"]["Kp"] = {300, 300, 300}; });
  const std::string out = (*dir_ / "edited-verify.json").string();
  const test::CliRun r = test::rcgain_cli("verify " + edited + " --no-agreement --quiet --json " + out, *dir_);
  EXPECT_EQ(r.code, 1) << r.out << r.err;
  EXPECT_TRUE(every_line_starts_with(r.out, "UNCERTIFIED | ")) << r.out;
  EXPECT_NE(r.out.find("(39) fails: lambda_min(Kp) > c1, with 300 against 371.93754"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("does not match these gains"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("PASS"), std::string::npos) << r.out;
  const json v = json::parse(read_file(out));
  EXPECT_FALSE(v["pass"].get<bool>());
  EXPECT_TRUE(v["simulation_pass"].get<bool>());  // the edited gains still track in simulation
  EXPECT_FALSE(v["certification"]["certified"].get<bool>());
  EXPECT_TRUE(v["certification"]["record_disagrees"].get<bool>());
  EXPECT_NEAR(v["certification"]["recorded_gamma"].get<double>(), 0.014514, 1e-6);
  // the L2 gain is measured but held to no γ: the record's belonged to the old gains
  EXPECT_TRUE(v["l2_gain_measured"]["gamma"].is_null());
  for (const json& s : v["scenarios"]) EXPECT_FALSE(s["pass"].get<bool>());

  // the gain set as tune wrote it: certified now, the same γ to the last bit as the record
  const std::string own = write("own.json", [](json&) {});
  const std::string own_out = (*dir_ / "own-verify.json").string();
  const test::CliRun ok = test::rcgain_cli("verify " + own + " --no-agreement --no-l2 --quiet --json " + own_out, *dir_);
  EXPECT_EQ(ok.code, 0) << ok.out << ok.err;
  EXPECT_NE(ok.out.find("certificate: CERTIFIED now from certified constants (paper form, computed now), gamma <= 0.0145138"),
            std::string::npos)
      << ok.out;
  const json w = json::parse(read_file(own_out));
  EXPECT_TRUE(w["pass"].get<bool>());
  EXPECT_FALSE(w["certification"]["record_disagrees"].get<bool>());
  EXPECT_EQ(w["certification"]["gamma"].get<double>(), gainset_->at("certificate").at("gamma").get<double>());
}

TEST_F(PaperGainSet, AFailedGainSetIsRefusedAndLabelledWhenAskedFor) {
  const std::string failed = write("failed.json", [](json& j) { j["status"] = "failed"; });
  const std::string out = (*dir_ / "failed-verify.json").string();
  fs::remove(out);
  const test::CliRun refused = test::rcgain_cli("verify " + failed + " --no-agreement --no-l2 --quiet --json " + out, *dir_);
  EXPECT_EQ(refused.code, 1);
  EXPECT_NE(refused.err.find("/status"), std::string::npos) << refused.err;
  EXPECT_NE(refused.err.find("--allow-uncertified"), std::string::npos) << refused.err;
  EXPECT_EQ(refused.out, "");
  EXPECT_FALSE(fs::exists(out));  // nothing written
  const test::CliRun asked =
      test::rcgain_cli("verify " + failed + " --allow-uncertified --no-agreement --no-l2 --quiet --json " + out, *dir_);
  EXPECT_EQ(asked.code, 1) << asked.out;
  EXPECT_TRUE(every_line_starts_with(asked.out, "UNCERTIFIED | ")) << asked.out;
  EXPECT_NE(asked.out.find("not a certified result; in simulation they pass"), std::string::npos) << asked.out;
  const json v = json::parse(read_file(out));
  EXPECT_FALSE(v["pass"].get<bool>());
  EXPECT_TRUE(v["certification"]["certified"].get<bool>());  // the conditions hold; the record says it is no result
  EXPECT_FALSE(v["certification"]["holds"].get<bool>());
  EXPECT_EQ(v["certification"]["recorded_status"], "failed");
}

TEST_F(PaperGainSet, ControllersRefuseUncertifiedGainsUnlessAllowed) {
  const std::string own = write("own-ctl.json", [](json&) {});
  EXPECT_NO_THROW(controller_from_file(own, 1e-3));
  const std::string failed = write("failed-ctl.json", [](json& j) { j["status"] = "failed"; });
  EXPECT_THROW(controller_from_file(failed, 1e-3), UncertifiedGains);
  EXPECT_NO_THROW(controller_from_file(failed, 1e-3, Law::Repetitive, false, true));
  const std::string edited = write("edited-ctl.json", [](json& j) { j["gains"]["Kp"] = {300, 300, 300}; });
  try {
    controller_from_file(edited, 1e-3);
    ADD_FAILURE() << "edited gains below c1 were run";
  } catch (const UncertifiedGains& e) {
    EXPECT_NE(std::string(e.what()).find("(39) fails"), std::string::npos) << e.what();
  }
  const RepetitiveController allowed = controller_from_file(edited, 1e-3, Law::Repetitive, false, true);
  EXPECT_EQ(allowed.gains().Kp[0], 300);
}

TEST(Verdicts, TheLibraryVerifyCertifiesAgainAndTheRateSearchKeepsTheCertificate) {
  // the paper case's own gains (Kp 1200, c1 371.94): certified; Kp 300: not, whatever the simulation
  Case c = test::paper_case();
  VerifyOptions vo;
  vo.check_agreement = false;
  vo.initial = "moving";
  const VerifyReport ok = verify(c, c.gains, vo);
  EXPECT_TRUE(ok.certification.certified);
  EXPECT_TRUE(ok.pass());
  ASSERT_TRUE(ok.certification.gamma);
  EXPECT_EQ(*ok.certification.gamma, *certify(c, case_certify_options(c)).gamma);
  Gains low = c.gains;
  low.Kp.assign(3, 300.0);
  const VerifyReport bad = verify(c, low, vo);
  EXPECT_FALSE(bad.certification.certified);
  EXPECT_EQ(bad.certification.failing.rfind("(39) fails", 0), 0u) << bad.certification.failing;
  EXPECT_TRUE(bad.simulation_pass());
  EXPECT_FALSE(bad.pass());
  EXPECT_EQ(verify_json(bad)["pass"], false);
  // the rate search is of the simulation; the verdict at the rate it finds still fails
  const LowestRate lr = lowest_passing_rate(c, low, vo, 2000, 8000, 0.05);
  ASSERT_TRUE(lr.found);
  vo.control_rate = lr.pass_rate;
  const VerifyReport at = verify(c, low, vo);
  EXPECT_TRUE(at.simulation_pass());
  EXPECT_FALSE(at.pass());
}

TEST(Verdicts, ARealArmsGainsBelowC1AreRefusedByVerifyAndTheController) {
  // the UR5 case in its inertia coordinates, certified from its bounds file; its gains with Kp a
  // hundredth: λm{S Kp S} below c1, (39) fails, in verify and in the controller
  const std::string case_file = test::data_path("cases/ur5.json");
  const Case c = load_case(case_file);
  VerifyOptions vo;
  vo.check_agreement = false;
  vo.initial = "moving";
  Gains low = c.gains;
  for (double& k : low.Kp) k *= 0.01;
  const Certificate own = certify(c, case_certify_options(c));
  ASSERT_TRUE(own.certified);
  ASSERT_LT(low.lambda_min_Kp_x(), own.value("c1"));
  vo.certificate.reset();
  const VerifyReport r = verify(c, low, vo);
  EXPECT_FALSE(r.certification.certified);
  EXPECT_EQ(r.certification.failing.rfind("(39) fails", 0), 0u) << r.certification.failing;
  EXPECT_NE(r.certification.constants.find("bounds/ur5.json"), std::string::npos) << r.certification.constants;
  EXPECT_FALSE(r.pass());
  EXPECT_TRUE(every_line_starts_with(verify_text(r), "UNCERTIFIED | "));
  // a gain set of those gains whose record claims a certificate: the controller certifies again
  const fs::path dir = test::private_temp("ur5_low");
  fs::create_directories(dir);
  const std::string gs = (dir / "g.json").string();
  write_file_atomic(gs, json{{"case", case_file},
                             {"gains", gains_json(low)},
                             {"status", "certified"},
                             {"certificate", {{"inputs", {{"sha256", c.sha256}}}, {"certified", true}, {"gamma", 0.003}}}}
                            .dump());
  EXPECT_THROW(controller_from_file(gs), UncertifiedGains);
  EXPECT_EQ(controller_from_file(gs, 0, Law::Repetitive, false, true).sample_time(), 1e-3);
  fs::remove_all(dir);
}

TEST(Verdicts, ADivergedRunReportsItsErrorsAsAbsent) {
  // the paper's gains under a 1 kHz controller diverge (Kd T/mu = 7.2 > 2)
  Case c = test::paper_case();
  VerifyOptions vo;
  vo.check_agreement = false;
  vo.control_rate = 1000;
  const VerifyReport r = verify(c, c.gains, vo);
  ASSERT_EQ(r.scenarios.front().status, "diverged");
  EXPECT_FALSE(r.scenarios.front().error_measured);
  const json j = verify_json(r);
  EXPECT_TRUE(j["scenarios"][0]["first_period_max_error"].is_null());
  EXPECT_TRUE(j["scenarios"][0]["final_period_max_error"].is_null());
  EXPECT_TRUE(j["scenarios"][0]["convergence_rate"].is_null());
  EXPECT_TRUE(j["final_period_max_error"].is_null());
  const std::string text = verify_text(r);
  EXPECT_NE(text.find("tracking error per period: not measured (the run ended diverged"), std::string::npos) << text;
  EXPECT_EQ(text.find("first 0.000e+00"), std::string::npos) << text;
}

TEST(Verdicts, AnL2RunThatDidNotCompleteHasNoRatio) {
  L2Measurement m;
  m.gamma = 0.01;
  m.constants = "certified";
  L2Experiment done{"sine 1 rad/s", "completed", 25.1, 2e-3, 1.0, 1e-4, 2e-3};
  L2Experiment diverged{"sine 3 rad/s", "diverged", 25.1, 0, 0, 0, 0};
  m.experiments = {diverged};
  json j = l2_measurement_json(m);
  EXPECT_TRUE(j["max_ratio"].is_null());
  for (const char* k : {"y1_norm", "w_norm", "residual_norm", "ratio", "within_gamma"}) EXPECT_TRUE(j["experiments"][0][k].is_null()) << k;
  std::string text = l2_measurement_text(m);
  EXPECT_NE(text.find("sine 3 rad/s           diverged: no ratio"), std::string::npos) << text;
  EXPECT_EQ(text.find("ratio 0.0000e+00"), std::string::npos) << text;
  EXPECT_FALSE(m.ok());
  // beside a completed run, the largest ratio is the completed one's
  m.experiments = {done, diverged};
  j = l2_measurement_json(m);
  EXPECT_DOUBLE_EQ(j["max_ratio"].get<double>(), 2e-3);
  EXPECT_DOUBLE_EQ(j["experiments"][0]["ratio"].get<double>(), 2e-3);
  EXPECT_TRUE(j["experiments"][1]["ratio"].is_null());
}

TEST(Verdicts, AFailedTuningWhoseNecessaryConditionsHoldSaysWhatFailed) {
  // the closest attempt of a tuning whose necessary conditions all hold: the diagnosis names the
  // condition it misses and its failure in simulation, with their numbers
  Case c = test::paper_case();
  TuneResult r;
  r.success = false;
  r.have_attempt = true;
  Gains g = c.gains;
  g.Kp.assign(3, 300.0);
  Case with = c;
  with.gains = g;
  r.certificate = certify(with, case_certify_options(c));
  VerifyOptions vo;
  vo.check_agreement = false;
  vo.control_rate = 1000;  // the sampled velocity loop breaks: Kd T / (2 mu) = 3.6
  vo.certificate = r.certificate;
  r.verification = verify(c, g, vo);
  ASSERT_FALSE(r.diagnosis.infeasible());
  ASSERT_FALSE(r.certificate.certified) << r.certificate.failing;
  const std::string d = failure_diagnosis(r);
  EXPECT_NE(d.find("every necessary condition holds"), std::string::npos) << d;
  EXPECT_NE(d.find("(39) fails: lambda_min(Kp) > c1, with 300 against 371.93754"), std::string::npos) << d;
  EXPECT_NE(d.find("in simulation: rest: the run ended diverged"), std::string::npos) << d;
  EXPECT_NE(d.find("sampled at 1000 Hz: max Kd_x T / (2 mu_x) = 3.59"), std::string::npos) << d;
}

// ---- the L2 measurement: resolved figures, a sweep that never asks for a grid it cannot have ----

TEST(L2Resolution, ALooseRunIsTightenedUntilItsRatioSettles) {
  // at rtol 1e-2 the deciding ratio is re-run tighter until it changes by < 1 %; it then agrees
  // with a measurement made at rtol 1e-10 from the start
  Case c = test::paper_case();
  CaseSimulation loose = case_simulation(c);
  loose.options.rtol = 1e-2;
  loose.options.atol = 1e-4;
  CaseSimulation tight = loose;
  tight.options.rtol = 1e-10;
  tight.options.atol = 1e-12;
  L2MeasureOptions mo;
  mo.frequencies = {46.0};  // near the largest ratio of the paper's gains (the sweep's refinement finds 46.04)
  const L2Measurement a = measure_l2_gain(loose, 0, mo), b = measure_l2_gain(tight, 0, mo);
  int tightened = 0;
  for (const L2Experiment& e : a.experiments) {
    if (e.tightenings == 0) continue;
    ++tightened;
    EXPECT_TRUE(e.resolved) << e.name;
    EXPECT_LT(e.ratio_change, kL2Resolution) << e.name;
    for (const L2Experiment& f : b.experiments)
      if (f.name == e.name) {
        EXPECT_NEAR(e.ratio, f.ratio, 0.02 * f.ratio) << e.name;
      }
  }
  EXPECT_EQ(tightened, 1);  // the largest ratio only: no γ given
  EXPECT_FALSE(a.unresolved());
  // held to a γ below the true largest ratio, the resolved figure fails the certificate
  const L2Measurement low = measure_l2_gain(loose, 0.5 * b.max_ratio(), mo);
  EXPECT_FALSE(low.ok());
  EXPECT_FALSE(low.unresolved());
  EXPECT_NE(l2_measurement_text(low).find("ABOVE GAMMA: the certificate failed"), std::string::npos);
}

TEST(L2Resolution, AStiffLoopsSweepStopsAtTheGridInsteadOfRefusingTheCase) {
  // Kp 2e7 on the paper arm: 4 sqrt(Kp/mu) = 4.8e4 rad/s is beyond 40 samples a cycle on a grid of
  // 1e6 a period (2.25e4 rad/s at omega = 1), where the sweep asked the simulator for 1.9e6 samples
  // a period and the case was refused (exit 2); now the sweep stops at the grid and says so
  Case c = test::paper_case();
  c.gains.Kp.assign(3, 2e7);
  CaseSimulation cs = case_simulation(c);
  cs.loop.gains = c.gains;
  const L2Measurement m = measure_l2_gain(cs, 0);
  EXPECT_GT(m.sweep_top, 4.5e4);
  EXPECT_NEAR(m.sweep_cap, 0.9e6 / 40 * c.reference.omega, 1e-9 * m.sweep_cap);
  double top = 0;
  for (const L2Experiment& e : m.experiments) {
    EXPECT_EQ(e.status, "completed") << e.name;
    if (e.name.rfind("sine", 0) == 0) top = std::max(top, std::stod(e.name.substr(5)));
  }
  EXPECT_LE(top, m.sweep_cap * (1 + 1e-3));
  EXPECT_NE(l2_measurement_text(m).find("the sweep stops at"), std::string::npos);
}

// ---- the loop linearised on the reference: a second figure and the worst input direction ------

/// A one-joint plant with constant inertia 0.5 and no gravity, with its integrator and two
/// oscillators: the frozen-time figure is the exact H∞ norm of the closed form
/// G(s) = (s + α) / (I s² + Kd s + Kp + (s + α)(KI/s + Σ_k Q² s/(s² + (kω)²))).
TEST(L2Linearised, OneJointEqualsTheClosedFormsHInfinityNorm) {
  const std::string robot = test::private_temp("lin_one_joint") + ".json";
  write_file_atomic(robot, R"({"schema_version": 1, "name": "one", "convention": "standard-dh", "gravity": [0, 0, -9.81],
    "joints": [{"name": "j", "type": "revolute", "dh": {"d": 0, "a": 0, "alpha": 0, "offset": 0},
      "link": {"mass": 0, "com": [0, 0, 0], "inertia": {"xx": 0.25, "yy": 0.25, "zz": 0.5, "xy": 0, "yz": 0, "xz": 0}}}]})");
  json doc = {{"robot", robot},
              {"reference", {{"omega", 1.0}, {"a0", {0.2}}, {"harmonics", json::array()}}},
              {"gains", {{"alpha", 2.0}, {"Kp", 50}, {"Kd", 5}, {"kD1", 1e-9}, {"KI", 10}, {"Q", 3}, {"N", 2}}}};
  const Case c = case_from_json(doc, "<one-joint>");
  const CaseSimulation cs = case_simulation(c);
  const double I = 0.5, a = 2, Kp = 50, Kd = 5, KI = 10, Q = 3;
  auto G = [&](double nu) {
    const std::complex<double> s(0, nu);
    std::complex<double> h = KI / s;
    for (int k = 1; k <= 2; ++k) h += Q * Q * s / (s * s + double(k * k));
    return std::abs((s + a) / (I * s * s + Kd * s + Kp + (s + a) * h));
  };
  double dense = 0, at = 0;
  for (int k = 0; k <= 200000; ++k) {
    const double nu = 0.1 * std::pow(1000.0, k / 200000.0);
    if (G(nu) > dense) dense = G(nu), at = nu;
  }
  const LinearisedGain lin = linearised_l2_gain(cs.loop, 0.1, 100);
  EXPECT_GE(lin.hinf, dense * (1 - 1e-9));
  EXPECT_LE(lin.hinf, dense * (1 + 1e-6));
  EXPECT_NEAR(lin.frequency, at, 1e-3 * at);
  ASSERT_EQ(lin.direction.size(), 1u);
  EXPECT_NEAR(std::abs(lin.direction[0]), 1.0, 1e-12);
  // in coordinates x = q / s the figure is of S⁻¹ G S⁻¹ = G/s², the direction S⁻¹v
  json scaled = doc;
  scaled["coordinates"] = {{"scale", {2.0}}};
  const LinearisedGain lx = linearised_l2_gain(case_simulation(case_from_json(scaled, "<scaled>")).loop, 0.1, 100);
  EXPECT_NEAR(lx.hinf, lin.hinf / 4, 1e-9 * lin.hinf);
  EXPECT_NEAR(std::abs(lx.direction[0]), 0.5, 1e-12);
  std::remove(robot.c_str());
}

TEST(L2Linearised, TheWorstDirectionRaisesThePaperLoopsMeasuredRatioToTheLinearFigure) {
  // tune's paper-case gains: all joints in phase the sweep's largest ratio is 7.95e-3; along the
  // linearisation's worst direction at its frequency (46.5 rad/s) 8.41e-3, 2 % under the
  // frozen-time figure 8.58e-3
  Case c = test::paper_case();
  c.gains.alpha = 0.994568;
  c.gains.Kp.assign(3, 2803.7);
  c.gains.Kd.assign(3, 119.462);
  c.gains.kD1 = 16.0389;
  CaseSimulation cs = case_simulation(c);
  cs.loop.gains = c.gains;
  const L2Measurement m = measure_l2_gain(cs, 0);
  ASSERT_TRUE(m.linearised);
  double in_phase = 0, worst = 0;
  for (const L2Experiment& e : m.experiments) {
    if (e.name.rfind("sine", 0) == 0) in_phase = std::max(in_phase, e.ratio);
    if (e.name.rfind("worst direction", 0) == 0) worst = e.ratio;
  }
  EXPECT_GT(worst, 1.03 * in_phase);
  EXPECT_NEAR(worst, m.linearised->hinf, 0.05 * m.linearised->hinf);
  EXPECT_NEAR(m.linearised->frequency, 46.5, 1.0);
  EXPECT_EQ(m.max_ratio(), worst);
  const json j = l2_measurement_json(m);
  EXPECT_DOUBLE_EQ(j["linearised"]["hinf"].get<double>(), m.linearised->hinf);
}

// ---- the spot check of bounds files ---------------------------------------------------------

/// The quantity of each constant at q from central finite differences of M(q) and g(q) — not the
/// automatic differentiation constant_quantity_at uses — in the norm form and the paper's.
TEST(SpotCheck, ConstantQuantityAgreesWithFiniteDifferences) {
  for (const char* robot_file : {"robots/paper-3dof.json", "robots/ur5.urdf"}) {
    SCOPED_TRACE(robot_file);
    const Robot robot = load_robot(test::data_path(robot_file));
    const Model model = build_model(robot);
    DynamicsDerivatives<double> der(model);
    const int n = model.n;
    std::mt19937 rng(7);
    const std::vector<double> q = test::random_vector(rng, n, -M_PI, M_PI);
    Data data(n);
    auto M_at = [&](const std::vector<double>& x) { return mass_matrix(model, data, x.data()); };
    auto g_at = [&](const std::vector<double>& x) { return gravity_torque(model, data, x.data()); };
    const double h = 1e-5;
    // dg[i][k] = ∂g_i/∂q_k and dM[i][j][k] = ∂M_ij/∂q_k by central differences; dM's own
    // difference gives ∂²M for kc2
    std::vector<double> dg(n * n), dM(n * n * n);
    std::vector<std::vector<double>> dMk(n);  // ∂M/∂q_k (n×n, column-major as mass_matrix)
    for (int k = 0; k < n; ++k) {
      std::vector<double> a = q, b = q;
      a[k] += h;
      b[k] -= h;
      const std::vector<double> ga = g_at(a), gb = g_at(b);
      const std::vector<double> Ma = M_at(a), Mb = M_at(b);
      dMk[k].resize(n * n);
      for (int i = 0; i < n; ++i) dg[i * n + k] = (ga[i] - gb[i]) / (2 * h);
      for (int e = 0; e < n * n; ++e) dMk[k][e] = (Ma[e] - Mb[e]) / (2 * h);
    }
    double fro_dg = 0, max_dg = 0, fro_dM = 0, max_dM = 0, fro_c = 0, max_c = 0;
    for (double v : dg) fro_dg += v * v, max_dg = std::max(max_dg, std::fabs(v));
    for (int k = 0; k < n; ++k)
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
          const double v = dMk[k][i + n * j];
          fro_dM += v * v;
          max_dM = std::max(max_dM, std::fabs(v));
          // c_ijk = ½(∂M_kj/∂q_i + ∂M_ki/∂q_j − ∂M_ij/∂q_k), the Christoffel symbols
          const double c = 0.5 * (dMk[i][k + n * j] + dMk[j][k + n * i] - dMk[k][i + n * j]);
          fro_c += c * c;
          max_c = std::max(max_c, std::fabs(c));
        }
    const Coordinates joint;
    const double nn = n;
    EXPECT_NEAR(constant_quantity_at("kg", model, der, q, BoundForm::Norm, joint), std::sqrt(fro_dg), 1e-6 * std::sqrt(fro_dg));
    EXPECT_NEAR(constant_quantity_at("kg", model, der, q, BoundForm::Paper, joint), nn * max_dg, 1e-6 * nn * max_dg);
    EXPECT_NEAR(constant_quantity_at("kM", model, der, q, BoundForm::Norm, joint), std::sqrt(fro_dM), 1e-6 * std::sqrt(fro_dM));
    EXPECT_NEAR(constant_quantity_at("kM", model, der, q, BoundForm::Paper, joint), nn * nn * max_dM, 1e-6 * nn * nn * max_dM);
    EXPECT_NEAR(constant_quantity_at("kc1", model, der, q, BoundForm::Norm, joint), std::sqrt(fro_c), 1e-6 * std::sqrt(fro_c));
    EXPECT_NEAR(constant_quantity_at("kc1", model, der, q, BoundForm::Paper, joint), nn * nn * max_c, 1e-6 * nn * nn * max_c);
    // the eigenvalues of M(q) itself, and of S M S in coordinates
    const std::vector<double> Mq = M_at(q);
    Eigen::MatrixXd M = Eigen::Map<const Eigen::MatrixXd>(Mq.data(), n, n);
    Coordinates sc;
    sc.kind = CoordinatesKind::Explicit;
    for (int i = 0; i < n; ++i) sc.scale.push_back(0.5 + i);
    Eigen::MatrixXd SMS = M;
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) SMS(i, j) *= sc.s(i) * sc.s(j);
    const Eigen::VectorXd ev = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(SMS).eigenvalues();
    EXPECT_NEAR(constant_quantity_at("lambda_max_M", model, der, q, BoundForm::Norm, sc), ev(n - 1), 1e-12 * ev(n - 1));
    EXPECT_NEAR(constant_quantity_at("lambda_min_M", model, der, q, BoundForm::Norm, sc), ev(0), 1e-12 * ev(n - 1));
    // kg in coordinates: s_i s_k ∂g_i/∂q_k
    double fro_sg = 0;
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < n; ++k) fro_sg += std::pow(sc.s(i) * sc.s(k) * dg[i * n + k], 2);
    EXPECT_NEAR(constant_quantity_at("kg", model, der, q, BoundForm::Norm, sc), std::sqrt(fro_sg), 1e-6 * std::sqrt(fro_sg));
  }
}

/// A bounds file edited by hand: kM lowered with its `attained` (the file stays well-formed), or
/// an upper bound lowered below the robot's value at a checked posture, is refused at read,
/// naming the file and the constant; the bundled files pass.
TEST(SpotCheck, EditedBoundsFilesAreRefusedNamingTheConstant) {
  const fs::path dir = test::private_temp("spot_check");
  fs::create_directories(dir);
  for (const char* arm : {"paper", "ur5"}) {
    SCOPED_TRACE(arm);
    const std::string case_file = test::data_path(std::string("cases/") + arm + ".json");
    json c = json::parse(read_file(case_file));
    std::string bounds_file;
    if (c.contains("bounds")) {
      bounds_file = (fs::path(case_file).parent_path() / c["bounds"].get<std::string>()).string();
    } else {
      // the paper case computes its constants: write them with rcgain bounds first
      bounds_file = (dir / "paper-bounds.json").string();
      ASSERT_EQ(test::rcgain_cli("bounds --case " + case_file + " --quiet --json " + bounds_file, dir).code, 0);
    }
    const json b = json::parse(read_file(bounds_file));
    c["robot"] = (fs::path(case_file).parent_path() / c["robot"].get<std::string>()).string();
    if (c.contains("reference") && c["reference"].is_string())
      c["reference"] = (fs::path(case_file).parent_path() / c["reference"].get<std::string>()).string();
    const std::string edited_case = (dir / (std::string(arm) + "-case.json")).string();
    const std::string edited_bounds = (dir / (std::string(arm) + "-bounds.json")).string();
    c["bounds"] = edited_bounds;
    write_file_atomic(edited_case, c.dump());
    // the file as written passes
    write_file_atomic(edited_bounds, b.dump());
    EXPECT_NO_THROW(load_case(edited_case));
    // kM and its attained value halved together
    json e = b;
    const double kM = e["constants"]["kM"]["upper"].get<double>();
    e["constants"]["kM"]["upper"] = 0.5 * kM;
    e["constants"]["kM"]["attained"] = 0.5 * kM * (1 - 1e-4);
    write_file_atomic(edited_bounds, e.dump());
    try {
      load_case(edited_case);
      ADD_FAILURE() << "a halved kM was accepted";
    } catch (const InputError& err) {
      EXPECT_EQ(err.file(), edited_bounds);
      EXPECT_EQ(err.pointer(), "/constants/kM/attained");
    }
    // the at_q moved too, to q = 0: the attained value no longer matches there, or some checked
    // posture exceeds the halved bound
    e["constants"]["kM"]["at_q"] = std::vector<double>(e["constants"]["kM"]["at_q"].size(), 0.0);
    write_file_atomic(edited_bounds, e.dump());
    try {
      load_case(edited_case);
      ADD_FAILURE() << "a halved kM at q = 0 was accepted";
    } catch (const InputError& err) {
      EXPECT_EQ(err.pointer().rfind("/constants/kM/", 0), 0u) << err.pointer();
    }
    // the same file through --bounds
    const test::CliRun r = test::rcgain_cli("certify " + case_file + " --bounds " + edited_bounds, dir);
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find(edited_bounds + ": /constants/kM/"), std::string::npos) << r.err;
    EXPECT_EQ(r.out, "");
  }
  fs::remove_all(dir);
}

/// The postures are spread over the torus and the same on every call.
TEST(SpotCheck, PosturesAreFixedAndSpread) {
  const auto a = spot_check_postures(7), b = spot_check_postures(7);
  ASSERT_EQ(a.size(), static_cast<std::size_t>(kSpotCheckPostures));
  EXPECT_EQ(a, b);
  for (double x : a.front()) EXPECT_EQ(x, 0.0);
  for (int i = 0; i < 7; ++i) {
    double lo = 10, hi = -10;
    for (const auto& q : a) lo = std::min(lo, q[i]), hi = std::max(hi, q[i]);
    EXPECT_LE(lo, -1.0);  // every joint visits both halves of [−π, π]
    EXPECT_GE(hi, 1.0);
  }
}

}  // namespace
}  // namespace rcgain
