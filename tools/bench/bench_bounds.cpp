// Certified bound constants: the paper arm at 1e-6 (target ≤ 50 ms), the growth with the
// tolerance and with n (random robots), and puma560 at 1e-3 (target ≤ 60 s; gap reached).
#include <algorithm>
#include <cmath>
#include <random>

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
  o.tolerance = std::pow(10.0, -static_cast<double>(st.range(0)));
  rcgain::BoundsReport r;
  for (auto _ : st) r = rcgain::compute_bounds(robot, o);
  report(st, r);
}
BENCHMARK(BM_bounds_paper_arm)->DenseRange(2, 6)->Unit(benchmark::kMillisecond)->Iterations(3);

rcgain::Robot random_robot(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1), pos(0.2, 1);
  rcgain::Robot r;
  r.name = "random";
  r.gravity = {0, 0, -9.81};
  for (int i = 0; i < n; ++i) {
    rcgain::JointDesc j;
    j.name = "j" + std::to_string(i);
    j.dh = {0.2 * u(rng), 0.4 * pos(rng), (i % 2 ? 1 : -1) * M_PI / 2 * (rng() % 2), 0};
    j.link.mass = 4 * pos(rng);
    j.link.com = {0.1 * u(rng), 0.1 * u(rng), 0.1 * u(rng)};
    double sx = 0.02 * pos(rng), sy = 0.02 * pos(rng), sz = 0.02 * pos(rng);
    j.link.inertia = {sy + sz, sx + sz, sx + sy, 0, 0, 0};
    j.motor_inertia = 1e-4;
    j.gear_ratio = 50;
    r.joints.push_back(j);
  }
  return r;
}

void BM_bounds_random_robot(benchmark::State& st) {
  rcgain::Robot robot = random_robot(static_cast<int>(st.range(0)), 42);
  rcgain::BoundsOptions o;
  o.tolerance = 1e-3;
  o.max_seconds = 60;
  rcgain::BoundsReport r;
  for (auto _ : st) r = rcgain::compute_bounds(robot, o);
  report(st, r);
}
BENCHMARK(BM_bounds_random_robot)->DenseRange(2, 6)->Unit(benchmark::kMillisecond)->Iterations(1);

void BM_bounds_puma560(benchmark::State& st) {
  rcgain::Robot robot = load("robots/puma560.json");
  rcgain::BoundsOptions o;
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

}  // namespace

BENCHMARK_MAIN();
