// The design page's session (design_session.hpp): every answer held to the library computed
// apart (certify_gains, condition40_rhs, simulate, verify), requests validated with the JSON
// pointer of the bad field, Save writing only certified and verified gain sets under its own
// directory, a front read from a file or computed and cancelled.
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>

#include <httplib.h>
#include <sys/wait.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "rcgain/design_session.hpp"
#include "rcgain/gainset.hpp"
#include "rcgain/io.hpp"
#include "rcgain/l2_gain.hpp"
#include "rcgain/case_simulation.hpp"
#include "rcgain/simulate.hpp"
#include "test_paper_case.hpp"
#include "test_util.hpp"

namespace rcgain {
namespace {

using json = nlohmann::json;

DesignSessionOptions quiet_options(const std::string& out) {
  DesignSessionOptions o;
  o.out_dir = out;
  o.compute_pareto = false;
  return o;
}

/// Expects an InputError whose message names `pointer`.
template <class F>
void expect_refused(F&& f, const std::string& pointer) {
  try {
    f();
    ADD_FAILURE() << "accepted; expected a refusal naming " << pointer;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(pointer), std::string::npos) << e.what();
  }
}

class DesignSessionTest : public ::testing::Test {
 protected:
  void SetUp() override {
    out_ = test::private_temp("design_session");
    std::filesystem::remove_all(out_);
    session_ = std::make_unique<DesignSession>(test::paper_case(), quiet_options(out_));
  }
  void TearDown() override { std::filesystem::remove_all(out_); }
  std::string out_;
  std::unique_ptr<DesignSession> session_;
};

TEST_F(DesignSessionTest, CertificateAndMapAreTheLibrarys) {
  const Case c = test::paper_case();
  const Certificate ref = certify(c, CertifyOptions{});
  const json info = session_->info();
  EXPECT_DOUBLE_EQ(info["c1"].get<double>(), ref.value("c1"));
  EXPECT_DOUBLE_EQ(info["kc1"].get<double>(), ref.value("kc1"));
  EXPECT_EQ(info["joints"], 3);
  EXPECT_DOUBLE_EQ(info["torque_limits"][0].get<double>(), 97.6);

  // the certificate of the paper's gains
  const json cert = session_->certify({{"alpha", 2.47}, {"kp", 1200}, {"kd", 982.98}, {"kD1", 200}});
  const Certificate at = certify_gains(ref.constants, {2.47, 1200, 982.98, 200}, ConstantsSource::Certified);
  EXPECT_TRUE(cert["certified"].get<bool>());
  EXPECT_DOUBLE_EQ(cert["gamma"].get<double>(), *at.gamma);
  ASSERT_EQ(cert["condition_ratios"].size(), 4u);
  EXPECT_DOUBLE_EQ(cert["condition_ratios"][2]["ratio"].get<double>(), at.condition("40").ratio());
  // (38) broken: α kc1 > kD1
  const json broken = session_->certify({{"alpha", 2.47}, {"kp", 1200}, {"kd", 982.98}, {"kD1", 1}});
  EXPECT_FALSE(broken["certified"].get<bool>());
  EXPECT_FALSE(broken["conditions"]["38"]["holds"].get<bool>());

  // the map: γ at grid points equals the certificate's there; (40)'s boundary is R40
  const json m = session_->contour({{"kp", 1200}, {"kD1", 200}, {"alpha", {0.5, 5}}, {"kd", {20, 2000}}, {"n", 11}});
  ASSERT_EQ(m["alpha"].size(), 11u);
  ASSERT_EQ(m["gamma"].size(), 11u);  // rows: kd
  for (int i : {0, 4, 10})
    for (int k : {0, 3, 10}) {
      const double a = m["alpha"][i], kd = m["kd"][k];
      const Certificate p = certify_gains(ref.constants, {a, 1200, kd, 200}, ConstantsSource::Certified);
      const json& v = m["gamma"][k][i];
      if (p.certified) {
        ASSERT_FALSE(v.is_null()) << a << " " << kd;
        EXPECT_NEAR(v.get<double>(), *p.gamma, 1e-12 * *p.gamma) << a << " " << kd;
      } else {
        EXPECT_TRUE(v.is_null()) << a << " " << kd;
      }
      EXPECT_NEAR(m["boundary40"][i].get<double>(), condition40_rhs(ref.design(), a, 1200), 1e-12 * m["boundary40"][i].get<double>());
    }
  EXPECT_DOUBLE_EQ(m["alpha38"].get<double>(), 200 / ref.value("kc1"));
  EXPECT_TRUE(m["holds39"].get<bool>());
  EXPECT_FALSE(session_->contour({{"kp", 100}, {"kD1", 200}, {"alpha", {0.5, 5}}, {"kd", {20, 2000}}})["holds39"].get<bool>());
}

TEST_F(DesignSessionTest, TheMapKnowsWhereCondition40CanHold) {
  // the least λm{Kd} (40) needs at λm{Kp} 1200 over the box of α: the server's 400-point scan
  // against a 20,000-point one here, and the α it is at
  const Case c = test::paper_case();
  const DesignScalars d = certify(c, CertifyOptions{}).design();
  const json m = session_->contour({{"kp", 1200}, {"kD1", 200}, {"alpha", {0.5, 5}}, {"kd", {20, 120}}, {"n", 11}});
  const json box = session_->info()["box"]["alpha"];
  const double lo = box[0], hi = box[1];
  double best = INFINITY, at = 0;
  for (int i = 0; i < 20000; ++i) {
    const double a = std::max(lo, 1e-6) * std::pow(hi / std::max(lo, 1e-6), i / 19999.0), v = condition40_rhs(d, a, 1200);
    if (std::isfinite(v) && v < best) best = v, at = a;
  }
  EXPECT_GE(m["kd40_min"].get<double>(), best);  // a scan of fewer points cannot go lower
  EXPECT_LE(m["kd40_min"].get<double>(), 1.01 * best);
  EXPECT_NEAR(m["alpha_at_kd40_min"].get<double>(), at, 0.05 * at);
  // below it nothing is certified; ranged there, the map has certified points
  const double k0 = m["kd40_min"], a0 = m["alpha_at_kd40_min"];
  EXPECT_EQ(session_->contour({{"kp", 1200}, {"kD1", 200}, {"alpha", {lo, hi}}, {"kd", {0.1 * k0, 0.99 * k0}}, {"n", 40}})["certified_points"], 0);
  const json ranged = session_->contour({{"kp", 1200}, {"kD1", 200}, {"alpha", {0.2 * a0, 5 * a0}}, {"kd", {0.7 * k0, 4 * k0}}, {"n", 40}});
  EXPECT_GT(ranged["certified_points"].get<int>(), 0);
  // the paper case meets every necessary condition: no diagnosis to show
  EXPECT_TRUE(session_->info()["diagnosis"]["feasible"].get<bool>());
  EXPECT_EQ(session_->info()["diagnosis_text"], "");
}

TEST_F(DesignSessionTest, ARunThatDidNotCompleteSaysWhy) {
  // the paper's gains at the design page's 1 kHz are unstable in the sampled loop: the scenario's
  // status and message say so, and its error is absent
  Case c = test::paper_case();
  c.control_rate = 1000;
  DesignSession s1(c, quiet_options(out_));
  const json s = s1.simulate({{"alpha", 2.47}, {"kp", 1200}, {"kd", 982.98}, {"kD1", 200}});
  EXPECT_FALSE(s["completed"].get<bool>());
  EXPECT_EQ(s["scenarios"][0]["status"], "diverged");
  EXPECT_NE(s["scenarios"][0]["message"].get<std::string>().find("unstable at this rate"), std::string::npos)
      << s["scenarios"][0]["message"];
  EXPECT_TRUE(s["scenarios"][0]["final_period_max_error"].is_null());
}

TEST_F(DesignSessionTest, SimulationIsTheCasesRun) {
  const Case c = test::paper_case();
  const json s = session_->simulate({{"alpha", 0.994568}, {"kp", 2803.7}, {"kd", 119.462}, {"kD1", 16.0389}});
  CaseSimulation cs = case_simulation(c);
  cs.loop.gains.alpha = 0.994568;
  cs.loop.gains.Kp.assign(3, 2803.7);
  cs.loop.gains.Kd.assign(3, 119.462);
  cs.loop.gains.kD1 = 16.0389;
  SimulationOptions o = cs.options;
  o.controller = ControllerKind::RC;
  const SimulationResult r = simulate(cs.loop, cs.scenarios.front(), o);
  EXPECT_TRUE(s["completed"].get<bool>());
  EXPECT_DOUBLE_EQ(s["final_period_max_error"].get<double>(), r.final_period_max_error);
  EXPECT_TRUE(s["torques_within_limits"].get<bool>());
  EXPECT_DOUBLE_EQ(s["scenarios"][0]["torque_fraction"][0].get<double>(), r.peak_torque[0] / 97.6);
  const json& series = s["series"];
  ASSERT_LE(series["t"].size(), 1500u);
  ASSERT_GE(series["t"].size(), 500u);
  EXPECT_EQ(series["abs_error"].size(), 3u);
  EXPECT_DOUBLE_EQ(series["t"][1].get<double>() - series["t"][0].get<double>(),
                   r.t[(r.t.size() + 1499) / 1500] - r.t[0]);  // thinned by a stride, not resampled
}

TEST_F(DesignSessionTest, RequestsAreValidatedWithTheirPointers) {
  expect_refused([&] { session_->certify({{"alpha", -1}, {"kp", 1}, {"kd", 1}, {"kD1", 1}}); }, "/alpha");
  expect_refused([&] { session_->certify({{"alpha", 1}, {"kp", "1"}, {"kd", 1}, {"kD1", 1}}); }, "/kp");
  expect_refused([&] { session_->certify({{"alpha", 1}, {"kp", 1}, {"kD1", 1}}); }, "/kd");
  expect_refused([&] { session_->certify({{"alpha", 1}, {"kp", 1}, {"kd", 1}, {"kD1", 1}, {"Kp", 2}}); }, "Kp");
  expect_refused([&] { session_->simulate({{"alpha", 1}, {"kp", 1e9}, {"kd", 1}, {"kD1", 1}}); }, "/kp");
  expect_refused([&] { session_->certify(json::array()); }, "object");
  expect_refused([&] { session_->contour({{"kp", 1200}, {"kD1", 200}, {"alpha", {5, 0.5}}, {"kd", {20, 2000}}}); }, "/alpha");
  expect_refused([&] { session_->contour({{"kp", 1200}, {"kD1", 200}, {"alpha", {0.5, 5}}, {"kd", {20, 2000}}, {"n", 5000}}); }, "/n");
  for (const char* name : {"../escape", "a/b", "", "x.json", "\xc3\xa9"})
    expect_refused([&] { session_->save({{"alpha", 1}, {"kp", 2803.7}, {"kd", 119}, {"kD1", 16.04}, {"name", name}}); }, "/name");
  EXPECT_FALSE(std::filesystem::exists(out_));
}

TEST_F(DesignSessionTest, SaveWritesOnlyVerifiedGainSets) {
  // the paper's own gains break the torque limits: refused, nothing written
  const json no = session_->save({{"alpha", 2.47}, {"kp", 1200}, {"kd", 982.98}, {"kD1", 200}});
  EXPECT_EQ(no["status"], "refused");
  EXPECT_FALSE(std::filesystem::exists(out_ + "/design_gains.json"));
  // tune's γ end: saved, loadable as a gain set, its γ the certificate's
  const json yes = session_->save({{"alpha", 0.994568}, {"kp", 2803.7}, {"kd", 119.462}, {"kD1", 16.0389}, {"name", "mine"}});
  ASSERT_EQ(yes["status"], "saved") << yes.dump();
  const std::string path = yes["path"];
  EXPECT_EQ(std::filesystem::path(path).filename(), "mine.json");
  const CaseAndGains cg = load_case_or_gainset(path);
  EXPECT_TRUE(cg.from_gainset);
  EXPECT_DOUBLE_EQ(cg.gains.alpha, 0.994568);
  EXPECT_DOUBLE_EQ(cg.gains.kD1, 16.0389);
  ASSERT_TRUE(cg.gamma);
  EXPECT_DOUBLE_EQ(*cg.gamma, session_->certify({{"alpha", 0.994568}, {"kp", 2803.7}, {"kd", 119.462}, {"kD1", 16.0389}})["gamma"].get<double>());
  const json gs = json::parse(read_file(path));
  EXPECT_EQ(gs["status"], "certified");
  EXPECT_TRUE(gs["verification"]["l2_gain_measured"].is_object());
}

TEST(DesignSession, FrontFromAFileOfTheSameCaseOnly) {
  const std::string dir = test::private_temp("design_session_front");
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  // a front of one point in the pareto.json form, naming the paper case
  const Case c = test::paper_case();
  const json point = {{"role", "gamma-min"}, {"gamma", 0.0145}, {"final_period_max_error", 4.8e-3}, {"torque_fraction", {0.99, 0.43, 0.34}},
                      {"lambda_min_Kp", 2803.7}, {"lambda_min_Kd", 119.462}, {"status", "certified"},
                      {"gain_set", {{"case", std::filesystem::absolute(c.file).string()}, {"gains", {{"alpha", 0.994568}, {"kD1", 16.0389}}}}}};
  write_file_atomic(dir + "/front.json", json{{"schema_version", 1}, {"points", {point}}}.dump());
  DesignSessionOptions o = quiet_options(dir);
  o.pareto_file = dir + "/front.json";
  {
    DesignSession s(c, o);
    const json f = s.pareto();
    EXPECT_EQ(f["status"], "ready");
    ASSERT_EQ(f["points"].size(), 1u);
    EXPECT_DOUBLE_EQ(f["points"][0]["kp"].get<double>(), 2803.7);
  }
  // another case's front is refused, naming the field
  json other = point;
  other["gain_set"]["case"] = test::data_path("cases/puma560.json");
  write_file_atomic(dir + "/other.json", json{{"schema_version", 1}, {"points", {other}}}.dump());
  o.pareto_file = dir + "/other.json";
  expect_refused([&] { DesignSession s(c, o); }, "/points/0/gain_set/case");
  // a γ that is not a positive number (a string, zero) is refused; null (no certificate) is served
  for (const json& bad : {json("0.0145"), json(0), json(-1.0)}) {
    json p = point;
    p["gamma"] = bad;
    write_file_atomic(dir + "/bad.json", json{{"schema_version", 1}, {"points", {p}}}.dump());
    o.pareto_file = dir + "/bad.json";
    expect_refused([&] { DesignSession s(c, o); }, "/points/0/gamma");
  }
  json uncertified = point;
  uncertified["gamma"] = nullptr;
  write_file_atomic(dir + "/null.json", json{{"schema_version", 1}, {"points", {uncertified}}}.dump());
  o.pareto_file = dir + "/null.json";
  {
    DesignSession s(c, o);
    EXPECT_TRUE(s.pareto()["points"][0]["gamma"].is_null());
  }
  std::filesystem::remove_all(dir);
}

TEST(DesignSession, AFrontBeingComputedIsCancelledByTheDestructor) {
  DesignSessionOptions o = quiet_options(test::private_temp("design_session_cancel"));
  o.compute_pareto = true;
  const auto t0 = std::chrono::steady_clock::now();
  {
    DesignSession s(test::paper_case(), o);
    EXPECT_EQ(s.pareto()["status"], "running");
  }
  // the front takes tens of seconds; a cancelled one ends within the simulations already started
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 20.0);
}

