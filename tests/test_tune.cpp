// Tuning: the paper's design problem by both solvers, the smooth problem's agreement, the main
// job on the paper case (certified, verified, no worse than a grid search), and a clean failure
// on impossible torque limits.
#include <cmath>
#include <cstdlib>
#include <filesystem>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <sys/wait.h>

#include "rcgain/io.hpp"
#include "rcgain/case_simulation.hpp"
#include "rcgain/simulate.hpp"
#include "rcgain/tune.hpp"
#include "test_paper_case.hpp"

namespace rcgain {
namespace {

using test::paper_case;

DesignScalars reported_design() { return certify(paper_case(), test::reported()).design(); }

TEST(Tune, PaperDesignProblemByBothSolvers) {
  // Kp = 1200, γ ≤ 0.04, minimise λm{Kd} with the reported constants (margin 0 as in the paper)
  DesignScalars d = reported_design();
  for (const char* solver : {"ipopt", "nlopt"}) {
    SolverSummary s = minimize_kd(d, 1200, 0.04, 0.0, GainBox{}, solver);
    ASSERT_TRUE(s.success) << solver << ": " << s.status;
    EXPECT_NEAR(s.x[0], 2.4603, 1e-3 * 2.4603) << solver;
    EXPECT_NEAR(s.x[1], 983.31, 1e-3 * 983.31) << solver;
    EXPECT_GT(s.iterations, 0);
  }
}

// A target every gain set meets (1e300) leaves only (40): the least λm{Kd} is min over α of
// r40(α, 1200), found here by a dense scan; the γ constraint's scale must not break the solver.
TEST(Tune, DesignForAHugeTargetIsTheLeastKdOfCondition40) {
  DesignScalars d = reported_design();
  double best = INFINITY;
  for (int k = 0; k <= 200000; ++k) best = std::min(best, condition40_rhs(d, 0.05 + (20 - 0.05) * k / 200000.0, 1200));
  for (const char* solver : {"ipopt", "nlopt"})
    for (double target : {1e300, 1e10}) {
      SolverSummary s = minimize_kd(d, 1200, target, 0.0, GainBox{}, solver);
      ASSERT_TRUE(s.success) << solver << " " << target << ": " << s.status;
      EXPECT_NEAR(s.x[1], best, 1e-5 * best) << solver << " " << target;
    }
}

TEST(Tune, SmoothProblemSolversAgree) {
  DesignScalars d = reported_design();
  GainBox box;
  box.kp_hi = 3000;
  box.kd_hi = 1500;
  SolverSummary a = minimize_gamma(d, box, 0.01, {}, "ipopt", false, 3);
  SolverSummary b = minimize_gamma(d, box, 0.01, {}, "nlopt", false, 3);
  ASSERT_TRUE(a.success) << a.status;
  ASSERT_TRUE(b.success) << b.status;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(a.x[i], b.x[i], 1e-6 * std::fabs(a.x[i])) << i;
  // γ has no interior minimum in λm{Kp}, λm{Kd}: both at their upper bounds, α interior
  EXPECT_NEAR(a.x[1], 3000, 1e-6 * 3000);
  EXPECT_NEAR(a.x[2], 1500, 1e-6 * 1500);
  EXPECT_GT(a.x[0], box.alpha_lo);
  // and α is the minimiser of γ along that edge: a scan finds nothing better
  double ga = l2_gain(d, a.x[0], 3000, 1500).gamma;
  for (int k = 1; k < 2000; ++k) {
    double al = 3.1 * k / 2000;
    if (!(200 > al * d.kc1)) continue;
    L2Gain g = l2_gain(d, al, 3000, 1500);
    if (g.valid) {
      EXPECT_GE(g.gamma, ga * (1 - 1e-9)) << al;
    }
  }
}

class MainJob : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    TuneOptions o;
    result = new TuneResult(tune(paper_case(), o));
  }
  static void TearDownTestSuite() { delete result; }
  static TuneResult* result;
};
TuneResult* MainJob::result = nullptr;

/// γ of the unconstrained-box main job, for comparisons (computed once).
const double* MainJobGamma() {
  static double g = [] {
    TuneOptions o;
    o.verify_agreement = false;
    TuneResult r = tune(paper_case(), o);
    return r.certificate.gamma ? *r.certificate.gamma : 0.0;
  }();
  return &g;
}

