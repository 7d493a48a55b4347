// A smooth nonlinear program and its two solvers: NLopt (SLSQP, gradient-based; COBYLA,
// derivative-free) and Ipopt (interior point, C++ TNLP interface, exact first derivatives,
// limited-memory Hessian). Variables are scaled internally by `scale`.
#pragma once

#include <functional>
#include <limits>
#include <string>
#include <vector>

namespace rcgain {

/// f(x) with its gradient written to grad (grad may be null).
using SmoothFunction = std::function<double(const double* x, double* grad)>;

struct SmoothConstraint {
  std::string name;
  SmoothFunction g;
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
};

struct SmoothProblem {
  int n = 0;
  std::vector<double> lo, hi, x0, scale;  ///< bounds, start, typical magnitudes
  SmoothFunction f;
  std::vector<SmoothConstraint> constraints;
};

struct SolverSummary {
  std::string solver;   ///< "nlopt-slsqp", "nlopt-cobyla", "ipopt"
  std::string status;   ///< the solver's own words
  bool success = false;
  int iterations = 0;   ///< evaluations (NLopt) or iterations (Ipopt)
  double seconds = 0;
  std::vector<double> x;
  double f = 0;
};

/// NLopt: "slsqp" (uses gradients) or "cobyla" (derivative-free; gradients ignored).
SolverSummary solve_nlopt(const SmoothProblem& p, const std::string& algorithm, double rel_tol, int max_evals);
/// Ipopt with exact gradients and a limited-memory Hessian. Ipopt is loaded on the first call, from
/// the module rcgain_ipopt.so installed with the library (src/module_loader.hpp says where it is
/// looked for); std::runtime_error, naming the paths tried, when it cannot be.
SolverSummary solve_ipopt(const SmoothProblem& p, double tol, int max_iter);

}  // namespace rcgain
