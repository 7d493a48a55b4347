// Gains read from a case's or a gain set's JSON: the file-format edge of gains.hpp.
#pragma once

#include <vector>

#include "rcgain/gains.hpp"
#include "rcgain/json_field.hpp"

namespace rcgain {

/// Reads {"alpha", "Kp": [..] | v, "Kd": [..] | v, "kD1", "KI": [..] | v, "Q": [..] | v | [[..] per k], "N"
/// [, "coordinates"][, "frame"]} for n joints (a scalar v means v·I); "coordinates" as a gain set
/// records it (coordinates_json.hpp), else S = I. "frame": "x" (a case's gains only) says the
/// numbers are in the case's coordinates x: the case maps them with joint_space_gains.
Gains parse_gains(const Field& f, int n);
CtGains parse_ct_gains(const Field& f, int n);

/// A diagonal given as a scalar (v·I) or as n values.
std::vector<double> parse_diagonal(const Field& f, int n);

}  // namespace rcgain