TEST_F(MainJob, CertifiedWithTheRequestedMarginsAndVerified) {
  const TuneResult& r = *result;
  ASSERT_TRUE(r.success) << r.message;
  EXPECT_TRUE(r.certificate.certified);
  for (const auto& cd : r.certificate.conditions)
    if (cd.id != "52pd") {
      EXPECT_GE(cd.ratio(), 1.01 * (1 - 1e-9)) << cd.id;
    }
  ASSERT_TRUE(r.verification.has_value());
  EXPECT_TRUE(r.verification->pass());
  for (std::size_t i = 0; i < r.peak_torque.size(); ++i) EXPECT_LE(r.peak_torque[i], 0.99 * r.torque_limits[i]) << i;
  // certified constants allow a smaller γ than the paper's design at the same limits
  EXPECT_LT(*r.certificate.gamma, 0.040033);
}

TEST_F(MainJob, NoFeasibleGridPointHasASmallerGamma) {
  const TuneResult& r = *result;
  ASSERT_TRUE(r.success);
  Case c = paper_case();
  CaseSimulation cs = case_simulation(c);
  const DesignScalars d = r.certificate.design();
  const double g_opt = *r.certificate.gamma;
  int feasible = 0;
  const GainScalars best = r.certificate.gains;
  for (double fa : {0.3, 0.6, 1.0, 1.5, 2.5})
    for (double fp : {0.25, 0.5, 1.0, 1.5, 2.0})
      for (double fd : {0.5, 0.8, 1.0, 1.2, 2.0}) {
        double a = best.alpha * fa, kp = best.kp * fp, kd = best.kd * fd;
        Certificate cert = certify_gains(r.certificate.constants, {a, kp, kd, 1.01 * a * d.kc1}, ConstantsSource::Certified);
        bool margins = cert.certified;
        for (const auto& cd : cert.conditions)
          if (cd.id != "52pd" && cd.ratio() < 1.01) margins = false;
        if (!margins || *cert.gamma >= g_opt) continue;  // only a better certified point matters
        Gains g = c.gains;
        g.alpha = a;
        g.Kp.assign(3, kp);
        g.Kd.assign(3, kd);
        g.kD1 = 1.01 * a * d.kc1;
        ClosedLoop L = cs.loop;
        L.gains = g;
        SimulationResult s = simulate(L, cs.scenarios.front(), cs.options);
        bool ok = s.ok();
        for (int i = 0; i < 3; ++i) ok = ok && s.peak_torque[i] <= 0.99 * cs.loop.torque_limits[i];
        feasible += ok;
        EXPECT_FALSE(ok) << "grid point alpha " << a << " Kp " << kp << " Kd " << kd << " has gamma " << *cert.gamma
                         << " < " << g_opt << " within the limits";
      }
  RecordProperty("better_certified_points_that_meet_the_limits", feasible);
}

