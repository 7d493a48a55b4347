// Tune's torque cuts (tune_cuts.hpp, tune.hpp): the linearised torque constraints at the instants
// where simulated torques come near their limits, and the simulations that find those instants.
#include "tune_cuts.hpp"

#include <algorithm>
#include <cmath>

#include "rcgain/batch.hpp"
#include "rcgain/control_law.hpp"
#include "rcgain/verify.hpp"

namespace rcgain {

TorqueCut torque_cut(const Gains& g, int joint, double e, const double* ed, int n, double memory, double limit) {
  const double w = damping_weight(g, joint);
  return {joint, w * e, w * ed[joint], damping_norm(g, n, ed), memory, limit};
}

std::vector<TorqueCut> initial_torque_cuts(const Case& c, const CaseSimulation& cs, double tm) {
  const int n = c.robot.dof();
  std::vector<TorqueCut> cuts;
  for (const Scenario& sc : cs.scenarios) {
    std::vector<double> qr(n), vr(n);
    c.reference.eval(0.0, qr.data(), vr.data(), static_cast<double*>(nullptr));
    std::vector<double> ed(n);
    for (int i = 0; i < n; ++i) ed[i] = sc.qd0[i] - vr[i];
    for (int i = 0; i < n; ++i)
      if (std::isfinite(cs.loop.torque_limits[i]))
        cuts.push_back(torque_cut(cs.loop.gains, i, sc.q0[i] - qr[i], ed.data(), n, 0.0, 0.995 * (1 - tm) * cs.loop.torque_limits[i]));
  }
  return cuts;
}

TorqueCheck check_torques(const CaseSimulation& cs, const Gains& g, double tm) {
  TorqueCheck t;
  ClosedLoop L = cs.loop;
  L.gains = g;
  const int n = static_cast<int>(L.torque_limits.size());
  t.peak.assign(n, 0.0);
  SimulationOptions o = cs.options;
  o.controller = ControllerKind::RC;
  std::vector<BatchJob> jobs;
  for (const Scenario& sc : cs.scenarios) jobs.push_back({std::nullopt, sc, o});
  BatchOptions keep;
  keep.keep_samples = true;  // the cuts are taken at the largest sampled torques as well
  for (SimulationResult& r : simulate_batch(L, jobs, o, keep)) {
    if (!r.ok() || !torque_violations(r, L.torque_limits, tm).empty()) t.ok = false;
    for (int i = 0; i < n; ++i) t.peak[i] = std::max(t.peak[i], r.peak_torque[i]);
    t.runs.push_back(std::move(r));
  }
  return t;
}

void add_cuts(const TorqueCheck& t, const Gains& g, const std::vector<double>& limits, double tm, double period,
              std::vector<TorqueCut>& cuts) {
  const int n = static_cast<int>(limits.size());
  for (const SimulationResult& r : t.runs)
    for (int i = 0; i < n; ++i) {
      const double lim = (1 - tm) * limits[i];
      if (!std::isfinite(lim) || r.peak_torque[i] < 0.8 * lim) continue;
      std::vector<std::size_t> order(r.t.size());
      for (std::size_t s = 0; s < order.size(); ++s) order[s] = s;
      std::sort(order.begin(), order.end(), [&](auto a, auto b) { return std::fabs(r.u[a][i]) > std::fabs(r.u[b][i]); });
      std::vector<double> taken;
      // first the true peak (maximised within its integration step), then the largest samples
      if (!r.peak_error.empty()) {
        taken.push_back(r.peak_torque_time[i]);
        cuts.push_back(torque_cut(g, i, r.peak_error[i][i], r.peak_error_rate[i].data(), n, r.peak_memory[i][i], 0.995 * lim));
      }
      for (std::size_t s : order) {
        if (taken.size() >= 4 || std::fabs(r.u[s][i]) < 0.8 * lim) break;
        bool far = true;
        for (double tt : taken) far = far && std::fabs(tt - r.t[s]) > 0.1 * period;
        if (!far) continue;
        taken.push_back(r.t[s]);
        std::vector<double> ed(n);
        for (int k = 0; k < n; ++k) ed[k] = r.error_rate[s][k];
        // aim half a percent inside the limit: the frozen-state cut misses how the trajectory
        // itself moves with the gains, and undershooting the limit ends the loop sooner
        cuts.push_back(torque_cut(g, i, r.error[s][i], ed.data(), n, r.u_memory[s][i], 0.995 * lim));
      }
    }
}

}  // namespace rcgain
