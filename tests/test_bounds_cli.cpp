// A time limit is not an error (bounds writes its JSON and exits 3), bounds files feed
// certify, design and tune (--bounds FILE, checked against the robot's SHA-256), outputs are
// checked writable before any work.
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <sys/wait.h>

#include "rcgain/io.hpp"
#include "test_util.hpp"

namespace rcgain {
namespace {

namespace fs = std::filesystem;

using test::CliRun;
using test::rcgain_cli;

TEST(BoundsCli, TimeLimitWritesSoundIncompleteBoundsAndExitsThree) {
  const fs::path dir = test::private_temp("bounds_cli_limit");
  fs::create_directories(dir);
  const std::string json = (dir / "b.json").string();
  // puma560 at 1e-9 needs far more than 0.3 s
  const CliRun r = rcgain_cli("bounds --robot " + test::data_path("robots/puma560.json") + " --tol 1e-9 --max-seconds 0.3 --quiet --json " + json, dir);
  ASSERT_EQ(r.code, 3) << r.out << r.err;
  EXPECT_NE(r.err.find("incomplete within --max-seconds"), std::string::npos) << r.err;
  const nlohmann::json j = nlohmann::json::parse(read_file(json));
  EXPECT_FALSE(j["complete"].get<bool>());
  ASSERT_FALSE(j["incomplete"].empty());
  for (const auto& name : j["incomplete"]) EXPECT_NE(r.err.find(name.get<std::string>()), std::string::npos);
  EXPECT_TRUE(j["mass_matrix_positive"]["proved"].get<bool>());
  for (auto& [name, c] : j["constants"].items()) {
    if (c.contains("upper")) EXPECT_GE(c["upper"].get<double>(), c["attained"].get<double>()) << name;
    else EXPECT_LE(c["lower"].get<double>(), c["attained"].get<double>()) << name;
  }
  fs::remove_all(dir);
}

TEST(BoundsCli, BoundsFileFeedsCertifyAndIsCheckedAgainstTheRobot) {
  const fs::path dir = test::private_temp("bounds_cli_file");
  fs::create_directories(dir);
  const std::string paper_bounds = (dir / "paper.json").string(), puma_bounds = (dir / "puma.json").string();
  // the paper case is certified in the paper's form (its "bounds_form")
  ASSERT_EQ(rcgain_cli("bounds --robot " + test::data_path("robots/paper-3dof.json") + " --form paper --quiet --json " + paper_bounds, dir).code, 0);
  const std::string kase = test::data_path("cases/paper.json");
  const std::string direct = (dir / "direct.json").string(), viafile = (dir / "viafile.json").string();
  ASSERT_EQ(rcgain_cli("certify " + kase + " --quiet --json " + direct, dir).code, 0);
  const CliRun r = rcgain_cli("certify " + kase + " --quiet --bounds " + paper_bounds + " --json " + viafile, dir);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("bounds     from " + paper_bounds + ", complete"), std::string::npos) << r.out;
  const nlohmann::json a = nlohmann::json::parse(read_file(direct)), b = nlohmann::json::parse(read_file(viafile));
  EXPECT_EQ(a["gamma"].get<double>(), b["gamma"].get<double>());  // the same constants, to the last bit
  EXPECT_EQ(b["bounds"]["file"].get<std::string>(), paper_bounds);
  EXPECT_TRUE(a["bounds"]["file"].is_null());
  // bounds of another robot: refused naming the field, nothing written
  ASSERT_EQ(rcgain_cli("bounds --robot " + test::data_path("robots/puma560.json") + " --tol 1e-2 --quiet --json " + puma_bounds, dir).code, 0);
  const std::string refused = (dir / "refused.json").string();
  const CliRun w = rcgain_cli("certify " + kase + " --quiet --bounds " + puma_bounds + " --json " + refused, dir);
  EXPECT_EQ(w.code, 2);
  EXPECT_NE(w.err.find(puma_bounds + ": /robot/sha256"), std::string::npos) << w.err;
  EXPECT_FALSE(fs::exists(refused));
  // an incomplete (sound, looser) bounds file is accepted and said to be incomplete
  nlohmann::json loose = nlohmann::json::parse(read_file(paper_bounds));
  loose["constants"]["kM"]["upper"] = 2 * loose["constants"]["kM"]["upper"].get<double>();
  loose["constants"]["kM"]["complete"] = false;
  const std::string loose_file = (dir / "loose.json").string(), loose_cert = (dir / "loose_cert.json").string();
  std::ofstream(loose_file) << loose.dump(2);
  const CliRun l = rcgain_cli("certify " + kase + " --quiet --bounds " + loose_file + " --json " + loose_cert, dir);
  EXPECT_EQ(l.code, 0) << l.err;
  EXPECT_NE(l.out.find("INCOMPLETE (sound but looser, stopped by the time limit): kM"), std::string::npos) << l.out;
  const nlohmann::json lc = nlohmann::json::parse(read_file(loose_cert));
  EXPECT_FALSE(lc["bounds"]["complete"].get<bool>());
  EXPECT_EQ(lc["bounds"]["incomplete"], nlohmann::json::array({"kM"}));
  EXPECT_GT(lc["c1"].get<double>(), b["c1"].get<double>());  // the looser kM enters c1 (18)
  // a bounds file whose upper bound is below its attained value is no bound
  loose["constants"]["kg"]["upper"] = 0.5 * loose["constants"]["kg"]["attained"].get<double>();
  std::ofstream(loose_file) << loose.dump(2);
  const CliRun bad = rcgain_cli("certify " + kase + " --quiet --bounds " + loose_file, dir);
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("/constants/kg/upper"), std::string::npos) << bad.err;
  fs::remove_all(dir);
}

