// Every way found so far in which a certificate or a verification could say more than it
// knows, each pinned by a test that failed before its fix.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>
#include <kdl/chaindynparam.hpp>
#include <kdl_parser/kdl_parser.hpp>
#include <sys/wait.h>
#include <unistd.h>

#include "rcgain/bounds.hpp"
#include "rcgain/bounds_json.hpp"
#include "rcgain/branch_and_bound.hpp"
#include "rcgain/certificate.hpp"
#include "rcgain/dynamics.hpp"
#include "rcgain/error.hpp"
#include "rcgain/gainset.hpp"
#include "rcgain/interval.hpp"
#include "rcgain/io.hpp"
#include "rcgain/model.hpp"
#include "rcgain/case_simulation.hpp"
#include "rcgain/simulate.hpp"
#include "random_robots.hpp"
#include "test_paper_case.hpp"
#include "test_util.hpp"

namespace rcgain {
namespace {

namespace fs = std::filesystem;

/// A private temporary directory per test (parallel ctest runs never share files).
class Scratch {
 public:
  Scratch() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("rcgain_sound_" + std::to_string(::getpid()) + "_" + info->test_suite_name() + "_" + info->name());
    fs::create_directories(dir_);
  }
  ~Scratch() { fs::remove_all(dir_); }
  std::string file(const std::string& name) const { return (dir_ / name).string(); }

