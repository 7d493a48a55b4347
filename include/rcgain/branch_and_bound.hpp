// Interval branch and bound for the global maximum of a function over a box.
//
// The caller's evaluator returns, for a box X, a sound upper bound of the function over X, a
// value attained at a point of X (a lower bound of the maximum) and the direction to split (in
// halves, or in thirds where the evaluator asks for it). Boxes
// are taken best-first; a box whose upper bound is within tolerance of the best attained value
// is closed. The certified upper bound is the largest upper bound of any box not split further,
// so it stays sound when the time limit stops the search early.
#pragma once

#include <functional>
#include <limits>
#include <memory>
#include <vector>

#include "rcgain/interval.hpp"
#include "rcgain/search_budget.hpp"

namespace rcgain {

struct BoxBound {
  double upper = -std::numeric_limits<double>::infinity();  ///< ≥ max of f over the box (sound)
  double attained = -std::numeric_limits<double>::infinity();  ///< f(at), a value taken in the box
  std::vector<double> at;  ///< where `attained` is taken
  int split = 0;           ///< the coordinate to cut
  int parts = 2;           ///< into this many equal pieces: 2 (bisection) or 3
};

/// Cut k of [lo, hi] into `parts` (2 or 3) equal pieces, k = 0..parts (cut 0 is lo, cut `parts`
/// is hi): piece k is [cut k, cut k+1], so consecutive pieces share their ends exactly and together
/// cover [lo, hi]. (Both searches cut with it: this one and trig_max's.)
inline double cut_point(double lo, double hi, int parts, int k) {
  if (k <= 0) return lo;
  if (k >= parts) return hi;
  return parts == 3 ? lo + k * (hi - lo) / 3 : 0.5 * (lo + hi);
}

/// Evaluates one box; need not be thread-safe (each worker gets its own).
using BoxEvaluator = std::function<BoxBound(const std::vector<Interval>& box)>;

struct BranchAndBoundOptions {
  double tolerance = 1e-6;           ///< stop when upper − attained ≤ tolerance·|attained| + floor, …
  /// … floor = max(absolute_tolerance, tolerance·2⁻⁴⁰·scale), scale = the root box's |upper| (the
  /// quantity's own size), so the test is relative whatever the units of the robot.
  double absolute_tolerance = 0;
  double max_seconds = std::numeric_limits<double>::infinity();
  /// If set, the time limit instead of max_seconds: the search may be paused and resumed.
  SearchBudget* budget = nullptr;
  int threads = 1;                   ///< workers evaluating boxes
  /// Called now and then with (current upper, attained, open boxes); may be empty.
  std::function<void(double, double, std::size_t)> progress;
};

struct BranchAndBoundSummary {
  double upper = 0;     ///< certified: max f ≤ upper
  double attained = 0;  ///< max f ≥ attained, taken at `at`
  std::vector<double> at;
  double gap = 0;        ///< (upper − attained)/|attained|
  double absolute_floor = 0;  ///< the floor of the stopping test actually used
  /// true only when upper − attained ≤ tolerance·|attained| + absolute_floor (the time limit, or
  /// boxes too thin to split in double precision, leave it false; upper is sound either way)
  bool complete = false;
  long boxes = 0;         ///< boxes evaluated
  double seconds = 0;
};

/// Maximises over `domain`. `make_evaluator` is called once per worker thread.
BranchAndBoundSummary maximize(const std::vector<Interval>& domain, const std::function<BoxEvaluator()>& make_evaluator,
                               const BranchAndBoundOptions& options);

}  // namespace rcgain
