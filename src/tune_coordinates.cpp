// tune over the inertia-scaled coordinates S = diag(M_ii(q_d(0))^(−β/2)) (tune.hpp).
#include <chrono>
#include <cmath>
#include <sstream>

#include "rcgain/bounds.hpp"
#include "rcgain/tune.hpp"

namespace rcgain {

CoordinateSearch tune_over_coordinates(const Case& c, const TuneOptions& options, const std::vector<double>& betas) {
  CoordinateSearch out;
  const Model model = build_model(c.robot);
  const double share = options.bounds.max_seconds / static_cast<double>(std::max<std::size_t>(1, betas.size()));
  for (double beta : betas) {
    CoordinateTrial t;
    t.beta = beta;
    t.coordinates = inertia_coordinates(model, c.reference, beta);
    const Case cb = with_coordinates(c, t.coordinates);
    if (options.progress) {
      std::ostringstream m;
      m << "coordinates beta = " << beta << ": " << t.coordinates.describe();
      options.progress(m.str());
    }
    // the constants of this S M S, certified here (a bounds file holds one S)
    BoundsOptions bo = options.bounds;
    bo.form = options.form.value_or(c.bounds_form);
    bo.coordinates = t.coordinates;
    bo.max_seconds = share;
    bo.progress = {};
    const auto t0 = std::chrono::steady_clock::now();
    BoundsReport b = compute_bounds(c.robot, bo);
    t.bounds_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    t.bounds_complete = b.complete();
    TuneOptions o = options;
    o.form = bo.form;
    o.given_bounds = std::move(b);
    o.bounds_file.clear();
    t.result = tune(cb, o);
    out.trials.push_back(std::move(t));
  }
  for (std::size_t k = 0; k < out.trials.size(); ++k) {
    const TuneResult& r = out.trials[k].result;
    if (!r.success || !r.certificate.gamma) continue;
    if (out.best < 0 || *r.certificate.gamma < *out.trials[static_cast<std::size_t>(out.best)].result.certificate.gamma)
      out.best = static_cast<int>(k);
  }
  return out;
}

}  // namespace rcgain
