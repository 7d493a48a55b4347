// Many simulations of one closed loop on all cores: gain sets, scenarios or options varied per
// run, results in the order asked. The runs are independent (simulate() shares no state), so a
// pool of threads takes them in turn; by default only the metrics are kept (no sample store), so
// a sweep of thousands of runs stays small.
#pragma once

#include <optional>
#include <vector>

#include "rcgain/gains.hpp"
#include "rcgain/simulate.hpp"

namespace rcgain {

/// One run: what differs from the batch's loop and options.
struct BatchJob {
  std::optional<Gains> gains;               ///< replaces the loop's gains
  Scenario scenario;                        ///< resolved (q0, qd0 set), as case_simulation gives them
  std::optional<SimulationOptions> options; ///< replaces the batch's options
};

struct BatchOptions {
  int threads = 0;            ///< 0: every hardware thread; at most kMaxThreads
  bool keep_samples = false;  ///< false: metrics only (SimulationOptions::keep_samples)
  static constexpr int kMaxThreads = 256;
};

/// Runs every job (simulate(loop with the job's gains, job's scenario, job's options)) on a pool of
/// threads and returns the results in job order. An InputError in any job is rethrown after every
/// thread has finished (the first one, by job order); a run that ends early keeps its status.
std::vector<SimulationResult> simulate_batch(const ClosedLoop& loop, const std::vector<BatchJob>& jobs,
                                             const SimulationOptions& options, const BatchOptions& batch = {});

/// The thread count simulate_batch uses for `jobs` runs under `requested` (0: all cores).
int batch_threads(int requested, std::size_t jobs);

}  // namespace rcgain
