// A reference read from a case's JSON: the file-format edge of reference.hpp.
#pragma once

#include "rcgain/json_field.hpp"
#include "rcgain/reference.hpp"

namespace rcgain {

/// Reads a reference: {"omega" | "period", "a0", "harmonics": [{"k", "a", "b"}]} or the sines
/// form {"omega" | "period", "terms": [{"joint", "k", "amplitude", "phase"}]} (A·sin(kωt + φ),
/// joint numbered from 1), for a robot of n joints.
Reference parse_reference(const Field& f, int n);

}  // namespace rcgain
