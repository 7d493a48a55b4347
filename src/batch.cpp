// simulate_batch (batch.hpp).
#include "rcgain/batch.hpp"

#include <algorithm>
#include <atomic>
#include <exception>
#include <system_error>
#include <thread>

#include "rcgain/error.hpp"

namespace rcgain {

int batch_threads(int requested, std::size_t jobs) {
  if (requested < 0 || requested > BatchOptions::kMaxThreads)
    throw InputError("", "threads", "must be between 0 (all cores) and " + std::to_string(BatchOptions::kMaxThreads));
  int t = requested > 0 ? requested : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  return static_cast<int>(std::max<std::size_t>(1, std::min<std::size_t>(static_cast<std::size_t>(t), jobs)));
}

std::vector<SimulationResult> simulate_batch(const ClosedLoop& loop, const std::vector<BatchJob>& jobs,
                                             const SimulationOptions& options, const BatchOptions& batch) {
  const int threads = batch_threads(batch.threads, jobs.size());
  std::vector<SimulationResult> results(jobs.size());
  std::vector<std::exception_ptr> errors(jobs.size());
  std::atomic<std::size_t> next{0};
  auto worker = [&] {
    for (std::size_t j = next++; j < jobs.size(); j = next++) {
      try {
        const BatchJob& job = jobs[j];
        SimulationOptions o = job.options ? *job.options : options;
        o.keep_samples = batch.keep_samples;
        if (job.gains) {
          ClosedLoop l = loop;
          l.gains = *job.gains;
          results[j] = simulate(l, job.scenario, o);
        } else {
          results[j] = simulate(loop, job.scenario, o);
        }
      } catch (...) {
        errors[j] = std::current_exception();
      }
    }
  };
  if (threads == 1) {
    worker();
  } else {
    std::vector<std::thread> pool;
    pool.reserve(threads - 1);
    try {
      for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
    } catch (const std::system_error&) {
      // fewer threads than asked could be started: the ones running (and this one) take every job
    }
    worker();
    for (std::thread& t : pool) t.join();
  }
  for (const std::exception_ptr& e : errors)
    if (e) std::rethrow_exception(e);
  return results;
}

}  // namespace rcgain
