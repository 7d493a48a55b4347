// A design case: robot, reference, gains, the paper's reported constants, simulation set-up,
// computed-torque gains. Relative paths resolve against the case file.
#pragma once

#include <array>
#include <map>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "rcgain/bounds.hpp"
#include "rcgain/gains.hpp"
#include "rcgain/json_field.hpp"
#include "rcgain/reference.hpp"
#include "rcgain/robot.hpp"

namespace rcgain {

/// Constants a publication reports (any subset), used by --constants reported.
struct ReportedConstants {
  std::optional<double> kg, kM, kc1, kc2, lambda_max_M, c1, c2;
  bool any() const { return kg || kM || kc1 || kc2 || lambda_max_M || c1 || c2; }
};

/// Box bounds on the tuned gains from the case's "tuning": {"bounds": {...}} (each [lo, hi]).
struct GainBounds {
  std::optional<std::array<double, 2>> alpha, Kp, Kd, kD1;
};

struct Case {
  std::string file;                  ///< the case file
  std::string robot_file;            ///< resolved robot path
  std::string reference_file;        ///< resolved reference path ("" when the case holds it inline)
  Robot robot;
  Reference reference;
  Gains gains;
  ReportedConstants reported;
  std::optional<CtGains> ct_gains;
  GainBounds tuning_bounds;
  /// "control": {"rate": Hz}: the rate the controller runs at on the robot (0: not stated). The
  /// simulations run the controller sampled at it (simulate.hpp) and tune bounds the gains by it.
  double control_rate = 0;
  /// "bounds": a file written by `rcgain bounds --json` for the case's robot (its SHA-256 checked
  /// when read): the certified constants certify, verify, design, tune, pareto and serve take when
  /// no --bounds, --tol or --max-seconds asks otherwise ("" when the case names none).
  std::string bounds_file;
  std::optional<BoundsReport> bounds;
  /// "bounds_form": "norm" (the default) or "paper": the form of kg, kM, kc1, kc2 the case is
  /// certified with (bounds.hpp). A bounds file the case names must be in this form.
  BoundForm bounds_form = BoundForm::Norm;
  /// "coordinates": the x = S⁻¹q the theorem is applied in (coordinates.hpp): "joint" (S = I, the
  /// default), {"scale": "inertia"[, "beta"]} or {"scale": [..]}, resolved here. The case's gains,
  /// its bounds file and every certificate of it use this S.
  Coordinates coordinates;
  /// The "gains" as written, and whether they are in x ("frame": "x"): with_coordinates maps them
  /// again for another S.
  Gains given_gains;
  bool gains_in_x = false;
  nlohmann::json simulation = nlohmann::json::object();  ///< the "simulation" object, read by simulate.hpp
  std::map<std::string, std::string> sha256;              ///< of every input file, by role
};

/// Loads and validates a case file (data/schema/case.schema.json); `robot_options.strict`
/// refuses what the robot reader would accept with a warning.
Case load_case(const std::string& path, const RobotReadOptions& robot_options = {});

/// A case built in code: `doc` in the case schema; `origin` names it in errors (JSON pointers
/// point into `doc`), relative file names resolve against `base_dir` ("" or "." the working
/// directory). Same validation and messages as load_case.
Case case_from_json(const nlohmann::json& doc, const std::string& origin = "<case>", const std::string& base_dir = "",
                    const RobotReadOptions& robot_options = {});

/// The case in other coordinates: S replaced, its gains mapped again from how they were written
/// (joint-space gains keep their numbers; gains in x are mapped with the new S), and its bounds
/// file dropped (it holds the constants of the old S).
Case with_coordinates(const Case& c, const Coordinates& coordinates);

/// The file a field names (a case's robot or reference, a gain set's case); a file that cannot be
/// read is an InputError at the field ("file: /robot: cannot open file: ...: path").
std::string read_referenced(const Field& field, const std::string& path);

/// `rel` relative to the directory of `file` (absolute paths unchanged).
std::string resolve_path(const std::string& file, const std::string& rel);

}  // namespace rcgain
