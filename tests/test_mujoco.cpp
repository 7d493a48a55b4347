// MuJoCo as an independent plant: its model of every bundled robot against rcgain's (M(q) and
// C(q, q̇)q̇ + g(q) at random states, as the KDL check), the MJCF export's changes measured, its
// friction law against the exact sign, and verify --plant mujoco against rcgain's own simulation.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <random>

#include <nlohmann/json.hpp>

#include "rcgain/case.hpp"
#include "rcgain/dynamics.hpp"
#include "rcgain/io.hpp"
#include "rcgain/mjcf.hpp"
#include "rcgain/model.hpp"
#include "rcgain/mujoco_plant.hpp"
#include "rcgain/verify.hpp"
#include "test_util.hpp"

using namespace rcgain;
namespace fs = std::filesystem;

namespace {

#define REQUIRE_MUJOCO()                                                 \
  do {                                                                   \
    std::string why_;                                                    \
    if (!mujoco_available(&why_)) GTEST_SKIP() << "no MuJoCo: " << why_; \
  } while (0)

struct Gap {
  double M = 0, bias = 0, M_scale = 0, bias_scale = 0;
};

/// max |M_mj − M| and |bias_mj − (C q̇ + g)| over random states in ±π, q̇ in ±2 rad/s.
Gap model_gap(MujocoPlant& plant, const Model& model, int states = 25) {
  const int n = model.n;
  Data data(n);
  std::mt19937 rng(7);
  Gap g;
  std::vector<double> M, bias;
  for (int s = 0; s < states; ++s) {
    const std::vector<double> q = test::random_vector(rng, n, -M_PI, M_PI), qd = test::random_vector(rng, n, -2, 2);
    plant.set_state(q.data(), qd.data(), 0);
    plant.mass_bias(M, bias);
    const std::vector<double> Mr = mass_matrix(model, data, q.data());
    const std::vector<double> c = coriolis_times_qd(model, data, q.data(), qd.data());
    const std::vector<double> gr = gravity_torque(model, data, q.data());
    for (int k = 0; k < n * n; ++k) {
      g.M = std::max(g.M, std::fabs(M[k] - Mr[k]));
      g.M_scale = std::max(g.M_scale, std::fabs(Mr[k]));
    }
    for (int i = 0; i < n; ++i) {
      g.bias = std::max(g.bias, std::fabs(bias[i] - (c[i] + gr[i])));
      g.bias_scale = std::max(g.bias_scale, std::fabs(c[i] + gr[i]));
    }
  }
  return g;
}

/// The plant with rcgain's armature and the robot's gravity (no friction: qfrc_bias has none).
void configure_as_rcgain(MujocoPlant& plant, const Model& model) {
  const std::vector<double> zero(model.n, 0.0);
  plant.configure(model.armature, zero, zero, model.gravity, 1e-4, MujocoIntegrator::RK4);
}

}  // namespace

