// The γ contour grid (target: 500×500 ≤ 50 ms), the paper-case simulation (target ≥ 500×
// faster than real time: 50 s in ≤ 0.1 s) and the main job (target ≤ 5 s).
#include <benchmark/benchmark.h>

#include <map>

#include "rcgain/contour.hpp"
#include "rcgain/simulate.hpp"
#include "rcgain/tune.hpp"

namespace {

const rcgain::Case& paper() {
  static rcgain::Case c = rcgain::load_case(std::string(RCGAIN_DATA_DIR) + "/cases/paper.json");
  return c;
}

void BM_contour_500x500(benchmark::State& st) {
  rcgain::DesignScalars d{915.52, 62.61, 63.86, 28.17};
  rcgain::GainScalars g{2.47, 1200, 982.98, 200};
  rcgain::GridAxis a{0.5, 4, 500}, k{700, 1400, 500};
  for (auto _ : st) {
    rcgain::ContourGrid grid = rcgain::gamma_grid(d, g, a, k);
    benchmark::DoNotOptimize(grid.gamma.data());
  }
}
BENCHMARK(BM_contour_500x500)->Unit(benchmark::kMillisecond);

/// The paper case's RC run on a tight Dormand–Prince (rtol 1e-11): what accuracy is measured against.
const rcgain::SimulationResult& reference_run(rcgain::ControllerKind k) {
  static std::map<int, rcgain::SimulationResult> runs;
  auto it = runs.find(static_cast<int>(k));
  if (it != runs.end()) return it->second;
  rcgain::CaseSimulation cs = rcgain::case_simulation(paper());
  cs.options.controller = k;
  cs.options.integrator = rcgain::Integrator::Dopri5;
  cs.options.rtol = 1e-11;
  cs.options.atol = 1e-13;
  return runs[static_cast<int>(k)] = rcgain::simulate(cs.loop, cs.scenarios.front(), cs.options);
}

/// Args: controller (0 RC, 1 PID), integrator (1 dopri5, 2 Rosenbrock–W), both at the case's
/// rtol 1e-6, atol 1e-8. Counter max_q_error: max |q_i − q_i,ref| over the 50 s metric grid.
void BM_simulate_paper_case(benchmark::State& st) {
  rcgain::CaseSimulation cs = rcgain::case_simulation(paper());
  cs.options.controller = static_cast<rcgain::ControllerKind>(st.range(0));
  cs.options.integrator = static_cast<rcgain::Integrator>(st.range(1));
  rcgain::SimulationResult r;
  for (auto _ : st) r = rcgain::simulate(cs.loop, cs.scenarios.front(), cs.options);
  const rcgain::SimulationResult& ref = reference_run(cs.options.controller);
  st.counters["steps"] = r.steps;
  st.counters["rejected"] = r.rejected;
  st.counters["events"] = r.events;
  st.counters["realtime_factor"] = 50.0 / r.wall_seconds;
  st.counters["max_q_error"] = rcgain::max_position_difference(r, ref);
}
BENCHMARK(BM_simulate_paper_case)
    ->ArgsProduct({{0, 1}, {1, 2}})
    ->ArgNames({"controller", "integrator"})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(5);

void BM_tune_main_job(benchmark::State& st) {
  rcgain::TuneResult r;
  for (auto _ : st) r = rcgain::tune(paper(), rcgain::TuneOptions{});
  st.counters["gamma"] = r.certificate.gamma ? *r.certificate.gamma : 0;
  st.counters["outer_iterations"] = r.outer_iterations;
  st.counters["success"] = r.success;
}
BENCHMARK(BM_tune_main_job)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
