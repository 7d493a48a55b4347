// Fuzzes the case reader (case.hpp) with its reference, gains and "simulation" object: any bytes
// as a case document (relative files resolve against data/cases, so the seeds' robots load).
#include <cstdint>
#include <string>

#include "rcgain/case.hpp"
#include "rcgain/error.hpp"
#include "rcgain/json_field.hpp"
#include "rcgain/case_simulation.hpp"
#include "rcgain/simulate.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const nlohmann::json doc = rcgain::parse_json(text, "fuzz.json");
    rcgain::Case c = rcgain::case_from_json(doc, "fuzz.json", std::string(RCGAIN_DATA_DIR) + "/cases");
    rcgain::CaseSimulation cs = rcgain::case_simulation(c);
    (void)cs;
  } catch (const rcgain::InputError&) {
  }
  return 0;
}
