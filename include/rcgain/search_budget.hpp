// SearchBudget: the time of a branch-and-bound search granted in slices, so that a scheduler can
// run several searches one after another and give the time one leaves unused to those still open.
//
// The search runs in its own thread and asks expired() now and then (branch_and_bound.hpp,
// trig_max.hpp). While its slice lasts the answer is false at once. When the slice is over the
// call pauses the search (its queue and best value kept) until the scheduler grants another slice
// (false: go on) or ends it (true: stop now, with the sound bound reached so far).
#pragma once

#include <chrono>
#include <condition_variable>
#include <mutex>

namespace rcgain {

class SearchBudget {
 public:
  using Clock = std::chrono::steady_clock;

  // The search's side.
  /// Waits for the first slice, or for the end: a search ended before it starts still runs,
  /// and stops at its first check with the bound of its first box (sound, incomplete).
  void begin();
  /// Whether the search must stop now; may wait for the next slice (see above). Thread-safe.
  bool expired();
  /// The search has returned (its thread calls this last).
  void done();

  // The scheduler's side.
  /// Runs the search for up to `seconds` from now; returns when it pauses or is done.
  void grant(double seconds);
  /// Ends a paused (or not yet started) search and waits until it is done.
  void finish();
  bool is_done() const;
  /// Seconds the search has run, over all its slices.
  double seconds_used() const;

 private:
  enum class State { Waiting, Running, Done };
  mutable std::mutex mu_;
  std::condition_variable cv_;
  State state_ = State::Waiting;
  bool stop_ = false;
  Clock::time_point slice_end_{}, slice_start_{};
  double used_ = 0;
};

}  // namespace rcgain
