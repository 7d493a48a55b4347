// Fuzzes the robot JSON reader (robot.hpp): parse_robot_json, the model and the dynamics.
#include "fuzz_robot.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return fuzz_robot(data, size, [](const std::string& t) { return rcgain::parse_robot_json(t, "fuzz.json"); });
}
