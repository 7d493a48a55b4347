// The body of both robot-reader fuzz targets: parse with `parse` (JSON or URDF), then build the
// model and evaluate the dynamics once, which every accepted robot must survive.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "rcgain/dynamics.hpp"
#include "rcgain/error.hpp"
#include "rcgain/model.hpp"
#include "rcgain/robot.hpp"

template <class Parse>
int fuzz_robot(const uint8_t* data, size_t size, Parse parse) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    rcgain::Robot r = parse(text);
    if (r.dof() > 64) return 0;
    rcgain::Model m = rcgain::build_model(r);
    rcgain::Data d(m.n);
    std::vector<double> q(m.n, 0.3), qd(m.n, 0.1);
    rcgain::dynamics_terms(m, d, q.data(), qd.data());
  } catch (const rcgain::InputError&) {
  }
  return 0;
}