 private:
  fs::path dir_;
};

void write(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

/// Runs the CLI with arguments (no shell metacharacters in them); exit code and stderr.
std::pair<int, std::string> cli(const std::string& args, const Scratch& s) {
  const std::string err = s.file("stderr.txt");
  const int status = std::system((std::string(RCGAIN_CLI) + " " + args + " >" + s.file("stdout.txt") + " 2>" + err).c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, read_file(err)};
}

double orthogonality_error(const Mat3<double>& R) {
  double e = 0;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) {
      double s = 0;
      for (int k = 0; k < 3; ++k) s += R.m[k][a] * R.m[k][b];
      e = std::max(e, std::fabs(s - (a == b ? 1.0 : 0.0)));
    }
  return e;
}

// ---- item 1: URDF axes close to −z -------------------------------------------------------------

TEST(Soundness, AxisFrameIsOrthonormalEverywhereOnTheSphere) {
  // Rodrigues' z → u frame divided by 1 + u_z: 7.3e-8 rad off −z its error was ~0.07.
  for (double eps : {0.0, 1.2246e-16, 1e-12, 7.3e-8, 1e-4, 0.3}) {
    for (double sz : {-1.0, 1.0}) {
      Vec3<double> u{std::sin(eps), 0.5 * std::sin(eps), sz * std::cos(eps)};
      u = (1.0 / std::sqrt(dot(u, u))) * u;
      Mat3<double> R = detail::align_z_to<double>(u);
      EXPECT_LE(orthogonality_error(R), 4e-16) << "eps " << eps << " sz " << sz;
      EXPECT_NEAR(R.m[0][2], u.x, 0);
      EXPECT_NEAR(R.m[2][2], u.z, 0);
      // right-handed: det = +1
      const Vec3<double> c0 = R.col(0), c1 = R.col(1), c2 = R.col(2);
      EXPECT_NEAR(dot(cross(c0, c1), c2), 1.0, 4e-16);
    }
  }
}

/// The paper arm's URDF with every joint axis turned to (sin ε, 0, −cos ε): for ε = 0 the same
/// robot with its joints reversed, so the same bound constants as the paper arm.
std::string paper_urdf_with_axes(double eps) {
  std::string text = read_file(test::data_path("robots/paper-3dof.urdf"));
  char axis[128];
  std::snprintf(axis, sizeof axis, "<axis xyz=\"%.17g 0 %.17g\"/>", std::sin(eps), -std::cos(eps));
  for (std::size_t k; (k = text.find("<axis xyz=\"0 0 1\"/>")) != std::string::npos;)
    text.replace(k, std::string("<axis xyz=\"0 0 1\"/>").size(), axis);
  return text;
}

TEST(Soundness, AxesNearMinusZMatchKdlAndKeepTheirBounds) {
  BoundsOptions o;
  o.form = BoundForm::Paper;  // the paper's (8)-(9): what these tests assert
  o.tolerance = 1e-6;
  const Robot exact = parse_robot_urdf(paper_urdf_with_axes(0.0), "exact.urdf");
  const BoundsReport ref = compute_bounds(exact, o);
  // the paper arm's kg, joints reversed: its maximum 214.654986 (at q2 = −π/2; docs/method.md: the
  // paper's 214.65), and the bound within the 1e-6 tolerance above it
  EXPECT_GE(ref.get("kg").bound, 214.654986);
  EXPECT_LE(ref.get("kg").bound, 214.654986 * (1 + 1e-6) + 1e-6);
  for (double eps : {7.3e-8, 1e-8}) {
    const std::string text = paper_urdf_with_axes(eps);
    const Robot r = parse_robot_urdf(text, "near.urdf");
    // the model against KDL's, built from the same URDF text by kdl_parser
    KDL::Tree tree;
    ASSERT_TRUE(kdl_parser::treeFromString(text, tree));
    KDL::Chain chain;
    ASSERT_TRUE(tree.getChain("base", "load", chain));
    KDL::ChainDynParam dyn(chain, KDL::Vector(0, 0, -9.8));
    Model model = build_model(r);
    Data data(3);
    std::mt19937 rng(3);
    for (int trial = 0; trial < 20; ++trial) {
      auto q = test::random_vector(rng, 3, -M_PI, M_PI);
      KDL::JntArray qk(3);
      KDL::JntSpaceInertiaMatrix H(3);
      KDL::JntArray g(3);
      for (int i = 0; i < 3; ++i) qk(i) = q[i];
      dyn.JntToMass(qk, H);
      dyn.JntToGravity(qk, g);
      const auto M = mass_matrix(model, data, q.data());
      const auto gr = gravity_torque(model, data, q.data());
      for (int i = 0; i < 3; ++i) {
        EXPECT_NEAR(gr[i], g(i), 1e-9 * 60) << "eps " << eps;
        for (int j = 0; j < 3; ++j) EXPECT_NEAR(M[i * 3 + j], H(i, j), 1e-9 * 4) << "eps " << eps;
      }
    }
    // the constants are continuous in the axis: within 1e-6 relative of the exact −z robot's
    // (before the fix kg came out 4 % low: 9.64 against 10.07 on the audit's robot)
    const BoundsReport b = compute_bounds(r, o);
    for (const auto& c : ref.constants)
      EXPECT_NEAR(b.get(c.name).bound, c.bound, 1e-6 * std::fabs(c.bound) + 1e-6) << c.name << " eps " << eps;
  }
}

TEST(Soundness, CadExportAxisIsFiniteAndExact) {
  // CAD exports write 0 -1.2246e-16 -1; it used to turn the model into NaN and bounds exited 0
  std::string text = read_file(test::data_path("robots/paper-3dof.urdf"));
  for (std::size_t k; (k = text.find("<axis xyz=\"0 0 1\"/>")) != std::string::npos;)
    text.replace(k, std::string("<axis xyz=\"0 0 1\"/>").size(), "<axis xyz=\"0 -1.2246e-16 -1\"/>");
  BoundsOptions o;
  o.form = BoundForm::Paper;  // the paper's (8)-(9): what these tests assert
  o.tolerance = 1e-6;
  o.lambda_min_tolerance = 1e-6;
  const BoundsReport b = compute_bounds(parse_robot_urdf(text, "cad.urdf"), o);
  const BoundsReport ref = compute_bounds(parse_robot_urdf(paper_urdf_with_axes(0.0), "exact.urdf"), o);
  for (const auto& c : b.constants) {
    EXPECT_TRUE(std::isfinite(c.bound)) << c.name;
    EXPECT_NEAR(c.bound, ref.get(c.name).bound, 1e-6 * ref.get(c.name).bound) << c.name;
  }
  EXPECT_GT(b.get("lambda_min_M").bound, 0.0);
  EXPECT_LT(b.get("lambda_min_M").bound, b.get("lambda_max_M").bound);
}

TEST(Soundness, NonFiniteModelIsAnErrorNeverABound) {
  // a model that evaluates to NaN (here a NaN mass that bypassed the loader) must not certify
  Robot r = load_robot(test::data_path("robots/paper-3dof.json"));
  r.joints[1].link.mass = std::numeric_limits<double>::quiet_NaN();
  BoundsOptions o;
  o.form = BoundForm::Paper;  // the paper's (8)-(9): what these tests assert
  o.tolerance = 1e-3;
  for (const char* name : {"kg", "lambda_max_M", "lambda_min_M"}) {
    try {
      BoundConstant c = compute_bound(r, name, o);
      FAIL() << name << " gave " << c.bound;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("non-finite"), std::string::npos) << e.what();
    }
  }
}