TEST(DesignSession, ServeRefusesBadOptionsBeforeServing) {
  const std::string dir = test::private_temp("serve_cli");
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string paper = test::data_path("cases/paper.json");
  struct Bad {
    std::string args, says;
  };
  for (const Bad& b : {Bad{"--port 70000", "--port"}, Bad{"--port -1", "--port"}, Bad{"--margin 2", "--margin"},
                       Bad{"--pareto " + dir + "/none.json", "none.json"}, Bad{"--frobnicate", "frobnicate"}}) {
    const test::CliRun r = test::rcgain_cli("serve " + paper + " --out " + dir + "/out " + b.args, dir);
    EXPECT_EQ(r.code, 2) << b.args << ": " << r.out << r.err;
    EXPECT_NE(r.err.find(b.says), std::string::npos) << b.args << ": " << r.err;
    EXPECT_EQ(r.out.find("rcgain serve: http"), std::string::npos) << b.args;  // never started serving
  }
  // a front that is not a pareto.json: the file and the field named
  write_file_atomic(dir + "/front.json", R"({"schema_version": 1, "points": [{"role": "x"}]})");
  const test::CliRun r = test::rcgain_cli("serve " + paper + " --out " + dir + "/out --pareto " + dir + "/front.json", dir);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("front.json: /points/0"), std::string::npos) << r.err;
  std::filesystem::remove_all(dir);
}

