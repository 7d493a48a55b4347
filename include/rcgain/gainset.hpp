// Certified gain sets (data/schema/gainset.schema.json): the gains, the certificate, the solver's
// summary and the verification, as rcgain tune writes them.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "rcgain/case.hpp"
#include "rcgain/gains.hpp"

namespace rcgain {

/// A case with the gains to use: its own, or a gain set's.
struct CaseAndGains {
  Case c;
  Gains gains;
};

/// Reads a case file, or a gain set (which names its case in "case").
CaseAndGains load_case_or_gainset(const std::string& path);

/// Gains as JSON in the case's "gains" form.
nlohmann::json gains_json(const Gains& g);

}  // namespace rcgain