TEST(Soundness, CertificateRefusesNonFiniteInputs) {
  Case c = test::paper_case();
  std::vector<UsedConstant> k = design_constants(c, test::reported());
  const GainScalars g = gain_scalars(c.gains);
  EXPECT_TRUE(certify_gains(k, g, ConstantsSource::Reported).certified);
  for (const char* name : {"lambda_max_M", "c1", "kc1"})
    for (double bad : {std::numeric_limits<double>::quiet_NaN(), -std::numeric_limits<double>::max(),
                       std::numeric_limits<double>::infinity()}) {
      auto kk = k;
      for (auto& u : kk)
        if (u.name == name) u.value = bad;
      EXPECT_THROW(certify_gains(kk, g, ConstantsSource::Reported), InputError) << name << " = " << bad;
    }
  GainScalars gn = g;
  gn.kd = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(certify_gains(k, gn, ConstantsSource::Reported), InputError);
}

// ---- item 3: peak torques maximised, not sampled -------------------------------------------------

TEST(Soundness, PeakTorqueIsMaximisedBetweenSamples) {
  // The gains the tuner wrote before this fix: sampled peak on joint 1 96.40 N m, true peak
  // 97.32 N m at t = 9.40 ms (above the 1 % margin 96.62, 0.28 % below the limit 97.6).
  Case c = test::paper_case();
  CaseSimulation cs = case_simulation(c);
  cs.loop.gains.alpha = 0.918623;
  cs.loop.gains.Kp.assign(3, 3143.31);
  cs.loop.gains.Kd.assign(3, 117.422);
  cs.loop.gains.kD1 = 14.8142;
  SimulationOptions o = cs.options;
  o.t_end = 0.1;
  const SimulationResult r = simulate(cs.loop, cs.scenarios.front(), o);
  ASSERT_TRUE(r.ok()) << r.message;
  double sampled = 0;
  for (const auto& u : r.u) sampled = std::max(sampled, std::fabs(u[0]));
  EXPECT_GT(r.peak_torque[0], sampled + 0.5);
  EXPECT_NEAR(r.peak_torque[0], 97.32, 0.03);
  EXPECT_NEAR(r.peak_torque_time[0], 9.40e-3, 0.1e-3);
  // an independent look: the same run sampled 400× more densely never exceeds the peak found
  SimulationOptions dense = o;
  dense.samples_per_period = 400 * o.samples_per_period;
  const SimulationResult d = simulate(cs.loop, cs.scenarios.front(), dense);
  double dense_max = 0;
  for (const auto& u : d.u) dense_max = std::max(dense_max, std::fabs(u[0]));
  EXPECT_LE(dense_max, r.peak_torque[0] + 1e-6);
  EXPECT_GE(dense_max, r.peak_torque[0] - 2e-3);
  // the violation is reported at the peak against a 1 % margin
  const auto v = torque_violations(r, cs.loop.torque_limits, 0.01);
  ASSERT_FALSE(v.empty());
  EXPECT_EQ(v.front().joint, 0);
  // the state at the peak is recorded for the tuner's cuts: u_1 = −Kp e − Kd ė − kD1‖ė‖ė − memory
  double nrm = 0;
  for (double x : r.peak_error_rate[0]) nrm += x * x;
  nrm = std::sqrt(nrm);
  const double u1 = -3143.31 * r.peak_error[0][0] - 117.422 * r.peak_error_rate[0][0] -
                    14.8142 * nrm * r.peak_error_rate[0][0] - r.peak_memory[0][0];
  EXPECT_NEAR(std::fabs(u1), r.peak_torque[0], 1e-9 * r.peak_torque[0]);
}

// ---- item 4: complete only when the tolerance is met, in any units -----------------------------

