// The γ–tracking-error front (pareto.hpp): the dominance filter on a hand-made set; the paper
// case's front (at least 8 certified, verified points, γ ascending and error descending, none
// dominated by any simulated candidate, the γ end no worse than any feasible grid point, errors
// re-measured from an independent run's samples); the command's files loadable by verify and
// the controller, and its bad options refused.
#include <algorithm>
#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "rcgain/controller.hpp"
#include "rcgain/io.hpp"
#include "rcgain/pareto.hpp"
#include "rcgain/case_simulation.hpp"
#include "rcgain/simulate.hpp"
#include "test_paper_case.hpp"
#include "test_util.hpp"

namespace rcgain {
namespace {

ParetoCandidate cand(double gamma, double error, bool feasible = true) {
  ParetoCandidate c;
  c.gamma = gamma;
  c.error = error;
  c.feasible = feasible;
  return c;
}

TEST(Pareto, NondominatedKeepsTheLowerLeftEnvelope) {
  // (γ, error): 0 and 2 and 4 form the front; 1 is dominated by 0, 3 by 2 (equal γ, larger
  // error), 5 is infeasible (it would dominate everything), 6 ties 4 exactly (neither dominates)
  const std::vector<ParetoCandidate> c{cand(1, 5), cand(1.5, 6), cand(2, 3), cand(2, 3.5), cand(4, 1), cand(0.5, 0.5, false), cand(4, 1)};
  const std::vector<std::size_t> front = nondominated(c);
  EXPECT_EQ(front, (std::vector<std::size_t>{0, 2, 4, 6}));
}

TEST(Pareto, PaperCaseFront) {
  const Case c = test::paper_case();
  ParetoOptions o;
  o.verify_agreement = false;  // the RK4 run and the L2 measurement are tune's, tested there
#ifdef RCGAIN_SANITIZED
  // the default front is 450 simulations, 500 s under the sanitizers: a small one there, with every
  // assertion on each point kept; the count and the spread are the Release build's to check
  o.points = 3;
  o.grid = 3;
  o.max_evals = 6;
  constexpr bool full = false;
#else
  constexpr bool full = true;
#endif
  const ParetoResult r = pareto(c, o);
  ASSERT_EQ(r.success, r.points.size() >= 8) << r.message;
  ASSERT_GE(r.points.size(), full ? 8u : 2u) << r.message;
  const CaseSimulation cs = case_simulation(c);
  const double tm = cs.torque_margin > 0 ? cs.torque_margin : 0.01;

  // the γ end is tune's point, or a simulated point at or below its γ from any COBYLA run (Ipopt's
  // minimum holds to its tolerance: a 1-ulp change in the simulator once put a cap run's point 4e-9
  // below it, and the sanitizers' short front one of the error-min run's); no feasible grid point
  // has a smaller γ (dense-ish sampling as a check on Ipopt)
  const ParetoPoint& first = r.points.front();
  EXPECT_EQ(first.role, "gamma-min") << first.candidate.origin;
  ASSERT_FALSE(r.caps.empty());
  EXPECT_LE(first.candidate.gamma, r.caps.front() * (1 + 1e-12)) << first.candidate.origin;
  for (const ParetoCandidate& p : r.candidates)
    if (p.feasible && p.origin == "grid") {
      EXPECT_GE(p.gamma, first.candidate.gamma * (1 - 1e-12));
    }
  EXPECT_EQ(r.points.back().role, "error-min");
  for (const ParetoPoint& p : r.points) EXPECT_TRUE(p.result.success) << p.role << ": " << p.result.message;

  for (std::size_t k = 0; k < r.points.size(); ++k) {
    const ParetoPoint& p = r.points[k];
    SCOPED_TRACE("point " + std::to_string(k + 1) + " (" + p.role + ")");
    ASSERT_TRUE(p.result.success) << p.result.message;
    ASSERT_TRUE(p.result.certificate.certified);
    ASSERT_TRUE(p.result.certificate.gamma);
    EXPECT_TRUE(short_of_margin(p.result.certificate, 0.01).empty());
    // the candidate's γ is the certificate's, and under its cap
    EXPECT_DOUBLE_EQ(*p.result.certificate.gamma, p.candidate.gamma);
    if (std::isfinite(p.gamma_cap)) {
      EXPECT_LE(p.candidate.gamma, p.gamma_cap * (1 + 1e-12));
    }
    // kD1 is the least (38) admits with the margin, and the gains are scalar
    EXPECT_NEAR(p.result.gains.kD1, 1.01 * p.candidate.alpha * p.result.certificate.design().kc1, 1e-12 * p.result.gains.kD1);
    // the verification's error is the candidate's: the same simulation, run again
    EXPECT_NEAR(p.error, p.candidate.error, 1e-12 * p.error);
    for (double f : p.torque_fraction) EXPECT_LE(f, 1 - tm + 1e-12);
    if (k > 0) {
      EXPECT_GT(p.candidate.gamma, r.points[k - 1].candidate.gamma);
      EXPECT_LT(p.error, r.points[k - 1].error);
    }
    // none of the simulated candidates dominates a point
    for (const ParetoCandidate& q : r.candidates) {
      if (!q.feasible) continue;
      EXPECT_FALSE(q.gamma <= p.candidate.gamma && q.error <= p.error && (q.gamma < p.candidate.gamma || q.error < p.error))
          << "dominated by (" << q.gamma << ", " << q.error << ") from " << q.origin;
    }
  }
  // a trade-off, not a point: the error end is at least 3x better than the γ end, which is at
  // least 20 % smaller in γ (measured: 4.8e-3 rad at γ 0.0145 against 7.8e-4 at 0.022)
  if (full) {
    EXPECT_LT(r.points.back().error * 3, first.error);
    EXPECT_LT(first.candidate.gamma * 1.2, r.points.back().candidate.gamma);
  }

  // the error of a middle point re-measured from the samples of a run of its own: the largest
  // |q_i − q_d,i| (q_d evaluated here) over the last complete period's samples, period p holding
  // samples p·S .. (p + 1)·S − 1 (S per period)
  const ParetoPoint& mid = r.points[r.points.size() / 2];
  ClosedLoop L = cs.loop;
  L.gains = mid.result.gains;
  SimulationOptions so = cs.options;
  so.controller = ControllerKind::RC;
  const SimulationResult run = simulate(L, cs.scenarios.front(), so);
  ASSERT_TRUE(run.ok());
  const std::size_t S = static_cast<std::size_t>(so.samples_per_period), periods = (run.t.size() - 1) / S;
  ASSERT_GE(periods, 2u);
  EXPECT_NEAR(run.t[(periods - 1) * S], (periods - 1) * c.reference.period(), 1e-9);
  const int n = c.robot.dof();
  double sampled = 0;
  std::vector<double> qr(n);
  for (std::size_t s = (periods - 1) * S; s < periods * S; ++s) {
    c.reference.eval(run.t[s], qr.data(), static_cast<double*>(nullptr), static_cast<double*>(nullptr));
    for (int i = 0; i < n; ++i) sampled = std::max(sampled, std::fabs(run.q[s][i] - qr[i]));
  }
  // the metric also maximises between the samples: at or above them, and close (measured 0.9 %)
  EXPECT_LE(sampled, mid.error * (1 + 1e-9));
  EXPECT_GE(sampled, 0.97 * mid.error);
}

TEST(Pareto, CommandWritesGainSetsVerifyAndTheControllerLoad) {
  namespace fs = std::filesystem;
  const fs::path dir = test::private_temp("pareto_cli");
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string out = (dir / "out").string();
  const test::CliRun run = test::rcgain_cli(
      "pareto " + test::data_path("cases/paper.json") + " --out " + out + " --points 2 --grid 3 --max-evals 6 --no-agreement --no-plots --quiet", dir);
  // fewer than 8 points with these options: written, exit 1 ("incomplete")
  ASSERT_TRUE(run.code == 0 || run.code == 1) << run.out << run.err;
  const nlohmann::json j = nlohmann::json::parse(read_file(out + "/pareto.json"));
  ASSERT_GE(j["points"].size(), 2u);
  EXPECT_EQ(j["status"], run.code == 0 ? "complete" : "incomplete");
  for (std::size_t k = 0; k < j["points"].size(); ++k) {
    char name[64];
    std::snprintf(name, sizeof name, "/pareto/point-%02zu.json", k + 1);
    const nlohmann::json g = nlohmann::json::parse(read_file(out + name));
    EXPECT_EQ(g, j["points"][k]["gain_set"]);
    EXPECT_EQ(g["status"], "certified");
  }
  const test::CliRun v = test::rcgain_cli("verify " + out + "/pareto/point-02.json --quiet", dir);
  EXPECT_EQ(v.code, 0) << v.out << v.err;
  const RepetitiveController rc = controller_from_file(out + "/pareto/point-02.json", 1e-3);
  EXPECT_DOUBLE_EQ(rc.gains().Kp[0], j["points"][1]["lambda_min_Kp"].get<double>());

  // bad options: exit 2, nothing written
  const std::string fresh = (dir / "fresh").string();
  for (const std::string bad : {"--points 1", "--grid 50", "--max-evals 2", "--threads -1", "--margin 2"}) {
    const test::CliRun b = test::rcgain_cli("pareto " + test::data_path("cases/paper.json") + " --out " + fresh + " " + bad, dir);
    EXPECT_EQ(b.code, 2) << bad << ": " << b.err;
    EXPECT_FALSE(fs::exists(fresh + "/pareto.json")) << bad;
  }
  const test::CliRun missing = test::rcgain_cli("pareto " + (dir / "nope.json").string() + " --out " + fresh, dir);
  EXPECT_EQ(missing.code, 2);
  EXPECT_NE(missing.err.find("nope.json"), std::string::npos) << missing.err;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace rcgain
