// The interface between the library's solve_ipopt (optimize.cpp) and the module rcgain_ipopt.so
// (ipopt_module.cpp) that holds the Ipopt solver: Ipopt is loaded only by the processes that
// solve with it (module_loader.hpp says why).
//
// Both sides are built together from these headers, so the entry point passes rcgain's own C++
// types; the module says which build of them it was compiled against (ipopt_module_abi), and the
// loader refuses a copy whose answer differs from its own (an older install, another version).
#pragma once

#include <string>

#include "rcgain/optimize.hpp"

namespace rcgain::detail {

/// The module's entry point: fills *out as solve_ipopt documents (optimize.hpp).
using IpoptSolveFn = void (*)(const SmoothProblem* p, double tol, int max_iter, SolverSummary* out);
inline constexpr const char* kIpoptModuleFile = "rcgain_ipopt.so";
inline constexpr const char* kIpoptSolveSymbol = "rcgain_ipopt_solve";
/// const char* (*)(): the module's ipopt_module_abi().
inline constexpr const char* kIpoptAbiSymbol = "rcgain_ipopt_abi";

/// The version and the layouts of the types the entry point passes.
inline std::string ipopt_module_abi() {
  return std::string("rcgain ") + RCGAIN_VERSION + ", SmoothProblem " + std::to_string(sizeof(SmoothProblem)) +
         ", SmoothConstraint " + std::to_string(sizeof(SmoothConstraint)) + ", SolverSummary " +
         std::to_string(sizeof(SolverSummary))
#if defined(__GLIBCXX__)
         + ", libstdc++ " + std::to_string(__GLIBCXX__)
#endif
      ;
}

}  // namespace rcgain::detail