Robot scaled_paper_arm(double s) {
  Robot r = load_robot(test::data_path("robots/paper-3dof.json"));
  for (auto& j : r.joints) {
    j.link.mass *= s;
    auto& I = j.link.inertia;
    for (double* v : {&I.xx, &I.yy, &I.zz, &I.xy, &I.yz, &I.xz}) *v *= s;
    j.motor_inertia *= s;
  }
  r.payload.mass_min *= s;
  r.payload.mass_max *= s;
  return r;
}

TEST(Soundness, CompleteMeansTheRelativeToleranceIsMetAtAnyScale) {
  // scaled by 1e-10, λm was 3.3 % off at --tol 1e-3 and said complete; by 1e-160, λM 88×
  BoundsOptions o;
  o.form = BoundForm::Paper;  // the paper's (8)-(9): what these tests assert
  o.tolerance = 1e-3;
  o.lambda_min_tolerance = 1e-3;
  const BoundsReport ref = compute_bounds(scaled_paper_arm(1.0), o);
  for (double s : {1e-10, 1e-160}) {
    const BoundsReport b = compute_bounds(scaled_paper_arm(s), o);
    for (const auto& c : b.constants) {
      const BoundConstant& c0 = ref.get(c.name);
      if (c.complete) {
        EXPECT_LE(std::fabs(c.bound - c.attained), o.tolerance * std::fabs(c.attained) + c.absolute_floor) << c.name << " s " << s;
        EXPECT_LE(c.gap, 1.0001 * o.tolerance) << c.name << " s " << s;
      }
      EXPECT_TRUE(c.complete) << c.name << " s " << s;
      // the dynamics are linear in the inertial parameters: the constants scale with s
      EXPECT_NEAR(c.bound / s, c0.bound, 2 * o.tolerance * c0.bound) << c.name << " s " << s;
      EXPECT_LE(c.absolute_floor, 1e-9 * std::fabs(c.attained)) << c.name << " s " << s;
    }
  }
}

// ---- item 5: a gain set is verified only against the files it was certified on ----------------

