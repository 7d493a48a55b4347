// The bound constants as JSON (the `rcgain bounds --json` document and its per-constant entries,
// which the certificate and the Python module reuse).
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "rcgain/bounds.hpp"
#include "rcgain/json_field.hpp"

namespace rcgain {

/// {"upper" | "lower", "attained", "at_q", "gap", "complete", "boxes", "seconds", "free_joints"[, "at_payload_mass"]}
nlohmann::json bound_constant_json(const BoundConstant& c);

/// What model the certified numbers are about, in words: which parameters are carried exactly
/// (as intervals) and which are taken as the double-precision numbers rcgain computed from the file.
std::string model_statement(const Robot& robot);

/// The whole report: schema_version, tool, robot (name, file, sha256 of robot_text), constants,
/// tolerance, complete, incomplete (names), mass_matrix_positive (how M ≻ 0 was proven), seconds.
nlohmann::json bounds_json(const Robot& robot, const std::string& robot_text, const BoundsReport& r);

/// A form named in a JSON field ("norm" or "paper"); anything else fails naming the field.
BoundForm bound_form_field(const Field& f);

/// Reads a `rcgain bounds --json` file back for certify, design and tune (`--bounds FILE`). The
/// file's robot SHA-256 must equal `robot_sha256` (the robot the case names, as it is now): bounds
/// of another robot, or of this one before an edit, certify nothing. Throws InputError naming the
/// file and the JSON pointer. Incomplete bounds are accepted (sound, looser); M ≻ 0 must be proven.
BoundsReport load_bounds_file(const std::string& path, const std::string& robot_sha256);
/// The same from the file's text, already read (`path` names it in errors).
BoundsReport bounds_from_text(const std::string& text, const std::string& path, const std::string& robot_sha256);

}  // namespace rcgain
