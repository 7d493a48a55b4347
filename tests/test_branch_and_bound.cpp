// The interval branch and bound (branch_and_bound.hpp): its cuts in halves and in thirds cover
// each box exactly, and the certified maximum of a function with a known maximum holds either way.
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "rcgain/branch_and_bound.hpp"

namespace rcgain {
namespace {

/// f(x, y) = sin x + ½ cos 2y, maximum 3/2 at (π/2, 0), bounded on a box by interval arithmetic;
/// the widest coordinate is cut, in thirds while it is wider than `thirds_above`. Records every box.
struct Evaluator {
  double thirds_above;
  std::vector<std::vector<Interval>>* seen;
  BoxBound operator()(const std::vector<Interval>& box) const {
    seen->push_back(box);
    const Interval v = sin(box[0]) + Interval(0.5) * cos(Interval(2.0) * box[1]);
    BoxBound b;
    b.upper = v.upper();
    b.at = {box[0].mid(), box[1].mid()};
    b.attained = std::sin(b.at[0]) + 0.5 * std::cos(2 * b.at[1]);  // a point value, not an enclosure: the test's tolerance covers its rounding
    b.split = box[0].width() >= box[1].width() ? 0 : 1;
    b.parts = box[b.split].width() > thirds_above ? 3 : 2;
    return b;
  }
};

TEST(BranchAndBound, ThirdsAndHalvesCoverTheBoxAndKeepTheMaximum) {
  const std::vector<Interval> torus{Interval(-M_PI, M_PI), Interval(-M_PI, M_PI)};
  for (double thirds_above : {1e9, 4.0}) {  // halves only; thirds while wider than 4
    std::vector<std::vector<Interval>> seen;
    BranchAndBoundOptions o;
    o.tolerance = 1e-9;
    const BranchAndBoundSummary s = maximize(torus, [&] { return BoxEvaluator(Evaluator{thirds_above, &seen}); }, o);
    ASSERT_TRUE(s.complete);
    EXPECT_GE(s.upper, 1.5);
    EXPECT_LE(s.upper, 1.5 * (1 + 1e-9) + 1e-15);
    EXPECT_NEAR(s.attained, 1.5, 1.5e-9);
    EXPECT_NEAR(s.at[0], M_PI / 2, 1e-4);
    EXPECT_NEAR(s.at[1], 0.0, 1e-4);
    // the root's cut: into 3 pieces (x's width 2π > 4) or 2, in x, the pieces sharing their ends
    const std::size_t parts = thirds_above < 10 ? 3 : 2;
    ASSERT_GT(seen.size(), parts);
    EXPECT_EQ(seen[1][0].lower(), -M_PI);
    for (std::size_t k = 1; k < parts; ++k) EXPECT_EQ(seen[k][0].upper(), seen[k + 1][0].lower());
    EXPECT_EQ(seen[parts][0].upper(), M_PI);
    for (std::size_t k = 1; k <= parts; ++k) {
      EXPECT_EQ(seen[k][1].lower(), -M_PI);
      EXPECT_EQ(seen[k][1].upper(), M_PI);
      EXPECT_NEAR(seen[k][0].width(), 2 * M_PI / parts, 1e-12);
    }
    // no box other than those of width above 4 was cut in thirds: every box is 2π/(2^a 3^b) wide
    // in x with b ≤ 1 (x is cut in thirds once, at 2π)
    for (std::size_t k = 1; k < seen.size(); ++k) {  // (the root, seen[0], is the whole torus)
      const double w = seen[k][0].width() / (2 * M_PI);
      const double halves = std::log2(thirds_above < 10 ? 3 * w : w);
      EXPECT_NEAR(halves, std::round(halves), 1e-9) << seen[k][0].lower() << " " << seen[k][0].upper();
    }
  }
}

}  // namespace
}  // namespace rcgain
