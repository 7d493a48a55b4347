// The γ contour grid (target: 500×500 ≤ 50 ms) and the main job (target ≤ 5 s); the simulator's
// benchmarks are in bench_simulate.cpp.
#include <benchmark/benchmark.h>

#include "rcgain/contour.hpp"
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
