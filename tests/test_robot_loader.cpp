// Robot loader: every invalid input is rejected with the file, the field (JSON pointer) and the
// reason; through the command line it exits 2 and writes nothing (an existing output file stays).
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <sys/wait.h>

#include "rcgain/case.hpp"
#include "rcgain/derivatives.hpp"
#include "rcgain/dynamics.hpp"
#include "rcgain/error.hpp"
#include "rcgain/model.hpp"
#include "rcgain/robot.hpp"
#include "rcgain/io.hpp"
#include "test_util.hpp"

namespace fs = std::filesystem;

namespace rcgain {
namespace {

struct CliResult {
  int code;
  std::string out, err;
};

CliResult run_cli(const std::string& args) {
  fs::path dir = fs::temp_directory_path() / ("rcgain_cli_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::string out = (dir / "stdout").string(), err = (dir / "stderr").string();
  int status = std::system((std::string(RCGAIN_CLI) + " " + args + " >" + out + " 2>" + err).c_str());
  CliResult r{WIFEXITED(status) ? WEXITSTATUS(status) : -1, read_file(out), read_file(err)};
  return r;
}

class TempDir {
 public:
  TempDir() {
    path_ = fs::temp_directory_path() / ("rcgain_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter_++));
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  fs::path path_;
  static inline int counter_ = 0;
};

void write_text(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

struct BadCase {
  const char* label;
  const char* pointer;  // field to change ("" = replace the text, see raw)
  nlohmann::json value;  // new value; null with remove=true deletes the field
  bool remove;
  const char* expect_pointer;
  const char* expect_reason;
};

const BadCase kBad[] = {
    {"missing mass", "/joints/1/link/mass", nullptr, true, "/joints/1/link/mass", "required field is missing"},
    {"negative mass", "/joints/0/link/mass", -1.0, false, "/joints/0/link/mass", "must be >= 0"},
    {"wrong type", "/joints/1/dh/a", "long", false, "/joints/1/dh/a", "must be a number, got a string"},
    {"not PSD", "/joints/2/link/inertia/xx", -0.5, false, "/joints/2/link/inertia", "not positive semidefinite"},
    {"unknown key", "/joints/0/stiffness", 3.0, false, "/joints/0/stiffness", "unknown field"},
    {"unknown top key", "/colour", "red", false, "/colour", "unknown field"},
    {"no joints", "/joints", nlohmann::json::array(), false, "/joints", "at least one joint"},
    {"bad convention", "/convention", "dh", false, "/convention", "standard-dh"},
    {"short gravity", "/gravity", {0.0, -9.81}, false, "/gravity", "array of 3 numbers"},
    {"prismatic", "/joints/0/type", "prismatic", false, "/joints/0/type", "unsupported joint type"},
    {"schema version", "/schema_version", 2, false, "/schema_version", "unsupported schema_version"},
    {"payload range", "/payload/mass", {{"min", 2.0}, {"max", 1.0}}, false, "/payload/mass", "min must not exceed max"},
    {"zero torque limit", "/joints/0/torque_limit", 0.0, false, "/joints/0/torque_limit", "must be > 0"},
    {"position limits", "/joints/0/position_limits", {1.0, -1.0}, false, "/joints/0/position_limits", "lo < hi"},
    {"duplicate name", "/joints/2/name", "shoulder_yaw", false, "/joints/2/name", "duplicate joint name"},
};

void PrintTo(const BadCase& c, std::ostream* os) { *os << c.label; }

class BadRobotJson : public ::testing::TestWithParam<BadCase> {};

TEST_P(BadRobotJson, RejectedWithFilePointerAndReason) {
  const BadCase& c = GetParam();
  nlohmann::json doc = nlohmann::json::parse(read_file(test::data_path("robots/paper-3dof.json")));
  nlohmann::json::json_pointer ptr(c.pointer);
  if (c.remove) doc[ptr.parent_pointer()].erase(ptr.back());
  else doc[ptr] = c.value;
  TempDir tmp;
  std::string file = tmp.file("bad.json");
  write_text(file, doc.dump(2));

  try {
    load_robot(file);
    FAIL() << "accepted " << c.label;
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), file);
    EXPECT_EQ(e.pointer(), c.expect_pointer);
    EXPECT_NE(e.reason().find(c.expect_reason), std::string::npos) << e.reason();
  }

  // Through the command line: exit 2, message with file and field, nothing written or overwritten.
  std::string out = tmp.file("out.json");
  CliResult r = run_cli("dynamics --robot " + file + " --q 0,0,0 --json " + out);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find(file), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(c.expect_pointer), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
  write_text(out, "previous");
  r = run_cli("dynamics --robot " + file + " --q 0,0,0 --json " + out);
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(read_file(out), "previous");
}

INSTANTIATE_TEST_SUITE_P(Cases, BadRobotJson, ::testing::ValuesIn(kBad), [](const auto& pinfo) {
  std::string s = pinfo.param.label;
  for (char& ch : s)
    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
  return s;
});

// A positive semidefinite inertia that violates the triangle inequality (published models carry
// them) is accepted with a warning naming the joint, the moments and the shortfall; --strict and
// RobotReadOptions::strict refuse it (exit 2, file and pointer, nothing written).
TEST(RobotJson, TriangleViolationWarnsAndStrictRefuses) {
  nlohmann::json doc = nlohmann::json::parse(read_file(test::data_path("robots/paper-3dof.json")));
  doc["joints"][1]["link"]["inertia"] = {{"xx", 0.1}, {"yy", 0.1}, {"zz", 0.5}};
  TempDir tmp;
  const std::string file = tmp.file("triangle.json");
  write_text(file, doc.dump(2));

  const Robot r = load_robot(file);
  ASSERT_EQ(r.warnings.size(), 1u);
  const InputWarning& w = r.warnings[0];
  EXPECT_EQ(w.file, file);
  EXPECT_EQ(w.pointer, "/joints/1/link/inertia");
  EXPECT_NE(w.reason.find("joint '" + r.joints[1].name + "'"), std::string::npos) << w.reason;
  EXPECT_NE(w.reason.find("principal moments 0.1, 0.1, 0.5"), std::string::npos) << w.reason;
  EXPECT_NE(w.reason.find("by 0.3 kg m^2"), std::string::npos) << w.reason;
  try {
    load_robot(file, RobotReadOptions{true});
    FAIL() << "strict accepted it";
  } catch (const InputError& e) {
    EXPECT_EQ(e.pointer(), "/joints/1/link/inertia");
    EXPECT_NE(e.reason().find("triangle inequality"), std::string::npos);
  }

  const std::string out = tmp.file("out.json");
  CliResult lenient = run_cli("dynamics --robot " + file + " --q 0,0,0 --json " + out);
  EXPECT_EQ(lenient.code, 0) << lenient.err;
  EXPECT_NE(lenient.err.find("rcgain: warning: " + file + ": /joints/1/link/inertia: joint"), std::string::npos)
      << lenient.err;
  EXPECT_TRUE(fs::exists(out));
  fs::remove(out);
  CliResult strict = run_cli("dynamics --robot " + file + " --q 0,0,0 --strict --json " + out);
  EXPECT_EQ(strict.code, 2) << strict.err;
  EXPECT_NE(strict.err.find("rcgain: error: " + file + ": /joints/1/link/inertia"), std::string::npos) << strict.err;
  EXPECT_FALSE(fs::exists(out));
  // a case naming that robot: the same through load_case
  nlohmann::json kase = nlohmann::json::parse(read_file(test::data_path("cases/paper.json")));
  kase["robot"] = file;
  const std::string case_file = tmp.file("case.json");
  write_text(case_file, kase.dump(2));
  EXPECT_EQ(load_case(case_file).robot.warnings.size(), 1u);
  EXPECT_THROW(load_case(case_file, RobotReadOptions{true}), InputError);
  CliResult certify = run_cli("certify " + case_file + " --constants reported --strict");
  EXPECT_EQ(certify.code, 2) << certify.err;
  EXPECT_NE(certify.err.find(file + ": /joints/1/link/inertia"), std::string::npos) << certify.err;
}

// Corke's mdl_puma560 as published (links 1 and 3 violate the triangle inequality): the Robotics
// Toolbox's own test values (robotics-toolbox-python tests/test_DHRobot.py, printed to 4 decimals,
// "numbers come from MATLAB") at qn = (0, pi/4, pi, 0, pi/4, 0): inertia (with the reflected motor
// inertia Jm G^2 on the diagonal), gravload, and coriolis at qd = (1, 2, 3, 1, 2, 3).
TEST(RobotJson, Puma560ReproducesTheRoboticsToolbox) {
  const Robot r = load_robot(test::data_path("robots/puma560.json"));
  ASSERT_EQ(r.warnings.size(), 2u);
  EXPECT_EQ(r.warnings[0].pointer, "/joints/0/link/inertia");
  EXPECT_EQ(r.warnings[1].pointer, "/joints/2/link/inertia");
  EXPECT_DOUBLE_EQ(r.joints[0].link.inertia.xx, 0.0);
  EXPECT_DOUBLE_EQ(r.joints[2].link.inertia.xx, 0.066);  // unaltered
  const double pi = 3.14159265358979323846;
  const double q[6] = {0, pi / 4, pi, 0, pi / 4, 0}, qd[6] = {1, 2, 3, 1, 2, 3};
  const double M_rtb[6][6] = {{3.6594, -0.4044, 0.1006, -0.0025, 0.0000, -0.0000},
                              {-0.4044, 4.4137, 0.3509, 0.0000, 0.0024, 0.0000},
                              {0.1006, 0.3509, 0.9378, 0.0000, 0.0015, 0.0000},
                              {-0.0025, 0.0000, 0.0000, 0.1925, 0.0000, 0.0000},
                              {0.0000, 0.0024, 0.0015, 0.0000, 0.1713, 0.0000},
                              {-0.0000, 0.0000, 0.0000, 0.0000, 0.0000, 0.1941}};
  const double g_rtb[6] = {-0.0000, 31.6399, 6.0351, 0.0000, 0.0283, 0};
  const double C_rtb[6][6] = {{-0.1735, -2.0494, -0.1178, -0.0002, -0.0045, 0.0001},
                              {0.6274, 1.1572, 1.9287, -0.0015, -0.0003, -0.0000},
                              {-0.3608, -0.7734, -0.0018, -0.0009, -0.0064, -0.0000},
                              {0.0011, 0.0005, -0.0001, 0.0002, 0.0002, -0.0001},
                              {-0.0002, 0.0028, 0.0046, -0.0002, -0.0000, -0.0000},
                              {0.0001, 0.0000, 0.0000, 0.0000, 0.0000, 0}};
  const Model model = build_model(r);
  Data data(6);
  const std::vector<double> M = mass_matrix(model, data, q);
  const std::vector<double> g = gravity_torque(model, data, q);
  DynamicsDerivatives<double> dd(model);
  std::vector<double> M2, dM;
  dd.mass_matrix_jacobian(q, M2, dM);
  const std::vector<double> C = coriolis_matrix(6, christoffel(6, dM), qd);
  // numpy's assert_array_almost_equal(decimal=4): |x - y| < 1.5e-4
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(g[i], g_rtb[i], 1.5e-4) << "gravload " << i;
    for (int j = 0; j < 6; ++j) {
      EXPECT_NEAR(M[i * 6 + j], M_rtb[i][j], 1.5e-4) << "inertia " << i << "," << j;
      EXPECT_NEAR(C[i * 6 + j], C_rtb[i][j], 1.5e-4) << "coriolis " << i << "," << j;
    }
  }
}

TEST(RobotJson, NanIsNotJson) {
  std::string text = read_file(test::data_path("robots/paper-3dof.json"));
  auto k = text.find("0.4318");
  text.replace(k, 6, "NaN");
  TempDir tmp;
  write_text(tmp.file("nan.json"), text);
  try {
    load_robot(tmp.file("nan.json"));
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(e.reason().find("not valid JSON"), std::string::npos);
  }
}

TEST(RobotJson, MissingFileAndBadOptions) {
  CliResult r = run_cli("dynamics --robot /nonexistent/robot.json --q 0,0,0");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("/nonexistent/robot.json"), std::string::npos);
  r = run_cli("dynamics --robot " + test::data_path("robots/paper-3dof.json") + " --q 0,0");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--q"), std::string::npos);
  EXPECT_NE(r.err.find("expected 3 values"), std::string::npos);
  r = run_cli("dynamics --robot " + test::data_path("robots/paper-3dof.json") + " --q 0,nan,0");
  EXPECT_EQ(r.code, 2);
  r = run_cli("dynamics --robot " + test::data_path("robots/paper-3dof.json") + " --q 0,0,0 --bogus 1");
  EXPECT_EQ(r.code, 2);
}

TEST(RobotJson, ParsesBundledValues) {
  Robot r = load_robot(test::data_path("robots/puma560.json"));
  ASSERT_EQ(r.dof(), 6);
  EXPECT_EQ(r.name, "puma560");
  EXPECT_DOUBLE_EQ(r.joints[1].link.mass, 17.4);
  EXPECT_DOUBLE_EQ(*r.joints[5].torque_limit, 21.3);
  EXPECT_NEAR(r.joints[0].armature(), 200e-6 * 62.6111 * 62.6111, 1e-15);
  EXPECT_DOUBLE_EQ(r.gravity.z, -9.81);
}

TEST(DynamicsCli, JsonOutputMatchesLibrary) {
  TempDir tmp;
  std::string out = tmp.file("dyn.json");
  CliResult r = run_cli("dynamics --robot " + test::data_path("robots/paper-3dof.json") +
                        " --q 0.1,0.2,0.3 --qd 1,-1,0.5 --json " + out);
  ASSERT_EQ(r.code, 0) << r.err;
  nlohmann::json j = nlohmann::json::parse(read_file(out));
  ASSERT_EQ(j["M"].size(), 3u);
  // M33 = m3 l3²/3 + m l3² for the paper arm, independent of q
  EXPECT_NEAR(j["M"][2][2].get<double>(), 4.8 * 0.4331 * 0.4331 / 3 + 0.5 * 0.4331 * 0.4331, 1e-13);
  EXPECT_NEAR(j["g"][0].get<double>(), 0.0, 1e-13);
  EXPECT_EQ(j["C_qd"].size(), 3u);
}

// URDF rejections name the joint or link.
struct BadUrdf {
  const char* label;
  const char* from;
  const char* to;
  const char* expect_pointer;
  const char* expect_reason;
};

const BadUrdf kBadUrdf[] = {
    {"prismatic", "<joint name=\"elbow\" type=\"revolute\">", "<joint name=\"elbow\" type=\"prismatic\">",
     "/robot/joint[@name='elbow']", "prismatic"},
    {"floating", "<joint name=\"elbow\" type=\"revolute\">", "<joint name=\"elbow\" type=\"floating\">",
     "/robot/joint[@name='elbow']", "floating"},
    {"not PSD", "<inertia ixx=\"0.0\" iyy=\"0.0750", "<inertia ixx=\"-1.0\" iyy=\"0.0750", "/robot/link[@name='link3']/inertial",
     "positive semidefinite"},
    {"branching", "</robot>",
     "  <link name=\"extra\"/>\n  <joint name=\"second_arm\" type=\"continuous\">\n    <parent link=\"link2\"/>\n"
     "    <child link=\"extra\"/>\n    <axis xyz=\"0 0 1\"/>\n  </joint>\n</robot>",
     "/robot/joint[@name=", "branching tree"},
    {"gravity", "<rcgain gravity=\"0 0 -9.8\"/>", "<rcgain gravity=\"0 0\"/>", "/robot/rcgain/@gravity", "three finite numbers"},
    // urdfdom drops an <inertial> whose mass it cannot read (the link would load massless) and
    // takes a negative effort: both are refused against the XML itself
    {"mass not a number", "<mass value=\"17.4\"/>", "<mass value=\"heavy\"/>",
     "/robot/link[@name='link2']/inertial/mass/@value", "not a finite number"},
    {"mass trailing junk", "<mass value=\"17.4\"/>", "<mass value=\"17.4kg\"/>",
     "/robot/link[@name='link2']/inertial/mass/@value", "not a finite number"},
    {"mass negative", "<mass value=\"17.4\"/>", "<mass value=\"-17.4\"/>", "/robot/link[@name='link2']/inertial/mass/@value",
     ">= 0"},
    {"mass missing", "<mass value=\"17.4\"/>", "", "/robot/link[@name='link2']/inertial/mass", "needs a <mass"},
    {"inertia nan", "iyy=\"0.270354298\" izz", "iyy=\"nan\" izz", "/robot/link[@name='link2']/inertial/inertia/@iyy",
     "not a finite number"},
    {"effort negative", "effort=\"186.4\"", "effort=\"-186.4\"", "/robot/joint[@name='shoulder_pitch']/limit/@effort", ">= 0"},
    {"effort not a number", "effort=\"186.4\"", "effort=\"lots\"", "/robot/joint[@name='shoulder_pitch']/limit/@effort",
     "not a finite number"},
    {"axis two numbers", "<axis xyz=\"0 0 1\"/>\n    <limit lower=\"-3.141592653589793\" upper=\"3.141592653589793\" effort=\"89.4\"",
     "<axis xyz=\"0 1\"/>\n    <limit lower=\"-3.141592653589793\" upper=\"3.141592653589793\" effort=\"89.4\"",
     "/robot/joint[@name='elbow']/axis/@xyz", "needs 3 numbers"},
    {"origin inf", "<origin xyz=\"0.4318 0.0 0.0\"", "<origin xyz=\"inf 0.0 0.0\"", "/robot/joint[@name='elbow']/origin/@xyz",
     "not a finite number"},
    {"damping not a number", "<axis xyz=\"0 0 1\"/>\n    <limit lower=\"-3.141592653589793\" upper=\"3.141592653589793\" effort=\"89.4\" velocity=\"3.15\"/>",
     "<axis xyz=\"0 0 1\"/>\n    <limit lower=\"-3.141592653589793\" upper=\"3.141592653589793\" effort=\"89.4\" velocity=\"3.15\"/>\n    <dynamics damping=\"x\"/>",
     "/robot/joint[@name='elbow']/dynamics/@damping", "not a finite number"},
};

void PrintTo(const BadUrdf& c, std::ostream* os) { *os << c.label; }

class BadRobotUrdf : public ::testing::TestWithParam<BadUrdf> {};

TEST_P(BadRobotUrdf, RejectedNamingTheElement) {
  const BadUrdf& c = GetParam();
  std::string text = read_file(test::data_path("robots/paper-3dof.urdf"));
  auto k = text.find(c.from);
  ASSERT_NE(k, std::string::npos) << c.from;
  text.replace(k, std::string(c.from).size(), c.to);
  TempDir tmp;
  std::string file = tmp.file("bad.urdf");
  write_text(file, text);
  try {
    load_robot(file);
    FAIL() << "accepted " << c.label;
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), file);
    EXPECT_NE(e.pointer().find(c.expect_pointer), std::string::npos) << e.pointer();
    EXPECT_NE(e.reason().find(c.expect_reason), std::string::npos) << e.reason();
  }
  CliResult r = run_cli("dynamics --robot " + file + " --q 0,0,0 --json " + tmp.file("o.json"));
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_FALSE(fs::exists(tmp.file("o.json")));
}

