// Run-time modules (src/module_loader.hpp): the rcgain executable starts without Ipopt or the HTTP
// stack, loads them from the right place when a command needs them, and says where it looked and
// why each copy would not do when it cannot.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>

#include <dlfcn.h>

#include "ipopt_module.hpp"
#include "rcgain/mujoco_plant.hpp"
#include "module_loader.hpp"
#include "rcgain/optimize.hpp"

using namespace rcgain;
namespace fs = std::filesystem;

namespace {

std::string command_output(const std::string& cmd) {
  std::string out;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return out;
  char buf[4096];
  while (std::size_t k = std::fread(buf, 1, sizeof buf, p)) out.append(buf, k);
  ::pclose(p);
  return out;
}

/// The message of the exception fn throws ("" when it throws none).
template <class Fn>
std::string thrown(Fn fn) {
  try {
    fn();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

const fs::path kBuildDir = fs::path(RCGAIN_CLI).parent_path();

}  // namespace

TEST(Modules, TheExecutableStartsWithoutIpoptOrTheHttpStack) {
  const std::string needed = command_output("readelf -d '" + std::string(RCGAIN_CLI) + "' 2>&1");
  ASSERT_NE(needed.find("libnlopt"), std::string::npos) << needed;  // the listing was read
  for (const char* lib : {"libipopt", "mumps", "libgfortran", "liblapack", "httplib", "libssl", "libcrypto", "libmujoco"})
    EXPECT_EQ(needed.find(lib), std::string::npos) << lib << " is linked into rcgain:\n" << needed;
  // and the two modules were built beside it
  EXPECT_TRUE(fs::exists(kBuildDir / detail::kIpoptModuleFile));
  EXPECT_TRUE(fs::exists(kBuildDir / "rcgain_http.so"));
  // MuJoCo, where this build has it, in its module
  if (mujoco_available()) {
    EXPECT_TRUE(fs::exists(kBuildDir / "rcgain_mujoco.so"));
  }
}

TEST(Modules, MujocoIsLoadedOnlyWhenItsPlantIsUsed) {
  std::string why;
  if (!mujoco_available(&why)) GTEST_SKIP() << why;
  // the dynamic loader's own account (LD_DEBUG=files) of what each process opened
  const std::string env = "env LD_DEBUG=files ";
  const std::string out = command_output(env + RCGAIN_CLI + " dynamics --robot " + std::string(RCGAIN_DATA_DIR "/robots/ur5.urdf") +
                                         " --q 0,0,0,0,0,0 2>&1");
  ASSERT_NE(out.find("file=libnlopt"), std::string::npos) << out.substr(0, 2000);  // the account was read
  EXPECT_EQ(out.find("libmujoco"), std::string::npos) << "rcgain dynamics opened MuJoCo";
  const std::string mj = command_output(env + RCGAIN_CLI + " verify " + std::string(RCGAIN_DATA_DIR "/cases/ur5.json") +
                                        " --plant mujoco --no-l2 --initial moving 2>&1");
  EXPECT_NE(mj.find("rcgain_mujoco.so"), std::string::npos);
  EXPECT_NE(mj.find("libmujoco"), std::string::npos);
}

TEST(Modules, CandidatesTakeTheOverrideFirstThenTheBinarysDirectory) {
  ::setenv("RCGAIN_MODULE_DIR", "/opt/elsewhere", 1);
  const auto with = detail::module_candidates("m.so", reinterpret_cast<const void*>(&solve_ipopt));
  ::unsetenv("RCGAIN_MODULE_DIR");
  const auto without = detail::module_candidates("m.so", reinterpret_cast<const void*>(&solve_ipopt));
  ASSERT_FALSE(with.empty());
  EXPECT_EQ(with.front(), fs::path("/opt/elsewhere/m.so"));
  EXPECT_EQ(with.size(), without.size() + 1);
  // this test binary holds the library: its directory first, then its install layout, then the
  // build tree (where the modules are) and the install tree
  const fs::path self = fs::read_symlink("/proc/self/exe").parent_path();
  ASSERT_GE(without.size(), 3u);
  EXPECT_EQ(without.front().filename(), "m.so");
  EXPECT_TRUE(fs::equivalent(without.front().parent_path(), self)) << without.front();  // however the binary was named
  bool build = false;
  for (const fs::path& c : without) {
    EXPECT_EQ(c.filename(), "m.so");
    build = build || fs::equivalent(c.parent_path(), kBuildDir);
  }
  EXPECT_TRUE(build);
}

TEST(Modules, ALoaderThatFindsNothingSaysWhereItLookedAndWhy) {
  const std::string m = thrown([] {
    detail::load_module_symbol({"/nonexistent/rcgain_ipopt.so", kBuildDir / "rcgain_http.so"}, detail::kIpoptSolveSymbol,
                               "the Ipopt module rcgain_ipopt.so");
  });
  EXPECT_NE(m.find("cannot load the Ipopt module rcgain_ipopt.so"), std::string::npos) << m;
  EXPECT_NE(m.find("/nonexistent/rcgain_ipopt.so: not there"), std::string::npos) << m;
  EXPECT_NE(m.find("rcgain_http.so: no symbol rcgain_ipopt_solve"), std::string::npos) << m;
  EXPECT_NE(m.find("RCGAIN_MODULE_DIR"), std::string::npos) << m;  // what to do
}

TEST(Modules, AModuleBuiltForAnotherVersionIsRefused) {
  // the module's own answer, as the library's check reads it, is this build's
  void* h = ::dlopen((kBuildDir / detail::kIpoptModuleFile).c_str(), RTLD_NOW | RTLD_LOCAL);
  ASSERT_NE(h, nullptr) << ::dlerror();
  auto abi = reinterpret_cast<const char* (*)()>(::dlsym(h, detail::kIpoptAbiSymbol));
  ASSERT_NE(abi, nullptr);
  EXPECT_EQ(std::string(abi()), detail::ipopt_module_abi());
  EXPECT_NE(std::string(abi()).find(std::string("rcgain ") + RCGAIN_VERSION), std::string::npos);
  // a copy whose check fails is passed over, with the reason
  const std::string m = thrown([] {
    detail::load_module_symbol({kBuildDir / detail::kIpoptModuleFile}, detail::kIpoptSolveSymbol, "the Ipopt module",
                               [](void*) { return std::string("built for rcgain 0.0.1"); });
  });
  EXPECT_NE(m.find("rcgain_ipopt.so: built for rcgain 0.0.1"), std::string::npos) << m;
}

TEST(Modules, IpoptSolvesThroughItsModule) {
  // min (x − 1)² + (y − 2)² subject to x + y ≤ 2, 0 ≤ x, y ≤ 3: (0.5, 1.5), f = 0.5
  SmoothProblem p;
  p.n = 2;
  p.lo = {0, 0};
  p.hi = {3, 3};
  p.x0 = {0.2, 0.2};
  p.scale = {1, 1};
  p.f = [](const double* x, double* g) {
    if (g) {
      g[0] = 2 * (x[0] - 1);
      g[1] = 2 * (x[1] - 2);
    }
    return (x[0] - 1) * (x[0] - 1) + (x[1] - 2) * (x[1] - 2);
  };
  SmoothConstraint c;
  c.name = "sum";
  c.hi = 2;
  c.g = [](const double* x, double* g) {
    if (g) g[0] = g[1] = 1;
    return x[0] + x[1];
  };
  p.constraints.push_back(c);
  const SolverSummary s = solve_ipopt(p, 1e-10, 200);
  ASSERT_TRUE(s.success) << s.status;
  EXPECT_EQ(s.solver, "ipopt");
  ASSERT_EQ(s.x.size(), 2u);
  EXPECT_NEAR(s.x[0], 0.5, 1e-7);
  EXPECT_NEAR(s.x[1], 1.5, 1e-7);
  EXPECT_NEAR(s.f, 0.5, 1e-9);
  EXPECT_GT(s.iterations, 0);
  // Ipopt is in the process now, loaded by the module (the test binary does not link it)
  EXPECT_NE(::dlopen("libipopt.so.1", RTLD_NOW | RTLD_NOLOAD), nullptr);
}