// Every bundled robot as MuJoCo reads it: a URDF through MuJoCo's own importer (an independent
// reading of the file), the rest through rcgain's MJCF. M and the bias agree to rounding with
// rcgain's model of what MuJoCo holds; where the MJCF had to change the robot for MuJoCo's
// compiler (a zero moment raised, the Puma's link 3 that breaks A + B >= C), the change is
// measured against rcgain's model of the robot itself.
TEST(Mujoco, EveryBundledRobotsModelAgreesWithRcgains) {
  REQUIRE_MUJOCO();
  struct Expect {
    std::string file, kind;
    double change;  ///< the largest |ΔM| the MJCF's changes may make, against rcgain's own robot
  };
  const std::vector<Expect> robots = {{"robots/paper-3dof.json", "mjcf", 1e-11}, {"robots/puma560.json", "mjcf", 0.05},
                                      {"robots/paper-3dof.urdf", "mjcf", 1e-11}, {"robots/ur5.urdf", "urdf", 0},
                                      {"robots/panda.json", "mjcf", 1e-11},      {"robots/iiwa14.urdf", "urdf", 0}};
  ASSERT_EQ(robots.size(), test::bundled_robots().size());
  for (const Expect& e : robots) {
    SCOPED_TRACE(e.file);
    const Robot robot = load_robot(test::data_path(e.file));
    MujocoPlant plant(robot);
    EXPECT_EQ(plant.source().kind, e.kind);
    const MjcfExport ex = export_mjcf(robot);
    const Model& held = plant.source().kind == "urdf" ? build_model(robot) : ex.model;
    configure_as_rcgain(plant, held);
    const Gap g = model_gap(plant, held);
    // rounding: a few ulps of the largest entry
    EXPECT_LT(g.M, 1e-14 * std::max(1.0, g.M_scale) * 10) << "|dM| " << g.M;
    EXPECT_LT(g.bias, 1e-14 * std::max(1.0, g.bias_scale) * 10) << "|dbias| " << g.bias;
    // the MJCF's own changes, against the robot rcgain simulates
    if (e.kind == "mjcf") {
      const Model own = build_model(robot);
      Data d1(own.n), d2(own.n);
      std::mt19937 rng(3);
      double change = 0;
      for (int s = 0; s < 25; ++s) {
        const std::vector<double> q = test::random_vector(rng, own.n, -M_PI, M_PI);
        const std::vector<double> a = mass_matrix(own, d1, q.data()), b = mass_matrix(held, d2, q.data());
        for (std::size_t k = 0; k < a.size(); ++k) change = std::max(change, std::fabs(a[k] - b[k]));
      }
      EXPECT_LE(change, e.change);
      if (e.file == "robots/puma560.json") {
        EXPECT_GT(change, 1e-3) << "the balanced link 3 changes M";
      }
    }
  }
}

// XML forbids "--" inside a comment: a robot named with one still gives a file MuJoCo reads.
TEST(Mujoco, AnExportedModelIsWellFormedWhateverTheRobotIsNamed) {
  REQUIRE_MUJOCO();
  Robot robot = load_robot(test::data_path("robots/panda.json"));
  robot.name = "arm--v2 <\"test\"> & co -";
  const MjcfExport ex = export_mjcf(robot);
  const std::string first_comment = ex.xml.substr(0, ex.xml.find("-->"));
  EXPECT_EQ(first_comment.find("--", 4), std::string::npos) << first_comment;
  EXPECT_NE(ex.xml.find("model=\"arm--v2 &lt;&quot;test&quot;&gt; &amp; co -\""), std::string::npos);
  MujocoOptions mo;
  mo.prefer_urdf = false;
  const MujocoPlant plant(robot, mo);
  EXPECT_EQ(plant.dof(), 7);
}

TEST(Mujoco, URDFsMuJoCoRefusesAreWrittenAsMjcfAndSaySo) {
  REQUIRE_MUJOCO();
  const MujocoPlant plant(load_robot(test::data_path("robots/paper-3dof.urdf")));
  EXPECT_EQ(plant.source().kind, "mjcf");
  EXPECT_NE(plant.source().urdf_refused.find("inertia must have positive eigenvalues"), std::string::npos)
      << plant.source().urdf_refused;
  EXPECT_NE(plant.source().describe().find("MuJoCo's URDF importer refused it"), std::string::npos);
}

TEST(Mujoco, TheUrdfImportersFrictionIsTheFilesAndRcgainsArmatureIsSet) {
  REQUIRE_MUJOCO();
  // the iiwa14 URDF's <dynamics damping="0.5">, read by MuJoCo's importer as by rcgain's
  const Robot robot = load_robot(test::data_path("robots/iiwa14.urdf"));
  MujocoPlant plant(robot);
  ASSERT_EQ(plant.source().kind, "urdf");
  for (int i = 0; i < robot.dof(); ++i) {
    double arm = -1, damping = -1, fl = -1;
    plant.file_joint(i, &arm, &damping, &fl);
    EXPECT_EQ(damping, robot.joints[i].viscous) << i;
    EXPECT_EQ(fl, robot.joints[i].coulomb) << i;
    EXPECT_EQ(arm, 0.0) << "URDF has no armature; rcgain sets Jm G^2";
  }
}

