// Case files: every invalid field is rejected with the file, the JSON pointer and the reason;
// through the command line with exit code 2 and nothing written.
#include <cstdlib>
#include <filesystem>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <sys/wait.h>

#include "rcgain/case.hpp"
#include "rcgain/error.hpp"
#include "rcgain/io.hpp"
#include "rcgain/case_simulation.hpp"
#include "rcgain/simulate.hpp"
#include "test_util.hpp"

namespace fs = std::filesystem;

namespace rcgain {
namespace {

struct BadField {
  const char* label;
  const char* pointer;
  nlohmann::json value;
  const char* expect_pointer;
  const char* expect_reason;
};

const BadField kBad[] = {
    {"negative alpha", "/gains/alpha", -1.0, "/gains/alpha", "must be > 0"},
    {"Kp wrong length", "/gains/Kp", {1.0, 2.0}, "/gains/Kp", "3 diagonal values"},
    {"Kd not a number", "/gains/Kd", "big", "/gains/Kd", "must be an array"},
    {"unknown gains key", "/gains/Ki", 3.0, "/gains/Ki", "unknown field"},
    {"N negative", "/gains/N", -2, "/gains/N", "0..1000"},
    {"omega and period", "/reference/period", 6.0, "/reference", "exactly one of"},
    {"term joint", "/reference/terms/0/joint", 7, "/reference/terms/0/joint", "joint must be 1..3"},
    {"reported negative", "/reported_constants/kg", -3.0, "/reported_constants/kg", "must be > 0"},
    {"unknown case key", "/gain", 1.0, "/gain", "unknown field"},
    {"missing robot file", "/robot", "no/such/robot.json", "", "cannot open file"},
    {"ct gains length", "/ct_gains/Kp", {1.0}, "/ct_gains/Kp", "3 diagonal values"},
    {"tuning bounds", "/tuning/bounds/Kp", {5.0, 1.0}, "/tuning/bounds/Kp", "lo < hi"},
};

const BadField kBadSimulation[] = {
    {"unknown simulation key", "/simulation/tend", 5.0, "/simulation/tend", "unknown field"},
    {"negative friction", "/simulation/friction/viscous", -1.0, "/simulation/friction", "must be >= 0"},
    {"integrator", "/simulation/integrator", "euler", "/simulation/integrator", "\"rk4\", \"dopri5\" or \"rosw\""},
    {"scenario kind", "/simulation/scenarios/0/initial", "flying", "/simulation/scenarios/0/initial", "\"rest\", \"moving\""},
    {"torque margin", "/simulation/torque_margin", 1.5, "/simulation/torque_margin", "below 1"},
    {"disturbance joint", "/simulation/disturbance", {{{"joint", 9}, {"k", 1}, {"amplitude", 1.0}}},
     "/simulation/disturbance/0/joint", "joint must be"},
};

void PrintTo(const BadField& b, std::ostream* os) { *os << b.label; }

std::string write_case(const BadField& b, const std::string& dir) {
  nlohmann::json doc = nlohmann::json::parse(read_file(test::data_path("cases/paper.json")));
  doc["robot"] = test::data_path("robots/paper-3dof.json");
  if (std::string(b.pointer) == "/robot") doc["robot"] = "no/such/robot.json";
  else doc[nlohmann::json::json_pointer(b.pointer)] = b.value;
  std::string file = dir + "/bad.json";
  write_file_atomic(file, doc.dump(2));
  return file;
}

int run(const std::string& args, std::string* err) {
  std::string e = test::private_temp("case_err.txt");
  int status = std::system((std::string(RCGAIN_CLI) + " " + args + " >/dev/null 2>" + e).c_str());
  *err = read_file(e);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

class BadCase : public ::testing::TestWithParam<BadField> {};

TEST_P(BadCase, RejectedWithFilePointerAndReason) {
  const BadField& b = GetParam();
  std::string dir = test::private_temp("rcgain_badcase");
  fs::create_directories(dir);
  std::string file = write_case(b, dir);
  try {
    load_case(file);
    FAIL() << "accepted " << b.label;
  } catch (const InputError& e) {
    EXPECT_NE(e.pointer().find(b.expect_pointer), std::string::npos) << e.what();
    EXPECT_NE(e.reason().find(b.expect_reason), std::string::npos) << e.what();
  }
  std::string out = dir + "/cert.json", err;
  fs::remove(out);
  EXPECT_EQ(run("certify " + file + " --constants reported --json " + out, &err), 2);
  EXPECT_NE(err.find("error: "), std::string::npos);
  EXPECT_FALSE(fs::exists(out));
}

INSTANTIATE_TEST_SUITE_P(Fields, BadCase, ::testing::ValuesIn(kBad), [](const auto& pinfo) {
  std::string s = pinfo.param.label;
  for (char& ch : s)
    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
  return s;
});

class BadSimulation : public ::testing::TestWithParam<BadField> {};

TEST_P(BadSimulation, RejectedWithFilePointerAndReason) {
  const BadField& b = GetParam();
  std::string dir = test::private_temp("rcgain_badsim");
  fs::create_directories(dir);
  std::string file = write_case(b, dir);
  Case c = load_case(file);
  try {
    case_simulation(c);
    FAIL() << "accepted " << b.label;
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), file);
    EXPECT_NE(e.pointer().find(b.expect_pointer), std::string::npos) << e.what();
    EXPECT_NE(e.reason().find(b.expect_reason), std::string::npos) << e.what();
  }
  std::string csv = dir + "/sim.csv", err;
  fs::remove(csv);
  EXPECT_EQ(run("simulate " + file + " --csv " + csv, &err), 2);
  EXPECT_NE(err.find(b.expect_pointer), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(csv));
}

INSTANTIATE_TEST_SUITE_P(Fields, BadSimulation, ::testing::ValuesIn(kBadSimulation), [](const auto& pinfo) {
  std::string s = pinfo.param.label;
  for (char& ch : s)
    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
  return s;
});

TEST(CaseCli, UnknownOptionsAndBadGridsExitTwo) {
  std::string err;
  EXPECT_EQ(run("simulate " + test::data_path("cases/paper.json") + " --controller lqr", &err), 2);
  EXPECT_EQ(run("simulate " + test::data_path("cases/paper.json") + " --t-end -3", &err), 2);
  EXPECT_EQ(run("tune " + test::data_path("cases/paper.json") + " --solver gurobi", &err), 2);
  EXPECT_EQ(run("bounds --robot " + test::data_path("robots/paper-3dof.json") + " --tol 0", &err), 2);
  EXPECT_EQ(run("frobnicate", &err), 2);
}

}  // namespace
}  // namespace rcgain
