// Issue 14 (hardening), the parts done so far: no user text is ever run by a shell.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include "rcgain/io.hpp"
#include "test_util.hpp"

namespace rcgain {
namespace {

namespace fs = std::filesystem;

TEST(Hardening, TuneOutputDirectoryIsNeverPastedIntoAShell) {
  // `tune --out 'o;touch PWNED;x'` used to run touch through std::system in the plot step
  const fs::path dir = fs::temp_directory_path() / ("rcgain_hard_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string out = "o;touch PWNED;x y";
  const std::string cmd = "cd '" + dir.string() + "' && " + RCGAIN_CLI + " tune " + test::data_path("cases/paper.json") +
                          " --quiet --out 'o;touch PWNED;x y' >log.txt 2>&1";
  const int status = std::system(cmd.c_str());
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << read_file((dir / "log.txt").string());
  EXPECT_FALSE(fs::exists(dir / "PWNED"));
  EXPECT_FALSE(fs::exists(dir / "o"));
  EXPECT_TRUE(fs::exists(dir / out / "certified_gains.json"));
  // the plots, run with an argument vector, cope with the space and the semicolons
  if (std::system("/usr/bin/python3 -c 'import matplotlib' >/dev/null 2>&1") == 0) {
    EXPECT_TRUE(fs::exists(dir / out / "fig1-contour.png")) << read_file((dir / "log.txt").string());
    EXPECT_TRUE(fs::exists(dir / out / "fig2-tracking.png")) << read_file((dir / "log.txt").string());
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace rcgain