TEST(Soundness, VerifyRefusesAGainSetWhoseInputsChanged) {
  Scratch s;
  const std::string robot = s.file("arm.json"), cas = s.file("case.json"), gs = s.file("gains.json");
  fs::copy_file(test::data_path("robots/paper-3dof.json"), robot);
  nlohmann::json cj = nlohmann::json::parse(read_file(test::data_path("cases/paper.json")));
  cj["robot"] = "arm.json";
  write(cas, cj.dump(2));
  Case c = load_case(cas);
  nlohmann::json g = {{"schema_version", 1},
                      {"case", cas},
                      {"gains", gains_json(c.gains)},
                      {"certificate", {{"inputs", {{"sha256", c.sha256}}}}}};
  write(gs, g.dump(2));
  CaseAndGains ok = load_case_or_gainset(gs);
  ASSERT_EQ(ok.inputs.size(), 2u);
  for (const auto& in : ok.inputs) EXPECT_FALSE(in.changed()) << in.role;

  // edit the robot after the gain set was written: a different robot, silently verified before
  std::string text = read_file(robot);
  text.replace(text.find("17.4"), 4, "17.5");
  write(robot, text);
  try {
    load_case_or_gainset(gs);
    FAIL() << "a changed robot file was accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), robot);
    EXPECT_NE(e.reason().find(c.sha256.at("robot")), std::string::npos) << e.reason();
    EXPECT_NE(e.reason().find(sha256_hex(text)), std::string::npos) << e.reason();
  }
  auto [code, err] = cli("verify " + gs + " --no-agreement --json " + s.file("v.json"), s);
  EXPECT_EQ(code, 2) << err;
  EXPECT_NE(err.find("changed since the gain set"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(s.file("v.json")));
  // an explicit option accepts the change, and the report says which files changed
  CaseAndGains acc = load_case_or_gainset(gs, true);
  int changed = 0;
  for (const auto& in : acc.inputs) changed += in.changed();
  EXPECT_EQ(changed, 1);
}

// ---- item 6: labels that said more than is true ---------------------------------------------

TEST(Soundness, CertificateNamesTheMethodAndTheImpliedCondition) {
  Case c = test::paper_case();
  CertifyOptions o;
  o.bounds.tolerance = 1e-4;
  const Certificate cert = certify(c, o);
  const nlohmann::json j = certificate_json(c, cert);
  for (const char* k : {"kg", "kM", "kc1", "kc2", "lambda_max_M"}) {
    const std::string m = j["constants"][k]["method"].get<std::string>();
    EXPECT_EQ(m.find("mean-value"), std::string::npos) << k << ": " << m;  // the trigonometric method ran
    EXPECT_NE(m.find("trigonometric"), std::string::npos) << k << ": " << m;
  }
  EXPECT_FALSE(j["conditions"].contains("34"));
  EXPECT_NE(j["conditions"]["52pd"]["statement"].get<std::string>().find("implied by (39)-(40)"), std::string::npos);
  EXPECT_TRUE(j.contains("model"));
  o.bounds.method = BoundMethod::IntervalDynamics;
  const Certificate cd = certify(c, o);
  EXPECT_NE(certificate_json(c, cd)["constants"]["kg"]["method"].get<std::string>().find("mean-value"), std::string::npos);
}

TEST(Soundness, MaxSecondsBoundsTheWholeCall) {
  // per constant and per payload mass it used to be: 15 s asked, 116 s spent
  Robot r = load_robot(test::data_path("robots/puma560.json"));
  r.payload.present = true;
  r.payload.mass_min = 0;
  r.payload.mass_max = 2;
  r.payload.com = {0, 0, 0.1};
  BoundsOptions o;
  o.form = BoundForm::Paper;  // the paper's (8)-(9): what these tests assert
  o.tolerance = 1e-12;  // unreachable in the second given: the limit, not the tolerance, must end it
  o.max_seconds = 1;
  // before: 1 s per payload mass plus ~1.6 s of set-up for each, 5.2 s in all
  const BoundConstant kc2 = compute_bound(r, "kc2", o);
  EXPECT_FALSE(kc2.complete);
  EXPECT_LE(kc2.seconds, 2.5);
  const BoundsReport all = compute_bounds(r, o);
  EXPECT_LE(all.seconds, 3.0);  // six constants, two masses each: one budget
  EXPECT_FALSE(all.complete());
  for (const auto& c : all.constants) EXPECT_TRUE(std::isfinite(c.bound)) << c.name;
  // a 7-joint arm: the trigonometric set-up of kc2 alone takes ~30 s here; past the limit it is
  // abandoned for the interval dynamics (sound, cruder), and the call still ends on time
  std::mt19937 rng(5);
  const Robot r7 = test::random_robot(rng, 7);
  o.max_seconds = 1;
  const BoundConstant k7 = compute_bound(r7, "kc2", o);
#ifdef RCGAIN_SANITIZED
  // the sanitizers slow the set-up's steps between two looks at the clock 3-10x: measured 3.09 s
  // in the clean-clone CI of 2026-12-15 (the Release build keeps the 3 s bound)
  EXPECT_LE(k7.seconds, 6.0);
#else
  EXPECT_LE(k7.seconds, 3.0);
#endif
  EXPECT_FALSE(k7.complete);
  EXPECT_NE(k7.method.find("time limit ran out"), std::string::npos) << k7.method;
  EXPECT_GE(k7.bound, test::sampled_max(r7, "kc2", 200, rng, 3));
}

// ---- item 7: the torus covered exactly, underflow rounded outward ----------------------------

TEST(Soundness, SearchBoxesCoverTheWholeTorus) {
  // [−M_PI, M_PI] missed an arc of 2.4e-16 at ±π; the boxes start from [−π⁺, π⁺]
  const Interval pi = pi_enclosure();
  const Interval box = torus_interval();
  EXPECT_LE(box.lower(), -pi.upper());
  EXPECT_GE(box.upper(), pi.upper());
  EXPECT_GE(box.width(), 2 * pi.upper());
}

TEST(Soundness, UnderflowingProductsRoundOutward) {
  const Interval p = Interval(1e-200) * Interval(1e-200);
  EXPECT_GT(p.upper(), 0.0);  // was [0, 0]: an exact product of 1e-400 claimed to be 0
  EXPECT_LE(p.lower(), 0.0);
  const Interval m = Interval(-1e-200) * Interval(1e-200);
  EXPECT_LT(m.lower(), 0.0);
  EXPECT_GE(m.upper(), 0.0);
  const Interval w = Interval(1e-160, 2e-160) * Interval(3e-160, 4e-160);
  EXPECT_GT(w.upper(), 0.0);
}

}  // namespace
}  // namespace rcgain
