// The module rcgain_ipopt.so: solve_ipopt's Ipopt solver (interior point, the C++ TNLP
// interface, exact first derivatives, a limited-memory Hessian), loaded by the library on the
// first solve so that no other rcgain process loads Ipopt and its chain (ipopt_module.hpp).
#include "ipopt_module.hpp"

#include <chrono>
#include <cmath>

#include <coin/IpIpoptApplication.hpp>
#include <coin/IpTNLP.hpp>

#include "scaled_problem.hpp"

namespace rcgain {

namespace {

using detail::scaled;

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

}  // namespace rcgain

extern "C" __attribute__((visibility("default"))) const char* rcgain_ipopt_abi() {
  static const std::string abi = rcgain::detail::ipopt_module_abi();
  return abi.c_str();
}

extern "C" __attribute__((visibility("default"))) void rcgain_ipopt_solve(const rcgain::SmoothProblem* problem, double tol,
                                                                        int max_iter, rcgain::SolverSummary* out) {
  using namespace rcgain;
  const SmoothProblem& p = *problem;
  SolverSummary& s = *out;
  const auto t0 = std::chrono::steady_clock::now();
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
    return;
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
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

