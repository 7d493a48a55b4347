#include "rcgain/optimize.hpp"

#include <chrono>
#include <cmath>

#include <nlopt.hpp>

#include "ipopt_module.hpp"
#include "module_loader.hpp"
#include "scaled_problem.hpp"

namespace rcgain {

namespace {

using clock_type = std::chrono::steady_clock;
double since(clock_type::time_point t0) { return std::chrono::duration<double>(clock_type::now() - t0).count(); }

struct NloptData {
  const SmoothProblem* p;
  const SmoothFunction* fn;
  double sign;  // +1: fn − bound ≤ 0 (upper); −1: bound − fn ≤ 0 (lower)
  double bound;
  int* evals;
};

double nlopt_objective(unsigned, const double* y, double* g, void* d) {
  auto* nd = static_cast<NloptData*>(d);
  ++*nd->evals;
  return detail::scaled(*nd->fn, *nd->p, y, g);
}

double nlopt_constraint(unsigned n, const double* y, double* g, void* d) {
  auto* nd = static_cast<NloptData*>(d);
  double v = detail::scaled(*nd->fn, *nd->p, y, g);
  if (g)
    for (unsigned i = 0; i < n; ++i) g[i] *= nd->sign;
  return nd->sign * (v - nd->bound);
}

}  // namespace

SolverSummary solve_nlopt(const SmoothProblem& p, const std::string& algorithm, double rel_tol, int max_evals) {
  const auto t0 = clock_type::now();
  SolverSummary s;
  s.solver = "nlopt-" + algorithm;
  nlopt::opt opt(algorithm == "cobyla" ? nlopt::LN_COBYLA : nlopt::LD_SLSQP, static_cast<unsigned>(p.n));
  std::vector<double> lo(p.n), hi(p.n), y(p.n);
  for (int i = 0; i < p.n; ++i) {
    lo[i] = p.lo[i] / p.scale[i];
    hi[i] = p.hi[i] / p.scale[i];
    y[i] = std::min(hi[i], std::max(lo[i], p.x0[i] / p.scale[i]));
  }
  opt.set_lower_bounds(lo);
  opt.set_upper_bounds(hi);
  int evals = 0;
  NloptData obj{&p, &p.f, 1, 0, &evals};
  opt.set_min_objective(nlopt_objective, &obj);
  std::vector<NloptData> cons;
  cons.reserve(2 * p.constraints.size());
  for (const auto& c : p.constraints) {
    if (std::isfinite(c.hi)) cons.push_back({&p, &c.g, 1, c.hi, &evals});
    if (std::isfinite(c.lo)) cons.push_back({&p, &c.g, -1, c.lo, &evals});
  }
  for (auto& c : cons) opt.add_inequality_constraint(nlopt_constraint, &c, 1e-12);
  opt.set_xtol_rel(rel_tol);
  opt.set_ftol_rel(rel_tol * 1e-3);
  opt.set_maxeval(max_evals);
  double fval = 0;
  try {
    nlopt::result r = opt.optimize(y, fval);
    s.success = r > 0;
    switch (r) {
      case nlopt::SUCCESS: s.status = "success"; break;
      case nlopt::FTOL_REACHED: s.status = "ftol reached"; break;
      case nlopt::XTOL_REACHED: s.status = "xtol reached"; break;
      case nlopt::MAXEVAL_REACHED: s.status = "evaluation limit reached"; break;
      default: s.status = "stopped (" + std::to_string(static_cast<int>(r)) + ")";
    }
  } catch (const std::exception& e) {
    s.status = std::string("failed: ") + e.what();
    s.success = false;
  }
  s.x.resize(p.n);
  for (int i = 0; i < p.n; ++i) s.x[i] = y[i] * p.scale[i];
  s.f = fval;
  s.iterations = evals;
  s.seconds = since(t0);
  return s;
}

SolverSummary solve_ipopt(const SmoothProblem& p, double tol, int max_iter) {
  // Ipopt lives in the module rcgain_ipopt.so, loaded on the first solve (ipopt_module.hpp)
  static const detail::IpoptSolveFn solve = [] {
    return reinterpret_cast<detail::IpoptSolveFn>(detail::load_module_symbol(
        detail::module_candidates(detail::kIpoptModuleFile, reinterpret_cast<const void*>(&solve_ipopt)),
        detail::kIpoptSolveSymbol, "the Ipopt module rcgain_ipopt.so",
        detail::abi_check(detail::kIpoptAbiSymbol, detail::ipopt_module_abi())));
  }();
  SolverSummary s;
  solve(&p, tol, max_iter, &s);
  return s;
}

}  // namespace rcgain