// MuJoCo's frictionloss against the exact sign law: a torque below Fc should hold the joint at
// rest, and MuJoCo's soft constraint lets it creep; above Fc the joint slides against exactly Fc.
TEST(Mujoco, FrictionlossCreepsBelowFcAndSlidesAgainstFcAbove) {
  REQUIRE_MUJOCO();
  const std::vector<FrictionProbe> p =
      mujoco_friction_probe(5.0, 0.1, {0.25, 0.5, 0.9, 1.5}, 1.0, 1e-4, MujocoIntegrator::RK4);
  ASSERT_EQ(p.size(), 4u);
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(p[k].exact_velocity, 0.0);
    EXPECT_GT(std::fabs(p[k].final_velocity), 0.0) << "MuJoCo's stuck joint creeps";
    EXPECT_LT(std::fabs(p[k].final_velocity), 1.0) << p[k].ratio;
    // the friction force holds (nearly) all of the torque
    EXPECT_NEAR(std::fabs(p[k].friction_force), p[k].ratio * 5.0, 0.05 * 5.0) << p[k].ratio;
  }
  // sliding: q̇(1 s) = (1.5 − 1)·5/0.1 = 25 rad/s under the exact law
  EXPECT_NEAR(p[3].exact_velocity, 25.0, 1e-9);
  for (const FrictionProbe& f : p)
    std::printf("ratio %.2f: MuJoCo qd %.6g rad/s (exact %.6g), friction force %.6g N m\n", f.ratio, f.final_velocity,
                f.exact_velocity, f.friction_force);
  EXPECT_NEAR(p[3].final_velocity, 25.0, 0.05 * 25.0);
  EXPECT_NEAR(std::fabs(p[3].friction_force), 5.0, 1e-6);
  // creep grows with the torque below Fc
  EXPECT_LT(std::fabs(p[0].final_velocity), std::fabs(p[2].final_velocity));
}

// Without friction the two plants are the same dynamics under the same sampled controller: the
// trajectories agree to the integrators' accuracy, which checks the whole loop (model, armature,
// gravity, the held torque, the sample times, the metric grid's interpolation).
TEST(Mujoco, WithoutFrictionMujocoAndRcgainAgreeAlongTheRun) {
  REQUIRE_MUJOCO();
  Case c = load_case(test::data_path("cases/paper.json"));
  c.simulation["friction"] = {{"viscous", 0}, {"coulomb", 0}};
  c.simulation["t_end"] = 8;
  VerifyOptions vo;
  vo.plant = Plant::MuJoCo;
  vo.control_rate = 20000;
  const VerifyReport r = verify(c, c.gains, vo);
  ASSERT_EQ(r.scenarios.size(), 1u);
  const ScenarioVerdict& s = r.scenarios[0];
  ASSERT_TRUE(s.mujoco);
  EXPECT_EQ(s.status, "completed");
  EXPECT_LT(s.mujoco->distance, 1e-9);
  ASSERT_EQ(s.mujoco->mujoco_period_errors.size(), s.mujoco->rcgain_period_errors.size());
  for (std::size_t k = 0; k < s.mujoco->mujoco_period_errors.size(); ++k)
    EXPECT_NEAR(s.mujoco->mujoco_period_errors[k], s.mujoco->rcgain_period_errors[k], 1e-9);
  // the peaks are the held torques of the same samples
  for (std::size_t i = 0; i < s.peak_torque.size(); ++i)
    EXPECT_NEAR(s.peak_torque[i], s.mujoco->rcgain_peak_torque[i], 1e-6 * s.peak_torque[i]);
  ASSERT_TRUE(r.mujoco);
  EXPECT_EQ(r.mujoco->substeps, 1);  // 20 kHz: 5e-5 s, one MuJoCo step per sample
  EXPECT_FALSE(r.mujoco->rate_defaulted);
}

