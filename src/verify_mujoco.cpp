// verify --plant mujoco: every scenario run in MuJoCo (mujoco_plant.hpp) and in rcgain's own
// simulator with the same controller at the same rate; the verdict is read from MuJoCo's run, the
// distance between the two trajectories is reported beside it.
#include <algorithm>
#include <cmath>
#include <future>
#include <limits>
#include <string>

#include "rcgain/batch.hpp"
#include "rcgain/verify.hpp"

namespace rcgain {

namespace {

std::vector<double> period_errors(const SimulationResult& r) {
  std::vector<double> e;
  for (const PeriodMetrics& p : r.periods) e.push_back(p.max_error);
  return e;
}

/// max |a − b| over the samples of two runs, where and when; +∞ when their samples differ.
void distance(const SimulationResult& a, const SimulationResult& b, PlantComparison& pc) {
  if (a.q.size() != b.q.size() || a.q.empty()) {
    pc.distance = std::numeric_limits<double>::infinity();
    return;
  }
  pc.distance = 0;
  const std::size_t S = a.q.size(), stride = (S + PlantComparison::kTracePoints - 1) / PlantComparison::kTracePoints;
  for (std::size_t s = 0; s < S; ++s) {
    double here = 0, ea = 0, eb = 0;
    for (std::size_t i = 0; i < a.q[s].size(); ++i) {
      const double d = std::fabs(a.q[s][i] - b.q[s][i]);
      here = std::max(here, d);
      ea += a.error[s][i] * a.error[s][i];
      eb += b.error[s][i] * b.error[s][i];
      if (d > pc.distance) {
        pc.distance = d;
        pc.distance_time = a.t[s];
        pc.distance_joint = static_cast<int>(i);
      }
    }
    if (s % stride == 0 || s + 1 == S) {
      pc.trace_t.push_back(a.t[s]);
      pc.trace_mujoco_error.push_back(std::sqrt(ea));
      pc.trace_rcgain_error.push_back(std::sqrt(eb));
      pc.trace_difference.push_back(here);
    }
  }
}

}  // namespace

void verify_in_mujoco(const CaseSimulation& cs, const VerifyOptions& vo, double margin, VerifyReport& rep) {
  SimulationOptions o = cs.options;
  o.controller = ControllerKind::RC;
  o.keep_samples = true;  // the two trajectories are compared sample by sample
  CaseSimulation mj = cs;
  mj.options = o;
  VerifyReport::MujocoSetup setup;
  setup.version = mujoco_version();
  setup.integrator = vo.mujoco.integrator;
  double rate = 0;
  mujoco_timing(o, vo.mujoco, &rate, &setup.timestep, &setup.substeps);
  // MuJoCo's runs on their own threads (each has its own model and data) while rcgain's runs
  // take the batch's
  std::vector<std::future<MujocoRun>> mujoco_runs;
  for (const Scenario& sc : cs.scenarios)
    mujoco_runs.push_back(std::async(std::launch::async, [&mj, &vo, sc] {
      return simulate_mujoco(mj, sc, vo.mujoco);
    }));
  std::vector<BatchJob> jobs;
  for (const Scenario& sc : cs.scenarios) jobs.push_back({std::nullopt, sc, o});
  BatchOptions keep;
  keep.keep_samples = true;
  const std::vector<SimulationResult> own = simulate_batch(cs.loop, jobs, o, keep);
  for (std::size_t k = 0; k < cs.scenarios.size(); ++k) {
    const MujocoRun run = mujoco_runs[k].get();
    if (k == 0) {
      setup.source = run.source;
      if (o.friction == FrictionMode::On && o.friction_smoothing > 0)
        setup.source.notes.push_back("the case's friction smoothing (tanh(qd/" + std::to_string(o.friction_smoothing) +
                                     ")) does not apply: MuJoCo's frictionloss is its own law");
    }
    const SimulationResult& r = run.result;
    ScenarioVerdict v = scenario_verdict(cs.scenarios[k], r, cs, margin);
    // rcgain's RK4 / Dormand–Prince agreement is about rcgain's integrators: the comparison with
    // rcgain's run takes its place, reported, not a criterion (the models' friction differs)
    v.agreement_ok = r.ok();
    v.agreement_checked = false;
    PlantComparison pc;
    const SimulationResult& mine = own[k];
    distance(r, mine, pc);
    pc.rcgain_status = mine.status;
    pc.rcgain_error_measured = mine.errors_measured();
    if (pc.rcgain_error_measured) {
      pc.rcgain_first_error = mine.periods.front().max_error;
      pc.rcgain_final_error = mine.final_period_max_error;
    }
    pc.rcgain_peak_torque = mine.peak_torque;
    pc.mujoco_period_errors = period_errors(r);
    pc.rcgain_period_errors = period_errors(mine);
    pc.mujoco_wall_seconds = r.wall_seconds;
    pc.rcgain_wall_seconds = mine.wall_seconds;
    pc.mujoco_steps = r.steps;
    v.mujoco = pc;
    rep.scenarios.push_back(v);
  }
  rep.mujoco = setup;
}

}  // namespace rcgain
