// The simulator: the paper case over 50 s under each controller and integrator, with
// exact and smoothed Coulomb friction, each against a tight Dormand–Prince run of the same model;
// the 7-joint Panda case over 30 s and its verification; the batch API's throughput.
// Targets: paper case ≤ 30 ms (500× a hand-written scipy loop, tools/scipy_baseline.py), smoothed
// friction ≤ 2× the exact cost at the same accuracy, Panda 30 s ≤ 0.3 s, Panda verify ≤ 5 s.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <map>
#include <tuple>
#include <vector>

#include "rcgain/batch.hpp"
#include "rcgain/case_simulation.hpp"
#include "rcgain/simulate.hpp"
#include "rcgain/verify.hpp"

namespace {

const rcgain::Case& load(const std::string& name) {
  static std::map<std::string, rcgain::Case> cases;
  auto it = cases.find(name);
  if (it == cases.end()) it = cases.emplace(name, rcgain::load_case(std::string(RCGAIN_DATA_DIR) + "/cases/" + name + ".json")).first;
  return it->second;
}

/// The same run on Dormand–Prince at rtol 1e-11 (1e-10 for the stiffer Panda): what accuracy is measured against.
const rcgain::SimulationResult& reference_run(const rcgain::CaseSimulation& cs, const rcgain::SimulationOptions& o, double rtol) {
  static std::map<std::tuple<int, double, double, int>, rcgain::SimulationResult> runs;
  const auto key = std::make_tuple(static_cast<int>(o.controller), o.friction_smoothing, o.t_end, cs.loop.plant_model.n);
  auto it = runs.find(key);
  if (it != runs.end()) return it->second;
  rcgain::SimulationOptions tight = o;
  tight.integrator = rcgain::Integrator::Dopri5;
  tight.rtol = rtol;
  tight.atol = rtol * 1e-2;
  return runs[key] = rcgain::simulate(cs.loop, cs.scenarios.front(), tight);
}

/// This machine is a shared VM whose wall times vary by up to 2× from run to run. Each simulation is
/// therefore timed as single runs, repeated, interleaved with the other benchmarks' repetitions
/// (tools/run-benchmarks.sh passes --benchmark_enable_random_interleaving), and reported by its
/// fastest repetition ("min"): every repetition computes the same deterministic trajectory, so the
/// fastest is the least disturbed measure of its cost, and interleaving keeps a slow spell of the
/// machine from landing on one benchmark of a compared pair (exact against smoothed friction).
template <int kRepetitions>
void fastest_of(benchmark::internal::Benchmark* b) {
  b->Iterations(1)
      ->Repetitions(kRepetitions)
      ->ComputeStatistics("min", [](const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); })
      ->ReportAggregatesOnly(true);
}

void counters(benchmark::State& st, const rcgain::SimulationResult& r, const rcgain::SimulationResult& ref, double t_end) {
  st.counters["steps"] = r.steps;
  st.counters["rejected"] = r.rejected;
  st.counters["events"] = r.events;
  st.counters["simulated_seconds"] = t_end;  // the report's real-time factor: this over the reported time
  st.counters["max_q_error"] = rcgain::max_position_difference(r, ref);
  st.counters["completed"] = r.ok();
}

/// Args: controller (0 RC, 1 PID), integrator (1 dopri5, 2 Rosenbrock–W), friction smoothing
/// (0: the exact sign, 1: tanh(q̇/ε) with ε = 1e-3 rad/s), at the case's rtol 1e-6, atol 1e-8.
void BM_simulate_paper_case(benchmark::State& st) {
  rcgain::CaseSimulation cs = rcgain::case_simulation(load("paper"));
  cs.options.controller = static_cast<rcgain::ControllerKind>(st.range(0));
  cs.options.integrator = static_cast<rcgain::Integrator>(st.range(1));
  cs.options.friction_smoothing = st.range(2) ? 1e-3 : 0.0;
  rcgain::SimulationResult r;
  for (auto _ : st) r = rcgain::simulate(cs.loop, cs.scenarios.front(), cs.options);
  counters(st, r, reference_run(cs, cs.options, 1e-11), cs.options.t_end);
}
BENCHMARK(BM_simulate_paper_case)
    ->ArgsProduct({{0, 1}, {1, 2}, {0, 1}})
    ->ArgNames({"controller", "integrator", "smoothed"})
    ->Unit(benchmark::kMillisecond)
    ->Apply(fastest_of<7>);

