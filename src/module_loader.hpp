// rcgain's run-time modules: shared objects that only some commands need, loaded (dlopen) on
// first use so that every other rcgain process starts without their dependencies.
//   rcgain_ipopt.so  Ipopt and its chain (MUMPS, SCOTCH, LAPACK, gfortran): solve_ipopt (tune,
//                    pareto). About 3 ms of every process's start-up when linked.
//   rcgain_http.so   Boost.Beast's server: rcgain serve (src/cli/http_server.hpp).
//   rcgain_mujoco.so MuJoCo: the MuJoCo plant (verify --plant mujoco, src/mujoco_module.hpp).
// Internal to the library: not installed, not part of the API.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace rcgain::detail {

/// Where a module named `file` may be, in the order tried:
///  1. $RCGAIN_MODULE_DIR, when set (an install moved elsewhere, a module built apart);
///  2. beside the binary that holds `anchor` (a function of the caller: the rcgain executable, a
///     program linked with librcgain, the Python module) and beside the running executable;
///  3. those directories' install layout, BINDIR → LIBDIR/rcgain;
///  4. the build tree this library was built in, then the install tree it was configured for.
std::vector<std::filesystem::path> module_candidates(const std::string& file, const void* anchor);

/// The address of `symbol` in the first candidate that loads (dlopen, RTLD_NOW | RTLD_LOCAL), has
/// the symbol and passes `check` (given the handle: an empty string, or why this copy will not
/// do, e.g. built from another version). Throws std::runtime_error naming `what`, every path
/// tried and why each failed, and what to do.
/// load_module_symbol's check that a module was built with this library: its function
/// `abi_symbol` (const char* (*)()) must return `ours`; otherwise why not, in words.
std::function<std::string(void* handle)> abi_check(const char* abi_symbol, std::string ours);

void* load_module_symbol(const std::vector<std::filesystem::path>& candidates, const char* symbol, const std::string& what,
                         const std::function<std::string(void* handle)>& check = {});

}  // namespace rcgain::detail