// A case may name its robot's bounds file ("bounds"): certify (and verify, design, tune, pareto,
// serve) take it when no --bounds, --tol or --max-seconds asks otherwise. The bundled arms' cases
// do: the default search at 1e-6 runs for hours on the 7-joint Panda (killed after 13 minutes),
// where its file answers at once.
TEST(BoundsCli, CaseNamesItsBoundsFile) {
  const fs::path dir = test::private_temp("bounds_cli_case");
  fs::create_directories(dir);
  const std::string kase = test::data_path("cases/puma560.json"), file = test::data_path("bounds/puma560.json");
  const std::string own = (dir / "own.json").string(), given = (dir / "given.json").string(), searched = (dir / "searched.json").string();
  const CliRun r = rcgain_cli("certify " + kase + " --json " + own, dir);
  ASSERT_TRUE(r.code == 0 || r.code == 1) << r.err;
  EXPECT_NE(r.err.find("certified constants from the case's bounds file " + file), std::string::npos) << r.err;
  ASSERT_TRUE(rcgain_cli("certify " + kase + " --quiet --bounds " + file + " --json " + given, dir).code == r.code);
  const nlohmann::json a = nlohmann::json::parse(read_file(own)), b = nlohmann::json::parse(read_file(given));
  EXPECT_EQ(a["bounds"]["file"].get<std::string>(), file);
  EXPECT_EQ(a["gamma"], b["gamma"]);  // the same constants as --bounds with the same file
  EXPECT_EQ(a["constants"]["kg"]["value"], b["constants"]["kg"]["value"]);
  ASSERT_TRUE(a["constants"]["kg"]["value"].is_number());
  // --tol asks for a search: the case's file is not used
  const CliRun t = rcgain_cli("certify " + kase + " --quiet --tol 1e-2 --json " + searched, dir);
  ASSERT_TRUE(t.code == 0 || t.code == 1) << t.err;
  const nlohmann::json c = nlohmann::json::parse(read_file(searched));
  EXPECT_TRUE(c["bounds"]["file"].is_null());
  EXPECT_NE(c["constants"]["kg"]["value"], a["constants"]["kg"]["value"]);  // a search at 1e-2 reaches other (looser) constants than the file's 1e-3
  // a case naming a missing file, or another robot's: refused at /bounds, nothing written
  nlohmann::json doc = nlohmann::json::parse(read_file(kase));
  doc["robot"] = test::data_path("robots/puma560.json");
  doc["bounds"] = "no-such-bounds.json";
  const std::string bad_case = (dir / "bad_case.json").string(), out = (dir / "out.json").string();
  std::ofstream(bad_case) << doc.dump(2);
  const CliRun m = rcgain_cli("certify " + bad_case + " --quiet --json " + out, dir);
  EXPECT_EQ(m.code, 2);
  EXPECT_NE(m.err.find(bad_case + ": /bounds"), std::string::npos) << m.err;
  EXPECT_FALSE(fs::exists(out));
  doc["bounds"] = test::data_path("bounds/ur5.json");
  std::ofstream(bad_case) << doc.dump(2);
  const CliRun w = rcgain_cli("certify " + bad_case + " --quiet --json " + out, dir);
  EXPECT_EQ(w.code, 2);
  EXPECT_NE(w.err.find(test::data_path("bounds/ur5.json") + ": /robot/sha256"), std::string::npos) << w.err;
  EXPECT_FALSE(fs::exists(out));
  doc["bounds"] = 3;
  std::ofstream(bad_case) << doc.dump(2);
  const CliRun n = rcgain_cli("certify " + bad_case + " --quiet --json " + out, dir);
  EXPECT_EQ(n.code, 2);
  EXPECT_NE(n.err.find(bad_case + ": /bounds"), std::string::npos) << n.err;
  fs::remove_all(dir);
}

