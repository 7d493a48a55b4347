// A case's simulation set-up, read from its "simulation" object, and the simulator's results
// written out: the file-format edge of the simulator (simulate.hpp holds the simulator itself and
// takes no case and no JSON).
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "rcgain/case.hpp"
#include "rcgain/robot.hpp"
#include "rcgain/simulate.hpp"

namespace rcgain {

/// The closed loop, options and scenarios of a case's "simulation" object (validated; JSON
/// pointers under /simulation in errors). Friction defaults to the robot file's.
struct CaseSimulation {
  ClosedLoop loop;
  /// The robot loop.plant_model was built from (the case's, or its "plant" file): what the
  /// MuJoCo plant (mujoco_plant.hpp) loads.
  Robot plant_robot;
  SimulationOptions options;
  std::vector<Scenario> scenarios;
  double error_tolerance = 1e-2;     ///< verify: final-period max error must fall below, rad
  /// verify: RK4 vs Dormand–Prince, rad. Not tighter: at a grazing velocity reversal (q̇_i touching 0)
  /// the exact-sign friction model decides stick or slip on a hair, which moves q by ~1e-6 rad.
  double agreement_tolerance = 1e-5;
  double rk4_dt = 1e-4;
  double torque_margin = 0.0;        ///< tune: peak |u_i| ≤ (1 − margin) τmax_i
};
CaseSimulation case_simulation(const Case& c);

/// A run's metrics as `rcgain simulate --json` writes them.
nlohmann::json simulation_json(const SimulationResult& r, const SimulationOptions& o);
/// The run's samples as CSV (t, q1.., q_ref1.., e1.., u1..), at most `max_rows` rows (0: all).
std::string simulation_csv(const SimulationResult& r, int max_rows);

}  // namespace rcgain
