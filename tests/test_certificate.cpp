// The certificate: the paper's numbers with its reported constants, the stand-in reference
// norms, the Kp = 1200 design, failing cases, γ's gradient against finite differences, and the
// command line (exit codes, JSON).
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <tuple>

#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <sys/wait.h>

#include "rcgain/certificate.hpp"
#include "rcgain/contour.hpp"
#include "rcgain/io.hpp"
#include "test_paper_case.hpp"

namespace rcgain {
namespace {

using test::paper_case;
using test::reported;

TEST(Certificate, ReferenceNormsOfTheStandIn) {
  Case c = paper_case();
  SupNorm v = reference_sup_norm(c.reference, 1), a = reference_sup_norm(c.reference, 2);
  EXPECT_NEAR(v.upper, 0.980420, 1e-6);
  EXPECT_NEAR(a.upper, 2.041608, 1e-6);
  EXPECT_GE(v.upper, v.attained);
  EXPECT_LE(v.gap, 1e-8);
  EXPECT_GE(v.estimate21, v.upper);  // (21) is an upper estimate
  EXPECT_GE(a.estimate21, a.upper);
  // dense sampling never exceeds the certified sup
  std::vector<double> qd(3), qdd(3);
  double smax = 0, amax = 0;
  for (int k = 0; k <= 200000; ++k) {
    double t = 2 * M_PI * k / 200000;
    c.reference.eval(t, static_cast<double*>(nullptr), qd.data(), qdd.data());
    smax = std::max(smax, std::sqrt(qd[0] * qd[0] + qd[1] * qd[1] + qd[2] * qd[2]));
    amax = std::max(amax, std::sqrt(qdd[0] * qdd[0] + qdd[1] * qdd[1] + qdd[2] * qdd[2]));
  }
  EXPECT_LE(smax, v.upper);
  EXPECT_LE(amax, a.upper);
  EXPECT_GE(smax, v.upper - 1e-9);
}

TEST(Certificate, C1C2FromReportedConstantsAndTheStandIn) {
  Case c = paper_case();
  c.reported.c1.reset();  // derive them: c1 = kg + kM‖q̈d‖ + kc2‖q̇d‖², c2 = kc1‖q̇d‖
  c.reported.c2.reset();
  auto k = design_constants(c, reported());
  auto get = [&](const char* n) {
    for (auto& u : k)
      if (u.name == n) return u.value;
    return -1.0;
  };
  EXPECT_NEAR(get("c1"), 915.24, 5e-3);
  EXPECT_NEAR(get("c2"), 62.610, 5e-4);
}

TEST(Certificate, PaperGainsWithReportedConstants) {
  Certificate cert = certify(paper_case(), reported());
  EXPECT_TRUE(cert.certified);
  for (const auto& cd : cert.conditions) EXPECT_TRUE(cd.holds) << cd.id;
  EXPECT_NEAR(cert.condition("38").rhs, 157.734, 5e-4);  // α kc1 = 2.47 · 63.86
  EXPECT_DOUBLE_EQ(cert.condition("39").rhs, 915.52);    // c1
  EXPECT_NEAR(cert.condition("40").rhs, 665.93, 5e-3);
  ASSERT_TRUE(cert.gamma.has_value());
  EXPECT_NEAR(*cert.gamma, 0.040033, 1e-6);
  EXPECT_NEAR(*cert.delta * *cert.gamma, 1.0, 1e-12);
}

TEST(Certificate, SmallestKdForGammaAtKp1200) {
  Certificate cert = certify(paper_case(), reported());
  MinKd m = min_kd_for_gamma(cert.design(), 1200, 0.04, 0.1, 3.1);
  EXPECT_NEAR(m.alpha, 2.4603, 1e-4 * 2.4603);
  EXPECT_NEAR(m.kd, 983.31, 1e-5 * 983.31);
  // γ at that point is the target, and a slightly smaller Kd misses it at every α of a scan
  EXPECT_NEAR(l2_gain(cert.design(), m.alpha, 1200, m.kd).gamma, 0.04, 1e-10);
  for (int i = 0; i <= 3000; ++i) {
    double a = 0.1 + 3.0 * i / 3000;
    L2Gain g = l2_gain(cert.design(), a, 1200, m.kd * (1 - 1e-6));
    EXPECT_TRUE(!g.valid || g.gamma > 0.04) << a;
  }
}

TEST(Certificate, GammaGradientMatchesFiniteDifferences) {
  DesignScalars d{915.52, 62.61, 63.86, 28.17};
  for (auto [a, kp, kd] : {std::tuple{2.47, 1200.0, 982.98}, std::tuple{1.3, 1500.0, 1400.0}, std::tuple{2.0, 1500.0, 1200.0}}) {
    L2Gain g = l2_gain(d, a, kp, kd);
    ASSERT_TRUE(g.valid);
    double x[3] = {a, kp, kd};
    for (int v = 0; v < 3; ++v) {
      double h = 1e-6 * x[v], xp[3] = {x[0], x[1], x[2]}, xm[3] = {x[0], x[1], x[2]};
      xp[v] += h;
      xm[v] -= h;
      double fd = (l2_gain(d, xp[0], xp[1], xp[2]).gamma - l2_gain(d, xm[0], xm[1], xm[2]).gamma) / (2 * h);
      EXPECT_NEAR(g.gradient[v], fd, 1e-6 * std::fabs(fd) + 1e-12) << v;
    }
    EXPECT_LT(g.gradient[2], 0.0);  // γ falls as λm{Kd} grows
    EXPECT_LT(g.gradient[1], 0.0);  // and as λm{Kp} grows
  }
}

TEST(Certificate, FailingConditionsAreNamedWithMargins) {
  Case c = paper_case();
  c.gains.Kp.assign(3, 900.0);  // below c1 = 915.52
  Certificate k = certify(c, reported());
  EXPECT_FALSE(k.certified);
  EXPECT_EQ(k.failing, "39");
  EXPECT_FALSE(k.condition("39").holds);
  EXPECT_NEAR(k.condition("39").margin(), 900 - 915.52, 1e-9);
  EXPECT_FALSE(k.gamma.has_value());

  c = paper_case();
  c.gains.Kd.assign(3, 600.0);  // below (40)'s 665.93
  k = certify(c, reported());
  EXPECT_EQ(k.failing, "40");
  EXPECT_NEAR(k.condition("40").margin(), 600 - 665.93165, 1e-3);
  EXPECT_FALSE(k.gamma.has_value());

  c = paper_case();
  c.gains.kD1 = 150;  // α kc1 = 157.73
  k = certify(c, reported());
  EXPECT_EQ(k.failing, "38");
  EXPECT_NEAR(k.condition("38").margin(), 150 - 157.7342, 1e-9);
  EXPECT_TRUE(k.condition("40").holds);
}

TEST(Certificate, CertifiedConstantsGiveTheSmallerGamma) {
  Certificate rep = certify(paper_case(), reported());
  Certificate cer = certify(paper_case(), CertifyOptions{});
  ASSERT_TRUE(cer.certified);
  EXPECT_LT(*cer.gamma, *rep.gamma);
  EXPECT_EQ(cer.constants[0].source, "certified");
  EXPECT_NEAR(cer.value("kg"), 214.655, 5e-4);
}

TEST(Contour, GridMatchesPointEvaluationsAndMarksUncertified) {
  Certificate cert = certify(paper_case(), reported());
  GridAxis a{0.5, 4.0, 36}, k{700, 1400, 71};
  ContourGrid g = gamma_grid(cert.design(), cert.gains, a, k);
  for (int i = 0; i < a.n; ++i)
    for (int j = 0; j < k.n; ++j) {
      double v = g.gamma[i * k.n + j];
      Certificate p = certify_gains(cert.constants, {a.at(i), 1200, k.at(j), 200}, ConstantsSource::Reported);
      if (p.certified) EXPECT_NEAR(v, *p.gamma, 1e-9 * *p.gamma);  // interval vs double rounding near the boundary
      else EXPECT_TRUE(std::isinf(v)) << a.at(i) << " " << k.at(j);
    }
  EXPECT_GT(g.certified_points, 0);
  EXPECT_FALSE(g.levels.empty());
  // the CSV: one row a point, γ as computed where certified, empty (never "inf") where not
  std::istringstream csv(contour_csv(g));
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, "alpha,kd,gamma,certified");
  int rows = 0, certified = 0;
  while (std::getline(csv, line)) {
    EXPECT_EQ(line.find("inf"), std::string::npos) << line;
    const double v = g.gamma[static_cast<std::size_t>(rows++)];
    if (line.back() == '1') {
      ++certified;
      const std::size_t c2 = line.find(',', line.find(',') + 1);
      EXPECT_NEAR(std::stod(line.substr(c2 + 1)), v, 1e-11 * v) << line;
    } else {
      EXPECT_NE(line.find(",,0"), std::string::npos) << line;
      EXPECT_TRUE(std::isinf(v));
    }
  }
  EXPECT_EQ(rows, a.n * k.n);
  EXPECT_EQ(certified, g.certified_points);
}

int run(const std::string& args) {
  int status = std::system((std::string(RCGAIN_CLI) + " " + args + " >/dev/null 2>&1").c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(CertifyCli, ExitCodesAndJson) {
  std::string dir = test::private_temp("rcgain_certify_cli");
  std::filesystem::create_directories(dir);
  std::string out = dir + "/cert.json";
  ASSERT_EQ(run("certify " + test::data_path("cases/paper.json") + " --constants reported --json " + out), 0);
  nlohmann::json j = nlohmann::json::parse(read_file(out));
  EXPECT_TRUE(j["certified"].get<bool>());
  EXPECT_NEAR(j["gamma"].get<double>(), 0.040033, 1e-6);
  EXPECT_NEAR(j["reference"]["qd_dot_max"]["upper"].get<double>(), 0.980420, 1e-6);
  EXPECT_EQ(j["inputs"]["sha256"]["case"].get<std::string>().size(), 64u);
  // not certified → exit 1
  nlohmann::json c = nlohmann::json::parse(read_file(test::data_path("cases/paper.json")));
  c["robot"] = test::data_path("robots/paper-3dof.json");
  c["gains"]["Kp"] = 800;
  std::string bad = dir + "/weak.json";
  write_file_atomic(bad, c.dump());
  EXPECT_EQ(run("certify " + bad + " --constants reported"), 1);
  // bad input → exit 2, nothing written
  c["gains"]["alpha"] = -1;
  write_file_atomic(bad, c.dump());
  std::string none = dir + "/none.json";
  EXPECT_EQ(run("certify " + bad + " --json " + none), 2);
  EXPECT_FALSE(std::ifstream(none).good());
  EXPECT_EQ(run("certify " + test::data_path("cases/paper.json") + " --constants guessed"), 2);
  EXPECT_EQ(run("contour " + test::data_path("cases/paper.json") + " --alpha 3:1:10 --kd 700:1400:10"), 2);
}

}  // namespace
}  // namespace rcgain
