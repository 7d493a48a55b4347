// Coordinates (coordinates.hpp) in JSON: the case's "coordinates" and the resolved S that bounds
// files, gain sets and certificates record.
#pragma once

#include <nlohmann/json.hpp>

#include "rcgain/coordinates.hpp"
#include "rcgain/json_field.hpp"
#include "rcgain/model.hpp"
#include "rcgain/reference.hpp"

namespace rcgain {

/// {"kind": "joint" | "inertia" | "explicit", "beta" (inertia), "scale": [s_i] | null (S = I)}.
nlohmann::json coordinates_json(const Coordinates& c);

/// Reads what coordinates_json wrote (n joints): the S a bounds file or gain set was made for.
Coordinates resolved_coordinates_field(const Field& f, int n);

/// A case's "coordinates": "joint" (S = I), {"scale": "inertia"[, "beta": b]} (S_ii =
/// M_ii(q_d(0))^(−b/2), b in [0, 1], default 1, on `model` and `reference`) or {"scale": [s_1..s_n]}.
Coordinates case_coordinates_field(const Field& f, const Model& model, const Reference& reference);

}  // namespace rcgain
