// Tune's torque checks and cuts, shared by its two solvers (tune.cpp): each candidate simulated on
// every scenario, and linear cuts taken where a joint's torque comes near its limit.
#pragma once

#include <vector>

#include "rcgain/case_simulation.hpp"
#include "rcgain/simulate.hpp"
#include "rcgain/tune.hpp"

namespace rcgain {

/// The candidate's runs on every scenario, their peak torques, and whether all completed within
/// the torque limits (with the torque margin).
struct TorqueCheck {
  bool ok = true;
  std::vector<double> peak;
  std::vector<SimulationResult> runs;
};

TorqueCheck check_torques(const CaseSimulation& cs, const Gains& g, double tm);

/// Cuts at the largest torques of each joint that comes near its limit: its true peak, then up to
/// 3 more of the largest samples, at least a tenth of a period apart.
void add_cuts(const TorqueCheck& t, const Gains& g, const std::vector<double>& limits, double tm, double period,
              std::vector<TorqueCut>& cuts);

}  // namespace rcgain
