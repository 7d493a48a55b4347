// Hardening: no user text is ever run by a shell.
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "rcgain/error.hpp"
#include "rcgain/io.hpp"
#include "rcgain/json_field.hpp"
#include "rcgain/robot.hpp"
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

/// The InputError a JSON text raises (or fails the test).
InputError json_error(const std::string& text) {
  try {
    parse_json(text, "in.json");
  } catch (const InputError& e) {
    return e;
  }
  ADD_FAILURE() << "accepted: " << text.substr(0, 80);
  return InputError("", "", "");
}

TEST(Hardening, JsonNumberOutOfRangeNamesTheField) {
  // 1e999 escaped as "internal error", exit 3, with no file or field
  const InputError e = json_error(R"({"joints": [{"link": {"mass": 1e999}}]})");
  EXPECT_EQ(e.file(), "in.json");
  EXPECT_EQ(e.pointer(), "/joints/0/link/mass");
  EXPECT_NE(e.reason().find("out of range"), std::string::npos) << e.reason();
  // through a robot file and the CLI: exit 2, not 3
  std::string text = read_file(test::data_path("robots/paper-3dof.json"));
  text.replace(text.find("17.4"), 4, "1e999");
  const fs::path dir = fs::temp_directory_path() / ("rcgain_hard_num_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::ofstream((dir / "r.json").string()) << text;
  const int status = std::system((std::string(RCGAIN_CLI) + " dynamics --robot " + (dir / "r.json").string() +
                                  " --q 0,0,0 >" + (dir / "o.txt").string() + " 2>" + (dir / "e.txt").string())
                                     .c_str());
  EXPECT_EQ(WEXITSTATUS(status), 2);
  const std::string err = read_file((dir / "e.txt").string());
  EXPECT_NE(err.find("/joints/1/link/mass"), std::string::npos) << err;
  fs::remove_all(dir);
}

TEST(Hardening, DuplicateJsonKeysAreRefused) {
  // nlohmann keeps the last silently; a certifying tool must not guess which one was meant
  const InputError e = json_error(R"({"a": 1, "b": [{"x": 1}, {"x": 2, "y": 3, "x": 4}], "c": 2})");
  EXPECT_EQ(e.pointer(), "/b/1/x");
  EXPECT_NE(e.reason().find("duplicate key"), std::string::npos);
  EXPECT_EQ(json_error(R"({"gravity": [0, 0, -9.8], "gravity": [0, 0, 9.8]})").pointer(), "/gravity");
  EXPECT_EQ(json_error(R"({"a/b~c": {"k": 1, "k": 2}})").pointer(), "/a~1b~0c/k");
  // the same key in different objects is fine
  EXPECT_NO_THROW(parse_json(R"({"a": {"k": 1}, "b": {"k": 2}, "c": [{"k": 1}, {"k": 2}]})", "ok.json"));
}

TEST(Hardening, JsonSyntaxErrorsReadAsOneCleanLine) {
  // no library exception id, no raw bytes, no screen-long echo
  const InputError e = json_error("{\"a\": \x01\xff" + std::string(100000, 'x') + "}");
  EXPECT_EQ(e.reason().find("[json.exception"), std::string::npos) << e.reason();
  EXPECT_LE(std::string(e.what()).size(), 240u);
  for (char c : std::string(e.what())) EXPECT_TRUE(c >= 0x20 && c < 0x7f) << int(c);
}

TEST(Hardening, DeepNestingIsRefusedByEveryReaderNotACrash) {
  // 10⁵ levels overflowed the stack of whatever read the document after the parser (a SIGSEGV in
  // certify); 257 levels are refused at parse time, 256 parse
  const InputError e = json_error(std::string(100000, '[') + std::string(100000, ']'));
  EXPECT_NE(e.reason().find("nested deeper than 256 levels"), std::string::npos) << e.reason();
  EXPECT_LE(std::string(e.what()).size(), 240u);
  EXPECT_NO_THROW(parse_json(std::string(256, '[') + std::string(256, ']'), "ok.json"));
  EXPECT_THROW(parse_json(std::string(257, '[') + std::string(257, ']'), "deep.json"), InputError);
  std::string objects;  // {"a":{"a":…1…}} 300 deep: objects count as arrays do
  for (int i = 0; i < 300; ++i) objects += "{\"a\":";
  objects += "1" + std::string(300, '}');
  EXPECT_THROW(parse_json(objects, "deep.json"), InputError);
  // through every command that reads a case or a gain set: exit 2, the file named, nothing written
  const fs::path dir = test::private_temp("deep");
  fs::create_directories(dir);
  const std::string deep = (dir / "deep.json").string(), out = (dir / "out.json").string();
  write_file_atomic(deep, std::string(100000, '[') + std::string(100000, ']'));
  for (const std::string& args : {"certify " + deep + " --json " + out, "simulate " + deep + " --json " + out,
                                  "verify " + deep + " --json " + out, "bounds --case " + deep + " --json " + out,
                                  "tune " + deep + " --no-plots --out " + (dir / "o").string(),
                                  "dynamics --robot " + deep + " --q 0 --json " + out}) {
    SCOPED_TRACE(args);
    const test::CliRun r = test::rcgain_cli(args, dir);
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_NE(r.err.find(deep), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out));
  }
  fs::remove_all(dir);
}

