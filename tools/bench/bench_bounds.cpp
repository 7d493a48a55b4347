// Certified bound constants: the paper arm at 1e-6 (target ≤ 50 ms), the growth with the
// tolerance, and puma560 at 1e-3 (target ≤ 60 s; gap reached). The growth with n (random robots of
// the tests' generator) and the 6- and 7-joint arms are tools/bench/bounds_growth.sh's: one process
// per run, so that each peak memory is its own.
#include <algorithm>
#include <cmath>

#include <benchmark/benchmark.h>

#include "rcgain/bounds.hpp"

namespace {

rcgain::Robot load(const char* rel) { return rcgain::load_robot(std::string(RCGAIN_DATA_DIR) + "/" + rel); }

void report(benchmark::State& st, const rcgain::BoundsReport& r) {
  double gap = 0;
  for (const auto& c : r.constants) {
    gap = std::max(gap, c.gap);
    st.counters["gap_" + c.name] = c.gap;
    st.counters["s_" + c.name] = c.seconds;
  }
  st.counters["max_gap"] = gap;
  st.counters["complete"] = r.complete() ? 1 : 0;
}

void BM_bounds_paper_arm(benchmark::State& st) {
  rcgain::Robot robot = load("robots/paper-3dof.json");
  rcgain::BoundsOptions o;
  o.form = rcgain::BoundForm::Paper;
  o.tolerance = std::pow(10.0, -static_cast<double>(st.range(0)));
  rcgain::BoundsReport r;
  for (auto _ : st) r = rcgain::compute_bounds(robot, o);
  report(st, r);
}
BENCHMARK(BM_bounds_paper_arm)->DenseRange(2, 6)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_bounds_puma560(benchmark::State& st) {
  rcgain::Robot robot = load("robots/puma560.json");
  rcgain::BoundsOptions o;
  o.form = rcgain::BoundForm::Paper;
  o.tolerance = std::pow(10.0, -static_cast<double>(st.range(0)));
  o.max_seconds = static_cast<double>(st.range(1));
  rcgain::BoundsReport r;
  for (auto _ : st) r = rcgain::compute_bounds(robot, o);
  report(st, r);
}
// Args: −log10 tolerance, time limit per constant (s)
BENCHMARK(BM_bounds_puma560)
    ->Args({2, 60})
    ->Args({3, 1})
    ->Args({3, 4})
    ->Args({3, 60})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);

/// The norm form (Frobenius norms) of the arms, at 1e-3 within a limit of range(1) s: the Puma and
/// the UR5 complete in 2 and 7 s; the Panda and the iiwa14 stop at their 120 s with kc2 open.
void BM_bounds_norm_form(benchmark::State& st, const char* robot_file) {
  rcgain::Robot robot = load(robot_file);
  rcgain::BoundsOptions o;
  o.form = rcgain::BoundForm::Norm;
  o.tolerance = 1e-3;
  o.max_seconds = static_cast<double>(st.range(0));
  rcgain::BoundsReport r;
  for (auto _ : st) r = rcgain::compute_bounds(robot, o);
  report(st, r);
}
BENCHMARK_CAPTURE(BM_bounds_norm_form, puma560, "robots/puma560.json")->Arg(60)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK_CAPTURE(BM_bounds_norm_form, ur5, "robots/ur5.urdf")->Arg(60)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK_CAPTURE(BM_bounds_norm_form, panda, "robots/panda.json")->Arg(120)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK_CAPTURE(BM_bounds_norm_form, iiwa14, "robots/iiwa14.urdf")->Arg(120)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
