// search_budget.hpp: a search's time in slices, handed over between the search's thread and the
// scheduler's with one mutex and condition variable.
#include "rcgain/search_budget.hpp"

#include <algorithm>
#include <cmath>

namespace rcgain {

void SearchBudget::begin() {
  std::unique_lock<std::mutex> lock(mu_);
  cv_.wait(lock, [&] { return state_ == State::Running || stop_; });
}

bool SearchBudget::expired() {
  std::unique_lock<std::mutex> lock(mu_);
  if (stop_) return true;
  const auto now = Clock::now();
  if (now < slice_end_) return false;
  used_ += std::chrono::duration<double>(now - slice_start_).count();
  state_ = State::Waiting;  // pause: hand back to the scheduler
  cv_.notify_all();
  cv_.wait(lock, [&] { return state_ == State::Running || stop_; });
  return stop_;
}

void SearchBudget::done() {
  std::lock_guard<std::mutex> lock(mu_);
  if (state_ == State::Running) used_ += std::chrono::duration<double>(Clock::now() - slice_start_).count();
  state_ = State::Done;
  cv_.notify_all();
}

void SearchBudget::grant(double seconds) {
  std::unique_lock<std::mutex> lock(mu_);
  if (state_ == State::Done || stop_) return;
  slice_start_ = Clock::now();
  // (a year stands for no limit: the clock's range is finite)
  slice_end_ = slice_start_ + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(
                                  std::isfinite(seconds) ? std::clamp(seconds, 0.0, 3.2e7) : 3.2e7));
  state_ = State::Running;
  cv_.notify_all();
  cv_.wait(lock, [&] { return state_ != State::Running; });
}

void SearchBudget::finish() {
  std::unique_lock<std::mutex> lock(mu_);
  stop_ = true;
  cv_.notify_all();
  cv_.wait(lock, [&] { return state_ == State::Done; });
}

bool SearchBudget::is_done() const {
  std::lock_guard<std::mutex> lock(mu_);
  return state_ == State::Done;
}

double SearchBudget::seconds_used() const {
  std::lock_guard<std::mutex> lock(mu_);
  return used_;
}

}  // namespace rcgain
