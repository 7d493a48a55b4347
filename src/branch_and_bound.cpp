#include "rcgain/branch_and_bound.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <queue>
#include <thread>

namespace rcgain {

namespace {

struct Node {
  std::vector<Interval> box;
  BoxBound bound;
};

struct ByUpper {
  bool operator()(const std::unique_ptr<Node>& a, const std::unique_ptr<Node>& b) const {
    return a->bound.upper < b->bound.upper;
  }
};

}  // namespace

BranchAndBoundSummary maximize(const std::vector<Interval>& domain, const std::function<BoxEvaluator()>& make_evaluator,
                               const BranchAndBoundOptions& options) {
  using clock = std::chrono::steady_clock;
  const auto start = clock::now();
  const int threads = std::max(1, options.threads);
  std::vector<BoxEvaluator> eval;
  for (int t = 0; t < threads; ++t) eval.push_back(make_evaluator());

  BranchAndBoundSummary s;
  double closed_upper = -std::numeric_limits<double>::infinity();  // max upper of closed boxes
  std::priority_queue<std::unique_ptr<Node>, std::vector<std::unique_ptr<Node>>, ByUpper> open;

  double floor = options.absolute_tolerance;
  auto threshold = [&](double attained) { return attained + std::max(options.tolerance * std::fabs(attained), floor); };
  auto record = [&](std::unique_ptr<Node> node) {
    ++s.boxes;
    if (node->bound.attained > s.attained || s.at.empty()) {
      s.attained = node->bound.attained;
      s.at = node->bound.at;
    }
    open.push(std::move(node));
  };

  auto root = std::make_unique<Node>();
  root->box = domain;
  const auto t0 = clock::now();
  root->bound = eval[0](domain);
  // Parallel evaluation pays only when a box costs much more than starting threads.
  const int workers = std::chrono::duration<double>(clock::now() - t0).count() > 2e-4 ? threads : 1;
  s.attained = root->bound.attained;
  s.at = root->bound.at;
  floor = std::max(floor, options.tolerance * std::ldexp(1.0, -40) * std::max(std::fabs(root->bound.upper), std::fabs(s.attained)));
  if (!std::isfinite(floor)) floor = options.absolute_tolerance;
  s.absolute_floor = floor;
  if (!std::isfinite(root->bound.upper) || !std::isfinite(s.attained)) {
    // a non-finite enclosure cannot be refined to anything: report it (the caller refuses it)
    s.upper = std::numeric_limits<double>::infinity();
    s.complete = false;
    s.boxes = 1;
    s.gap = std::numeric_limits<double>::infinity();
    return s;
  }
  if (domain.empty()) {  // nothing to branch on: the point enclosure is the answer
    s.upper = std::max(root->bound.upper, s.attained);
    s.complete = true;
    s.boxes = 1;
    s.gap = s.attained != 0 ? (s.upper - s.attained) / std::fabs(s.attained) : s.upper - s.attained;
    s.seconds = std::chrono::duration<double>(clock::now() - start).count();
    return s;
  }
  record(std::move(root));

  std::vector<std::unique_ptr<Node>> batch;
  auto last_progress = start;
  bool timed_out = false;
  while (!open.empty()) {
    if (open.top()->bound.upper <= threshold(s.attained)) break;  // every open box is within tolerance
    const double elapsed = std::chrono::duration<double>(clock::now() - start).count();
    if (options.budget ? options.budget->expired() : elapsed > options.max_seconds) {
      timed_out = true;
      break;
    }
    if (options.progress && clock::now() - last_progress > std::chrono::milliseconds(250)) {
      options.progress(std::max(open.top()->bound.upper, closed_upper), s.attained, open.size());
      last_progress = clock::now();
    }
    // Take up to `threads` boxes that still need splitting; cut each (in halves or thirds).
    batch.clear();
    std::vector<std::unique_ptr<Node>> parents;
    while (!open.empty() && static_cast<int>(parents.size()) < workers) {
      if (open.top()->bound.upper <= threshold(s.attained)) break;
      auto node = std::move(const_cast<std::unique_ptr<Node>&>(open.top()));
      open.pop();
      const Interval& w = node->box[node->bound.split];
      if (!(w.width() > 1e-13 * (1.0 + w.mag()))) {
        // Too thin to bisect in double precision: close it with its (sound) bound.
        closed_upper = std::max(closed_upper, node->bound.upper);
        continue;
      }
      parents.push_back(std::move(node));
    }
    for (auto& p : parents) {
      const int d = p->bound.split;
      const int parts = p->bound.parts == 3 ? 3 : 2;
      const double lo = p->box[d].lower(), hi = p->box[d].upper();
      for (int k = 0; k < parts; ++k) {
        auto child = std::make_unique<Node>();
        child->box = p->box;
        child->box[d] = Interval(cut_point(lo, hi, parts, k), cut_point(lo, hi, parts, k + 1));
        batch.push_back(std::move(child));
      }
    }
    if (workers == 1 || batch.size() < 2) {
      for (auto& c : batch) c->bound = eval[0](c->box);
    } else {
      std::vector<std::thread> pool;
      for (int t = 0; t < workers; ++t)
        pool.emplace_back([&, t] {
          for (std::size_t k = t; k < batch.size(); k += workers) batch[k]->bound = eval[t](batch[k]->box);
        });
      for (auto& th : pool) th.join();
    }
    for (auto& c : batch) {
      if (c->bound.upper <= threshold(std::max(s.attained, c->bound.attained))) {
        // closed: keep its bound, and its attained value
        closed_upper = std::max(closed_upper, c->bound.upper);
        ++s.boxes;
        if (c->bound.attained > s.attained) {
          s.attained = c->bound.attained;
          s.at = c->bound.at;
        }
      } else {
        record(std::move(c));
      }
    }
  }
  double open_upper = open.empty() ? -std::numeric_limits<double>::infinity() : open.top()->bound.upper;
  s.upper = std::max({open_upper, closed_upper, s.attained});
  s.complete = !timed_out && s.upper - s.attained <= options.tolerance * std::fabs(s.attained) + floor;
  s.gap = s.attained != 0 ? (s.upper - s.attained) / std::fabs(s.attained) : (s.upper - s.attained);
  s.seconds = std::chrono::duration<double>(clock::now() - start).count();
  return s;
}

}  // namespace rcgain
