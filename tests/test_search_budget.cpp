// Searches paused and resumed by a SearchBudget (search_budget.hpp): stepped through one slice at
// a time they evaluate the same boxes and reach the same bounds as when run straight through;
// ended while paused they return a sound, incomplete bound; the slices' time is accounted.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <random>
#include <thread>

#include <gtest/gtest.h>

#include "rcgain/branch_and_bound.hpp"
#include "rcgain/search_budget.hpp"
#include "rcgain/trig_max.hpp"

namespace rcgain {
namespace {

/// f(x, y) = sin(x + 0.3) + ½ cos(2y + 0.7) (maximum 3/2, at no box centre), by interval
/// arithmetic, the widest side halved.
BoxBound wave(const std::vector<Interval>& box) {
  const Interval v = sin(box[0] + Interval(0.3)) + Interval(0.5) * cos(Interval(2.0) * box[1] + Interval(0.7));
  BoxBound b;
  b.upper = v.upper();
  b.at = {box[0].mid(), box[1].mid()};
  b.attained = std::sin(b.at[0] + 0.3) + 0.5 * std::cos(2 * b.at[1] + 0.7);
  b.split = box[0].width() >= box[1].width() ? 0 : 1;
  return b;
}

/// Runs `search` in its own thread under a budget, granting zero-length slices (each lets the
/// search run to its next check) `steps` times or until it is done, then ends it. Returns the
/// number of slices it took.
template <class Search>
int step_through(SearchBudget& budget, Search search, int steps) {
  std::thread t([&] {
    budget.begin();
    search();
    budget.done();
  });
  int slices = 0;
  while (!budget.is_done() && slices < steps) {
    budget.grant(0.0);
    ++slices;
  }
  budget.finish();
  t.join();
  return slices;
}

TEST(SearchBudget, BranchAndBoundResumedSliceBySliceEqualsOneRun) {
  const std::vector<Interval> torus{Interval(-M_PI, M_PI), Interval(-M_PI, M_PI)};
  BranchAndBoundOptions o;
  o.tolerance = 1e-8;
  const BranchAndBoundSummary straight = maximize(torus, [] { return BoxEvaluator(wave); }, o);
  ASSERT_TRUE(straight.complete);
  SearchBudget budget;
  BranchAndBoundOptions ob = o;
  ob.budget = &budget;
  BranchAndBoundSummary stepped;
  const int slices = step_through(budget, [&] { stepped = maximize(torus, [] { return BoxEvaluator(wave); }, ob); }, 1 << 30);
  EXPECT_GT(slices, 20);  // paused at every check: one batch of boxes per slice
  EXPECT_TRUE(stepped.complete);
  EXPECT_EQ(stepped.boxes, straight.boxes);
  EXPECT_EQ(stepped.upper, straight.upper);
  EXPECT_EQ(stepped.attained, straight.attained);
  EXPECT_EQ(stepped.at, straight.at);
}

TEST(SearchBudget, EndedWhilePausedTheBoundStaysSound) {
  const std::vector<Interval> torus{Interval(-M_PI, M_PI), Interval(-M_PI, M_PI)};
  for (int steps : {0, 1, 5, 40}) {
    SearchBudget budget;
    BranchAndBoundOptions o;
    o.tolerance = 1e-12;
    o.budget = &budget;
    BranchAndBoundSummary s;
    step_through(budget, [&] { s = maximize(torus, [] { return BoxEvaluator(wave); }, o); }, steps);
    EXPECT_FALSE(s.complete) << steps;
    EXPECT_GE(s.upper, 1.5) << steps;  // above the true maximum however early it stopped
    EXPECT_LE(s.attained, 1.5 + 1e-15) << steps;
    EXPECT_GE(s.boxes, std::max(1, 2 * steps - 1)) << steps;  // the root, then a box halved per slice
  }
}

TEST(SearchBudget, TorusMaximumResumedSliceBySliceEqualsOneRun) {
  std::mt19937 rng(31);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<TrigPoly> fs;
  for (int e = 0; e < 3; ++e) {
    TrigPoly f;
    f.vars = {0, 1, 2};
    f.K = 1;
    for (int m = 0; m < 27; ++m) f.c.push_back(Interval(u(rng)));
    fs.push_back(f);
  }
  TrigMaxOptions o;
  o.tolerance = 1e-7;
  o.threads = 1;
  const TrigMaxSummary straight = max_abs_over_torus(fs, 3, o);
  ASSERT_TRUE(straight.complete);
  SearchBudget budget;
  TrigMaxOptions ob = o;
  ob.budget = &budget;
  TrigMaxSummary stepped;
  const int slices = step_through(budget, [&] { stepped = max_abs_over_torus(fs, 3, ob); }, 1 << 30);
  EXPECT_GT(slices, 5);
  EXPECT_TRUE(stepped.complete);
  EXPECT_EQ(stepped.boxes, straight.boxes);
  EXPECT_EQ(stepped.upper, straight.upper);
  EXPECT_EQ(stepped.attained, straight.attained);
}

TEST(SearchBudget, SlicesLastTheirLengthAndAreAccounted) {
  SearchBudget budget;
  std::atomic<long> iterations{0};
  std::thread t([&] {
    budget.begin();
    while (!budget.expired()) ++iterations;
    budget.done();
  });
  budget.grant(0.05);
  const long after_first = iterations;  // paused: no progress until the next slice
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(iterations, after_first);
  EXPECT_GT(after_first, 0);
  budget.grant(0.05);
  EXPECT_GT(iterations, after_first);
  EXPECT_FALSE(budget.is_done());
  budget.finish();
  t.join();
  EXPECT_TRUE(budget.is_done());
  EXPECT_GE(budget.seconds_used(), 0.1);
  EXPECT_LT(budget.seconds_used(), 0.1 + 0.05);  // (the 20 ms paused are not counted)
}

}  // namespace
}  // namespace rcgain
