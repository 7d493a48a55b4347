// Fuzzes the gain-set reader (gainset.hpp): any bytes as a gain set file (the seeds name the bundled
// cases by absolute path), read by load_case_or_gainset as rcgain verify reads it.
#include <unistd.h>

#include <cstdint>
#include <fstream>
#include <string>

#include "rcgain/error.hpp"
#include "rcgain/gainset.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string path = "/tmp/rcgain_fuzz_gainset_" + std::to_string(::getpid()) + ".json";
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  try {
    rcgain::CaseAndGains cg = rcgain::load_case_or_gainset(path, true);
    (void)cg;
  } catch (const rcgain::InputError&) {
  }
  ::unlink(path.c_str());
  return 0;
}