TEST(DesignSession, ServeAnswersTheLoopbackRefusesTheRestAndStopsOnSigint) {
  // the whole path through the HTTP module rcgain serve loads at run time (src/cli/http_server.hpp)
  const std::string dir = test::private_temp("serve_live");
  std::filesystem::create_directories(dir);
  const std::string cmd = "sh -c 'echo $$; exec " + std::string(RCGAIN_CLI) + " serve " + test::data_path("cases/paper.json") +
                          " --port 0 --no-pareto --out " + dir + "/out 2>" + dir + "/stderr.txt'";
  FILE* p = ::popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  char line[512];
  ASSERT_NE(std::fgets(line, sizeof line, p), nullptr);
  const pid_t pid = static_cast<pid_t>(std::stol(line));
  ASSERT_NE(std::fgets(line, sizeof line, p), nullptr) << read_file(dir + "/stderr.txt");
  const std::string banner = line;
  const auto colon = banner.find("127.0.0.1:");
  ASSERT_NE(colon, std::string::npos) << banner;
  const int port = std::stoi(banner.substr(colon + 10));
  {
    httplib::Client cli("127.0.0.1", port);
    auto info = cli.Get("/api/info");
    ASSERT_TRUE(info);
    EXPECT_EQ(info->status, 200);
    EXPECT_EQ(nlohmann::json::parse(info->body).at("case").get<std::string>().find("paper.json") != std::string::npos, true);
    auto bad = cli.Post("/api/certify", R"({"gains": 5})", "application/json");
    ASSERT_TRUE(bad);
    EXPECT_EQ(bad->status, 400);
    EXPECT_NE(bad->body.find("/gains"), std::string::npos) << bad->body;
    auto plain = cli.Post("/api/certify", "{}", "text/plain");
    ASSERT_TRUE(plain);
    EXPECT_EQ(plain->status, 415);
    auto rebound = cli.Get("/api/info", {{"Host", "evil.example:80"}});
    ASSERT_TRUE(rebound);
    EXPECT_EQ(rebound->status, 403);
    // the module's own replies are JSON too
    EXPECT_NE(nlohmann::json::parse(rebound->body).at("error").get<std::string>().find("loopback"), std::string::npos);
    EXPECT_EQ(nlohmann::json::parse(plain->body).at("error").get<std::string>(), "POST bodies must be application/json");
    auto page = cli.Get("/");
    ASSERT_TRUE(page);
    EXPECT_EQ(page->status, 200);
    EXPECT_NE(page->body.find("<html"), std::string::npos);
  }
  ASSERT_EQ(::kill(pid, SIGINT), 0);
  const int status = ::pclose(p);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status << " " << read_file(dir + "/stderr.txt");
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace rcgain
