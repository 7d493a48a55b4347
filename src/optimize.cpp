#include "rcgain/optimize.hpp"

#include <chrono>
#include <cmath>

#include <coin/IpIpoptApplication.hpp>
#include <coin/IpTNLP.hpp>
#include <nlopt.hpp>

namespace rcgain {

namespace {

using clock_type = std::chrono::steady_clock;
double since(clock_type::time_point t0) { return std::chrono::duration<double>(clock_type::now() - t0).count(); }

/// Evaluates a function of x = scale ⊙ y, returning the gradient in y.
double scaled(const SmoothFunction& fn, const SmoothProblem& p, const double* y, double* gy) {
  std::vector<double> x(p.n), gx(p.n);
  for (int i = 0; i < p.n; ++i) x[i] = y[i] * p.scale[i];
  double v = fn(x.data(), gy ? gx.data() : nullptr);
  if (gy)
    for (int i = 0; i < p.n; ++i) gy[i] = gx[i] * p.scale[i];
  return v;
}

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
  return scaled(*nd->fn, *nd->p, y, g);
}

double nlopt_constraint(unsigned n, const double* y, double* g, void* d) {
  auto* nd = static_cast<NloptData*>(d);
  double v = scaled(*nd->fn, *nd->p, y, g);
  if (g)
    for (unsigned i = 0; i < n; ++i) g[i] *= nd->sign;
  return nd->sign * (v - nd->bound);
}

class Tnlp : public Ipopt::TNLP {
 public:
  Tnlp(const SmoothProblem& p, SolverSummary& s) : p_(p), s_(s) {}
  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac, Ipopt::Index& nnz_h,
                    IndexStyleEnum& style) override {
    n = p_.n;
    m = static_cast<Ipopt::Index>(p_.constraints.size());
    nnz_jac = n * m;  // dense
    nnz_h = 0;
    style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Ipopt::Index n, Ipopt::Number* xl, Ipopt::Number* xu, Ipopt::Index m, Ipopt::Number* gl,
                       Ipopt::Number* gu) override {
    for (int i = 0; i < n; ++i) {
      xl[i] = p_.lo[i] / p_.scale[i];
      xu[i] = p_.hi[i] / p_.scale[i];
    }
    for (int k = 0; k < m; ++k) {
      gl[k] = std::isfinite(p_.constraints[k].lo) ? p_.constraints[k].lo : -2e19;
      gu[k] = std::isfinite(p_.constraints[k].hi) ? p_.constraints[k].hi : 2e19;
    }
    return true;
  }
  bool get_starting_point(Ipopt::Index n, bool, Ipopt::Number* x, bool, Ipopt::Number*, Ipopt::Number*, Ipopt::Index, bool,
                          Ipopt::Number*) override {
    for (int i = 0; i < n; ++i) x[i] = p_.x0[i] / p_.scale[i];
    return true;
  }
  bool eval_f(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Number& v) override {
    v = scaled(p_.f, p_, x, nullptr);
    return std::isfinite(v);
  }
  bool eval_grad_f(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Number* g) override {
    double v = scaled(p_.f, p_, x, g);
    return std::isfinite(v);
  }
  bool eval_g(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Index m, Ipopt::Number* g) override {
    for (int k = 0; k < m; ++k) g[k] = scaled(p_.constraints[k].g, p_, x, nullptr);
    return true;
  }
  bool eval_jac_g(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Index m, Ipopt::Index, Ipopt::Index* row,
                  Ipopt::Index* col, Ipopt::Number* values) override {
    if (!values) {
      for (int k = 0; k < m; ++k)
        for (int i = 0; i < n; ++i) {
          row[k * n + i] = k;
          col[k * n + i] = i;
        }
      return true;
    }
    for (int k = 0; k < m; ++k) scaled(p_.constraints[k].g, p_, x, values + k * n);
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn status, Ipopt::Index n, const Ipopt::Number* x, const Ipopt::Number*,
                         const Ipopt::Number*, Ipopt::Index, const Ipopt::Number*, const Ipopt::Number*, Ipopt::Number obj,
                         const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    s_.x.resize(n);
    for (int i = 0; i < n; ++i) s_.x[i] = x[i] * p_.scale[i];
    s_.f = obj;
    s_.success = status == Ipopt::SUCCESS || status == Ipopt::STOP_AT_ACCEPTABLE_POINT;
  }
  bool intermediate_callback(Ipopt::AlgorithmMode, Ipopt::Index iter, Ipopt::Number, Ipopt::Number, Ipopt::Number,
                             Ipopt::Number, Ipopt::Number, Ipopt::Number, Ipopt::Number, Ipopt::Number, Ipopt::Index,
                             const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    s_.iterations = iter;
    return true;
  }

 private:
  const SmoothProblem& p_;
  SolverSummary& s_;
};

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
  const auto t0 = clock_type::now();
  SolverSummary s;
  s.solver = "ipopt";
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  app->Options()->SetIntegerValue("print_level", 0);
  app->Options()->SetStringValue("sb", "yes");
  app->Options()->SetStringValue("hessian_approximation", "limited-memory");
  app->Options()->SetNumericValue("tol", tol);
  app->Options()->SetNumericValue("acceptable_tol", tol * 10);
  app->Options()->SetIntegerValue("max_iter", max_iter);
  app->Options()->SetStringValue("mu_strategy", "adaptive");
  app->Options()->SetNumericValue("constr_viol_tol", 1e-10);
  app->Options()->SetNumericValue("acceptable_constr_viol_tol", 1e-9);
  app->Options()->SetNumericValue("bound_relax_factor", 0.0);  // iterates and result within the bounds
  if (app->Initialize() != Ipopt::Solve_Succeeded) {
    s.status = "ipopt initialisation failed";
    return s;
  }
  Ipopt::SmartPtr<Ipopt::TNLP> nlp = new Tnlp(p, s);
  Ipopt::ApplicationReturnStatus st = app->OptimizeTNLP(nlp);
  switch (st) {
    case Ipopt::Solve_Succeeded: s.status = "solve succeeded"; break;
    case Ipopt::Solved_To_Acceptable_Level: s.status = "solved to acceptable level"; break;
    case Ipopt::Infeasible_Problem_Detected: s.status = "infeasible problem detected"; break;
    case Ipopt::Maximum_Iterations_Exceeded: s.status = "maximum iterations exceeded"; break;
    default: s.status = "ipopt status " + std::to_string(static_cast<int>(st));
  }
  s.success = st == Ipopt::Solve_Succeeded || st == Ipopt::Solved_To_Acceptable_Level;
  s.seconds = since(t0);
  return s;
}

}  // namespace rcgain