TEST(Mujoco, AContinuousCaseIsSampledFastEnoughAndATimestepMustDivideThePeriod) {
  REQUIRE_MUJOCO();
  EXPECT_EQ(mujoco_default_rate(0), 1000);
  EXPECT_EQ(mujoco_default_rate(3589), 20000);  // the paper's gains: 4 × 3589 = 14356 Hz
  EXPECT_EQ(mujoco_default_rate(250), 1000);
  EXPECT_EQ(mujoco_default_rate(251), 2000);
  SimulationOptions o;
  o.control_rate = 1000;
  MujocoOptions mo;
  double rate = 0, h = 0;
  int k = 0;
  mujoco_timing(o, mo, &rate, &h, &k);
  EXPECT_EQ(k, 10);
  EXPECT_DOUBLE_EQ(h, 1e-4);
  mo.timestep = 3e-4;
  EXPECT_THROW(mujoco_timing(o, mo, &rate, &h, &k), InputError);
  mo.timestep = 2.5e-4;
  mujoco_timing(o, mo, &rate, &h, &k);
  EXPECT_EQ(k, 4);
}

#ifdef RCGAIN_CLI
TEST(Mujoco, VerifyPlantMujocoOnTheUr5AtItsRate) {
  REQUIRE_MUJOCO();
  const fs::path dir = test::private_temp("mujoco_ur5");
  fs::create_directories(dir);
  const std::string json = (dir / "v.json").string();
  const test::CliRun r = test::rcgain_cli("verify " + test::data_path("cases/ur5.json") +
                                              " --plant mujoco --no-l2 --initial moving --json " + json, dir);
  ASSERT_TRUE(r.code == 0 || r.code == 1) << r.err;
  EXPECT_NE(r.out.find("plant: MuJoCo 2.2.2, rk4 at 0.0001 s (10 steps per control period)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("model: MuJoCo's URDF importer on"), std::string::npos) << r.out;
  const nlohmann::json j = nlohmann::json::parse(read_file(json));
  EXPECT_EQ(j["plant"], "mujoco");
  EXPECT_EQ(j["mujoco"]["model"]["kind"], "urdf");
  EXPECT_EQ(j["control_rate"], 1000);
  const auto& m = j["scenarios"][0]["mujoco_vs_rcgain"];
  ASSERT_TRUE(m["max_position_difference"].is_number()) << m.dump();
  // the UR5's URDF damping is viscous friction only (no Coulomb): the plants agree closely
  EXPECT_LT(m["max_position_difference"].get<double>(), 1e-6) << m.dump();
  fs::remove_all(dir);
}

TEST(Mujoco, ExportMjcfWritesAFileMujocoLoadsAndRefusesBadInput) {
  const fs::path dir = test::private_temp("mujoco_export");
  fs::create_directories(dir);
  const std::string out = (dir / "panda.xml").string();
  test::CliRun r = test::rcgain_cli("export-mjcf --robot " + test::data_path("robots/panda.json") + " --out " + out, dir);
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string xml = read_file(out);
  EXPECT_NE(xml.find("<mujoco model=\"panda\">"), std::string::npos);
  EXPECT_EQ(std::count(xml.begin(), xml.end(), '\n') > 20, true);
  // both or neither of --robot and --case: exit 2, nothing written
  r = test::rcgain_cli("export-mjcf --out " + (dir / "x.xml").string(), dir);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("exactly one of --robot and --case"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "x.xml"));
  r = test::rcgain_cli("export-mjcf --robot " + (dir / "missing.json").string() + " --out " + (dir / "y.xml").string(), dir);
  EXPECT_EQ(r.code, 2);
  EXPECT_FALSE(fs::exists(dir / "y.xml"));
  // a timestep that does not divide the period names the option
  r = test::rcgain_cli("verify " + test::data_path("cases/ur5.json") + " --plant mujoco --mujoco-timestep 3e-4", dir);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--mujoco-timestep"), std::string::npos) << r.err;
  fs::remove_all(dir);
}
#endif