TEST(RobotUrdf, TriangleViolationWarnsOnceNamingLinkAndJoint) {
  std::string text = read_file(test::data_path("robots/paper-3dof.urdf"));
  const std::string from = "<inertia ixx=\"0.0\" iyy=\"0.0750";
  auto k = text.find(from);
  ASSERT_NE(k, std::string::npos);
  text.replace(k, from.size(), "<inertia ixx=\"0.0\" iyy=\"0.0150");  // 0 + 0.015030244 < 0.075030244
  TempDir tmp;
  const std::string file = tmp.file("triangle.urdf");
  write_text(file, text);
  const Robot r = load_robot(file);
  ASSERT_EQ(r.warnings.size(), 1u);  // the link's own inertial; not again for the merged body
  EXPECT_EQ(r.warnings[0].pointer, "/robot/link[@name='link3']/inertial/inertia");
  EXPECT_NE(r.warnings[0].reason.find("joint '" + r.joints[2].name + "'"), std::string::npos) << r.warnings[0].reason;
  EXPECT_NE(r.warnings[0].reason.find("by 0.06 kg m^2"), std::string::npos) << r.warnings[0].reason;
  EXPECT_THROW(load_robot(file, RobotReadOptions{true}), InputError);
}

INSTANTIATE_TEST_SUITE_P(Cases, BadRobotUrdf, ::testing::ValuesIn(kBadUrdf), [](const auto& pinfo) {
  std::string s = pinfo.param.label;
  for (char& ch : s)
    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
  return s;
});

}  // namespace
}  // namespace rcgain