TEST(Hardening, FileReferencesThatNeverEndAreRefusedAtOnce) {
  // a FIFO (which blocked forever), /dev/zero and a 2 GB sparse file (read whole, then bad_alloc,
  // exit 4), named as a case's bounds, as --bounds, as a robot: exit 2 naming the file, at once
  const fs::path dir = test::private_temp("never_end");
  fs::create_directories(dir);
  const std::string fifo = (dir / "fifo.json").string(), sparse = (dir / "sparse.json").string();
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  {
    std::ofstream f(sparse, std::ios::binary);
  }
  ASSERT_EQ(::truncate(sparse.c_str(), 2ll << 30), 0);
  for (const std::string& bad : {fifo, std::string("/dev/zero"), sparse}) {
    SCOPED_TRACE(bad);
    try {
      read_file(bad);
      ADD_FAILURE() << "read";
    } catch (const InputError& e) {
      EXPECT_EQ(e.file(), bad);
      EXPECT_TRUE(e.reason().find("not a regular file") != std::string::npos || e.reason().find("at most 64 MiB") != std::string::npos)
          << e.reason();
    }
    // a case whose bounds file is it, the same through --bounds, and a robot
    nlohmann::json c = nlohmann::json::parse(read_file(test::data_path("cases/ur5.json")));
    c["robot"] = test::data_path("robots/ur5.urdf");
    c["bounds"] = bad;
    const std::string case_file = (dir / "case.json").string();
    write_file_atomic(case_file, c.dump());
    const auto t0 = std::chrono::steady_clock::now();
    for (const std::string& args : {"certify " + case_file, "certify " + test::data_path("cases/paper.json") + " --bounds " + bad,
                                    "dynamics --robot " + bad + " --q 0"}) {
      const test::CliRun r = test::rcgain_cli(args, dir);
      EXPECT_EQ(r.code, 2) << args << ": " << r.err;
      EXPECT_NE(r.err.find(bad), std::string::npos) << r.err;
    }
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 20.0);
  }
  fs::remove_all(dir);
}

TEST(Hardening, FileNamesInAnyEncodingAreWrittenAndNamedOnOneLine) {
  // a case under a name that is not UTF-8 (Latin-1 "é", 0xE9): a valid input, certified, its JSON
  // written with U+FFFD for the byte (it gave exit 4, nlohmann's type_error 316); a newline in a
  // missing file's name is written \x0a, the error on one line
  const fs::path dir = test::private_temp("names");
  fs::create_directories(dir);
  nlohmann::json c = nlohmann::json::parse(read_file(test::data_path("cases/paper.json")));
  c["robot"] = test::data_path("robots/paper-3dof.json");
  const std::string latin1 = (dir / "caf\xe9.json").string(), out = (dir / "out.json").string();
  write_file_atomic(latin1, c.dump());
  const test::CliRun r = test::rcgain_cli("certify '" + latin1 + "' --quiet --json " + out, dir);
  EXPECT_EQ(r.code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(read_file(out));  // valid UTF-8 throughout
  EXPECT_NE(j.dump().find("caf\xef\xbf\xbd.json"), std::string::npos);  // U+FFFD where 0xE9 was
  const std::string newline = (dir / "two\nlines.json").string();
  const test::CliRun m = test::rcgain_cli("certify '" + newline + "'", dir);
  EXPECT_EQ(m.code, 2);
  EXPECT_NE(m.err.find("two\\x0alines.json"), std::string::npos) << m.err;
  EXPECT_EQ(std::count(m.err.begin(), m.err.end(), '\n'), 1) << m.err;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace rcgain
