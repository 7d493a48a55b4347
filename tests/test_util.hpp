// Helpers shared by the tests: bundled robots, random states, comparisons.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <random>

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>
#include <string>
#include <vector>

#include "rcgain/io.hpp"
#include "rcgain/robot.hpp"

namespace rcgain::test {

inline std::string data_path(const std::string& rel) { return std::string(RCGAIN_DATA_DIR) + "/" + rel; }

/// A path in the temp directory private to this process: ctest runs each test in its own process,
/// in parallel, so fixed names there race.
inline std::string private_temp(const std::string& stem) {
  return ::testing::TempDir() + "/" + stem + "_" + std::to_string(::getpid());
}

#ifdef RCGAIN_CLI
struct CliRun {
  int code;
  std::string out, err;
};

/// Runs the rcgain command with `args` (shell-quoted by the caller), capturing stdout and stderr
/// in `dir`.
inline CliRun rcgain_cli(const std::string& args, const std::filesystem::path& dir) {
  const std::string o = (dir / "stdout.txt").string(), e = (dir / "stderr.txt").string();
  const int status = std::system((std::string(RCGAIN_CLI) + " " + args + " >" + o + " 2>" + e).c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, read_file(o), read_file(e)};
}
#endif

/// Every bundled robot file.
inline std::vector<std::string> bundled_robots() {
  return {"robots/paper-3dof.json", "robots/puma560.json", "robots/paper-3dof.urdf", "robots/ur5.urdf",
          "robots/panda.json", "robots/iiwa14.urdf"};
}

inline std::vector<double> random_vector(std::mt19937& rng, int n, double lo, double hi) {
  std::uniform_real_distribution<double> u(lo, hi);
  std::vector<double> v(n);
  for (double& x : v) x = u(rng);
  return v;
}

/// max |a_i| over a vector.
inline double max_abs(const std::vector<double>& a) {
  double m = 0;
  for (double x : a) m = std::max(m, std::abs(x));
  return m;
}

}  // namespace rcgain::test
