// simulate_batch (batch.hpp): the same numbers as one simulate() per run, in job order, on any
// number of threads; metrics-only runs keep the same metrics; errors come back as InputError.
#include <gtest/gtest.h>

#include "rcgain/case_simulation.hpp"
#include "rcgain/batch.hpp"
#include "rcgain/error.hpp"
#include "test_paper_case.hpp"

namespace rcgain {
namespace {

struct PaperBatch {
  CaseSimulation cs = case_simulation(test::paper_case());
  std::vector<BatchJob> jobs;
  PaperBatch() {
    cs.options.t_end = 2 * cs.loop.reference.period();  // two periods: metrics for both
    const Scenario rest = cs.scenarios.front();
    const Scenario moving = scenario_state("moving", "moving", cs.loop.reference);
    for (double kp : {600.0, 1200.0, 2400.0})
      for (const Scenario& sc : {rest, moving}) {
        Gains g = cs.loop.gains;
        g.Kp.assign(3, kp);
        jobs.push_back({g, sc, std::nullopt});
      }
    SimulationOptions pid = cs.options;
    pid.controller = ControllerKind::PID;
    jobs.push_back({std::nullopt, rest, pid});  // options replaced for one job
  }
  SimulationResult alone(const BatchJob& j) const {
    ClosedLoop l = cs.loop;
    if (j.gains) l.gains = *j.gains;
    return simulate(l, j.scenario, j.options ? *j.options : cs.options);
  }
};

void expect_same_metrics(const SimulationResult& a, const SimulationResult& b) {
  EXPECT_EQ(a.status, b.status);
  EXPECT_EQ(a.steps, b.steps);
  EXPECT_EQ(a.rejected, b.rejected);
  EXPECT_EQ(a.events, b.events);
  EXPECT_EQ(a.final_period_max_error, b.final_period_max_error);  // bitwise: the same arithmetic
  EXPECT_EQ(a.convergence_rate, b.convergence_rate);
  EXPECT_EQ(a.peak_torque, b.peak_torque);
  EXPECT_EQ(a.saturation_fraction, b.saturation_fraction);
  ASSERT_EQ(a.periods.size(), b.periods.size());
  for (std::size_t p = 0; p < a.periods.size(); ++p) {
    EXPECT_EQ(a.periods[p].max_error, b.periods[p].max_error);
    EXPECT_EQ(a.periods[p].rms_error, b.periods[p].rms_error);
    EXPECT_EQ(a.periods[p].rms_per_joint, b.periods[p].rms_per_joint);
  }
}

TEST(Batch, EveryRunMatchesItsOwnSimulationInJobOrder) {
  PaperBatch p;
  BatchOptions two;
  two.threads = 2;
  const auto runs = simulate_batch(p.cs.loop, p.jobs, p.cs.options, two);
  ASSERT_EQ(runs.size(), p.jobs.size());
  for (std::size_t j = 0; j < runs.size(); ++j) {
    SCOPED_TRACE(j);
    const SimulationResult solo = p.alone(p.jobs[j]);
    ASSERT_TRUE(solo.ok()) << solo.message;
    expect_same_metrics(runs[j], solo);
    EXPECT_TRUE(runs[j].t.empty());  // metrics only by default
    EXPECT_EQ(solo.t.size(), 2001u);
  }
  // the runs differ from each other (Kp: 600 converges slower than 2400), so order is tested
  EXPECT_GT(runs[0].final_period_max_error, runs[4].final_period_max_error);
  EXPECT_NE(runs[6].final_period_max_error, runs[0].final_period_max_error);  // the PID job
}

TEST(Batch, ThreadCountDoesNotChangeANumber) {
  PaperBatch p;
  BatchOptions one, many;
  one.threads = 1;
  many.threads = 5;  // more threads than cores
  many.keep_samples = true;
  const auto a = simulate_batch(p.cs.loop, p.jobs, p.cs.options, one);
  const auto b = simulate_batch(p.cs.loop, p.jobs, p.cs.options, many);
  for (std::size_t j = 0; j < a.size(); ++j) expect_same_metrics(a[j], b[j]);
  ASSERT_EQ(b[3].t.size(), 2001u);
  EXPECT_EQ(b[3].q, p.alone(p.jobs[3]).q);  // kept samples too
}

TEST(Batch, RefusesThreadCountsAndPassesInputErrorsOn) {
  PaperBatch p;
  for (int bad : {-1, BatchOptions::kMaxThreads + 1}) {
    BatchOptions o;
    o.threads = bad;
    EXPECT_THROW(simulate_batch(p.cs.loop, p.jobs, p.cs.options, o), InputError) << bad;
  }
  SimulationOptions broken = p.cs.options;
  broken.t_end = -1;
  p.jobs[2].options = broken;
  try {
    simulate_batch(p.cs.loop, p.jobs, p.cs.options);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("t_end"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(simulate_batch(p.cs.loop, {}, p.cs.options).empty());
}

}  // namespace
}  // namespace rcgain
