// SmoothProblem's variable scaling, shared by the NLopt solvers (optimize.cpp) and the Ipopt
// module (ipopt_module.cpp): the solvers see y = x ⊘ scale.
#pragma once

#include <vector>

#include "rcgain/optimize.hpp"

namespace rcgain::detail {

/// Evaluates a function of x = scale ⊙ y, returning the gradient in y.
inline double scaled(const SmoothFunction& fn, const SmoothProblem& p, const double* y, double* gy) {
  std::vector<double> x(p.n), gx(p.n);
  for (int i = 0; i < p.n; ++i) x[i] = y[i] * p.scale[i];
  double v = fn(x.data(), gy ? gx.data() : nullptr);
  if (gy)
    for (int i = 0; i < p.n; ++i) gy[i] = gx[i] * p.scale[i];
  return v;
}

}  // namespace rcgain::detail