int run(const std::string& args) {
  int status = std::system((std::string(RCGAIN_CLI) + " " + args + " >/dev/null 2>&1").c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(TuneCli, ImpossibleTorqueLimitsFailCleanly) {
  namespace fs = std::filesystem;
  fs::path dir = fs::path(test::private_temp("rcgain_tune_infeasible"));
  fs::create_directories(dir);
  nlohmann::json robot = nlohmann::json::parse(read_file(test::data_path("robots/paper-3dof.json")));
  for (auto& j : robot["joints"]) j["torque_limit"] = 1.0;
  write_file_atomic((dir / "weak.json").string(), robot.dump());
  nlohmann::json c = nlohmann::json::parse(read_file(test::data_path("cases/paper.json")));
  c["robot"] = (dir / "weak.json").string();
  write_file_atomic((dir / "case.json").string(), c.dump());
  fs::path out = dir / "out";
  fs::remove_all(out);
  const std::string bounds = (dir / "bounds.json").string();
  ASSERT_EQ(run("bounds --case " + (dir / "case.json").string() + " --quiet --json " + bounds), 0);
  EXPECT_EQ(run("tune " + (dir / "case.json").string() + " --bounds " + bounds + " --no-plots --out " + out.string()), 1);
  EXPECT_FALSE(fs::exists(out / "certified_gains.json"));
  // the closest attempt names the constants it was certified on, and its verification says it is
  // not certified ((40) fails at the torque-limited gains)
  const nlohmann::json a = nlohmann::json::parse(read_file((out / "closest_attempt.json").string()));
  EXPECT_EQ(a["status"], "failed");
  EXPECT_EQ(a["certificate"]["bounds"]["file"], bounds);
  EXPECT_FALSE(a["verification"]["pass"].get<bool>());
  EXPECT_FALSE(a["verification"]["certification"]["certified"].get<bool>());
  EXPECT_EQ(a["verification"]["certification"]["failing"].get<std::string>().rfind("(40) fails", 0), 0u);
  EXPECT_TRUE(a["verification"]["scenarios"][0]["pass"].is_boolean());
  EXPECT_FALSE(a["verification"]["scenarios"][0]["pass"].get<bool>());
}

TEST(TuneCli, WritesAValidGainSet) {
  // The paper's design started on the trajectory (q̇(0) = q̇_d(0)) stays within the limits; from
  // rest its initial velocity error needs 777 N m on joint 1 (see the reproduction report).
  namespace fs = std::filesystem;
  fs::path dir = fs::path(test::private_temp("rcgain_tune_paper_form"));
  fs::create_directories(dir);
  nlohmann::json c = nlohmann::json::parse(read_file(test::data_path("cases/paper.json")));
  c["robot"] = test::data_path("robots/paper-3dof.json");
  c["simulation"]["scenarios"] = {{{"name", "moving"}, {"initial", "moving"}}};
  write_file_atomic((dir / "case.json").string(), c.dump());
  fs::path out = dir / "out";
  fs::remove_all(out);
  ASSERT_EQ(run("tune " + (dir / "case.json").string() + " --target-gamma 0.04 --kp 1200 --constants reported --no-plots --out " +
                out.string()),
            0);
  nlohmann::json j = nlohmann::json::parse(read_file((out / "certified_gains.json").string()));
  EXPECT_TRUE(j["certificate"]["certified"].get<bool>());
  EXPECT_NEAR(j["gains"]["alpha"].get<double>(), 2.4603, 3e-3);
  EXPECT_TRUE(j["verification"].contains("pass"));
  EXPECT_EQ(j["solver"]["name"].get<std::string>(), "ipopt");
  // verify certifies it again on the constants its certificate names (the case's reported ones)
  const std::string v = (dir / "verify.json").string();
  EXPECT_EQ(run("verify " + (out / "certified_gains.json").string() + " --no-agreement --no-l2 --quiet --json " + v), 0);
  const nlohmann::json vj = nlohmann::json::parse(read_file(v));
  EXPECT_EQ(vj["certification"]["constants"], "the case's reported constants");
  EXPECT_EQ(vj["certification"]["gamma"].get<double>(), j["certificate"]["gamma"].get<double>());
}

TEST(Tune, CaseBoundsAreHonoured) {
  Case c = paper_case();
  c.tuning_bounds.Kp = std::array<double, 2>{0.0, 1500.0};
  c.tuning_bounds.Kd = std::array<double, 2>{1.0, 100.0};
  TuneOptions o;
  o.verify_agreement = false;
  TuneResult r = tune(c, o);
  ASSERT_TRUE(r.success) << r.message;
  EXPECT_LE(r.gains.lambda_min_Kp(), 1500 * (1 + 1e-12));
  EXPECT_LE(r.gains.lambda_min_Kd(), 100 * (1 + 1e-12));
  EXPECT_GT(*r.certificate.gamma, *MainJobGamma());
}

}  // namespace
}  // namespace rcgain

namespace rcgain {
namespace {

TEST(Tune, DerivativeFreeNloptOnTheSimulatedProblem) {
  TuneOptions o;
  o.solver = "nlopt";
  o.verify_agreement = false;
  TuneResult r = tune(test::paper_case(), o);
  ASSERT_TRUE(r.success) << r.message;
  EXPECT_EQ(r.solver.solver, "nlopt-cobyla");
  for (std::size_t i = 0; i < r.peak_torque.size(); ++i) EXPECT_LE(r.peak_torque[i], 0.99 * r.torque_limits[i] * (1 + 1e-9));
  // COBYLA on the simulated constraint lands within 2 % of the cutting-plane result
  EXPECT_NEAR(*r.certificate.gamma, *MainJobGamma(), 0.02 * *MainJobGamma());
}

}  // namespace
}  // namespace rcgain