/// The step-count target at the same accuracy: the smoothed law's rtol halved from the case's until its
/// error is within 10 % of the exact law's at the case's rtol (the steep tanh band costs accuracy at a
/// given rtol), found before the timing; the rtol used is a counter.
void BM_simulate_paper_smoothed_at_exact_accuracy(benchmark::State& st) {
  rcgain::CaseSimulation cs = rcgain::case_simulation(load("paper"));
  const rcgain::SimulationResult exact = rcgain::simulate(cs.loop, cs.scenarios.front(), cs.options);
  const double e_exact = rcgain::max_position_difference(exact, reference_run(cs, cs.options, 1e-11));
  cs.options.friction_smoothing = 1e-3;
  const rcgain::SimulationResult& ref = reference_run(cs, cs.options, 1e-11);
  for (int halvings = 0; halvings < 6; ++halvings, cs.options.rtol /= 2)
    if (rcgain::max_position_difference(rcgain::simulate(cs.loop, cs.scenarios.front(), cs.options), ref) < 1.1 * e_exact)
      break;
  rcgain::SimulationResult r;
  for (auto _ : st) r = rcgain::simulate(cs.loop, cs.scenarios.front(), cs.options);
  counters(st, r, ref, cs.options.t_end);
  st.counters["rtol"] = cs.options.rtol;
}
BENCHMARK(BM_simulate_paper_smoothed_at_exact_accuracy)->Unit(benchmark::kMillisecond)->Apply(fastest_of<7>);

/// The Panda case's gains over 30 s from rest, the controller continuous (the theorem's loop: its
/// gains do not hold at the case's 1 kHz, verify says so), the case's integrator and tolerances.
void BM_simulate_panda_30s(benchmark::State& st) {
  rcgain::CaseSimulation cs = rcgain::case_simulation(load("panda"));
  cs.options.control_rate = 0;
  cs.options.t_end = 30;
  rcgain::SimulationResult r;
  for (auto _ : st) r = rcgain::simulate(cs.loop, cs.scenarios.front(), cs.options);
  counters(st, r, reference_run(cs, cs.options, 1e-10), 30);
}
BENCHMARK(BM_simulate_panda_30s)->Unit(benchmark::kMillisecond)->Apply(fastest_of<7>);

/// verify on every scenario of the case with the RK4 / Dormand–Prince cross-check (continuous controller).
void BM_verify(benchmark::State& st, const std::string& name) {
  const rcgain::Case& c = load(name);
  rcgain::VerifyOptions vo;
  vo.control_rate = 0;
  rcgain::VerifyReport rep;
  for (auto _ : st) rep = rcgain::verify(c, c.gains, vo);
  st.counters["scenarios"] = rep.scenarios.size();
  double diff = 0;
  int checked = 0;
  for (const auto& s : rep.scenarios) {
    checked += s.agreement_checked;
    diff = std::max(diff, s.integrator_difference);
  }
  st.counters["agreement_checked"] = checked;
  st.counters["max_difference"] = diff;
}
BENCHMARK_CAPTURE(BM_verify, panda, std::string("panda"))->Unit(benchmark::kMillisecond)->UseRealTime()->Apply(fastest_of<3>);
BENCHMARK_CAPTURE(BM_verify, paper, std::string("paper"))->Unit(benchmark::kMillisecond)->UseRealTime()->Apply(fastest_of<3>);

/// simulate_batch: 16 gain sets (Kp 600 … 2400) of the paper case, 50 s each; arg: threads (0: all).
void BM_batch_paper_case(benchmark::State& st) {
  rcgain::CaseSimulation cs = rcgain::case_simulation(load("paper"));
  std::vector<rcgain::BatchJob> jobs;
  for (int k = 0; k < 16; ++k) {
    rcgain::Gains g = cs.loop.gains;
    g.Kp.assign(3, 600 + 120 * k);
    jobs.push_back({g, cs.scenarios.front(), std::nullopt});
  }
  rcgain::BatchOptions bo;
  bo.threads = static_cast<int>(st.range(0));
  std::vector<rcgain::SimulationResult> runs;
  for (auto _ : st) runs = rcgain::simulate_batch(cs.loop, jobs, cs.options, bo);
  int ok = 0;
  for (const auto& r : runs) ok += r.ok();
  st.counters["completed"] = ok;
  st.counters["threads"] = rcgain::batch_threads(bo.threads, jobs.size());
  st.counters["simulations_per_second"] = benchmark::Counter(static_cast<double>(jobs.size()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_batch_paper_case)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->Iterations(2)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