TEST(BoundsCli, NewOptionsAreValidated) {
  const fs::path dir = test::private_temp("bounds_cli_options");
  fs::create_directories(dir);
  const std::string robot = test::data_path("robots/paper-3dof.json"), kase = test::data_path("cases/paper.json");
  for (const char* bad : {"--lambda-min-tol 0", "--lambda-min-tol 2", "--lambda-min-tol nan"}) {
    const CliRun r = rcgain_cli("bounds --robot " + robot + " --quiet " + bad, dir);
    EXPECT_EQ(r.code, 2) << bad;
    EXPECT_NE(r.err.find("--lambda-min-tol"), std::string::npos) << r.err;
  }
  const CliRun missing = rcgain_cli("certify " + kase + " --quiet --bounds " + (dir / "none.json").string(), dir);
  EXPECT_EQ(missing.code, 2);
  EXPECT_NE(missing.err.find("none.json"), std::string::npos) << missing.err;
  std::ofstream((dir / "notjson.json").string()) << "{\"schema_version\": 1, \"robot\": 3}";
  const CliRun wrong = rcgain_cli("certify " + kase + " --quiet --bounds " + (dir / "notjson.json").string(), dir);
  EXPECT_EQ(wrong.code, 2);
  EXPECT_NE(wrong.err.find("/robot"), std::string::npos) << wrong.err;
  const CliRun tol = rcgain_cli("certify " + kase + " --quiet --tol 0", dir);
  EXPECT_EQ(tol.code, 2);
  fs::remove_all(dir);
}

TEST(BoundsCli, UnwritableOutputIsRefusedBeforeAnyWork) {
  const fs::path dir = test::private_temp("bounds_cli_unwritable");
  fs::create_directories(dir);
  for (const std::string& out : {(dir / "missing" / "b.json").string(), dir.string()}) {
    const CliRun r = rcgain_cli("bounds --robot " + test::data_path("robots/puma560.json") + " --tol 1e-9 --quiet --json " + out, dir);
    EXPECT_EQ(r.code, 2) << out;  // at once: a 1e-9 search would take minutes
    EXPECT_NE(r.err.find(out), std::string::npos) << r.err;
    const CliRun c = rcgain_cli("certify " + test::data_path("cases/paper.json") + " --quiet --json " + out, dir);
    EXPECT_EQ(c.code, 2) << out;
  }
  EXPECT_FALSE(fs::exists(dir / "missing"));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace rcgain
