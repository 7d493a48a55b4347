// Agreement with KDL's ChainDynParam (JntToMass, JntToCoriolis, JntToGravity) to 1e-9 relative
// at 200 random states. KDL's chains are built independently of rcgain's model code: from the DH
// table with KDL::Frame::DH, or from the URDF text with kdl_parser.
#include <cmath>

#include <gtest/gtest.h>
#include <kdl/chaindynparam.hpp>
#include <kdl/frames.hpp>
#include <kdl_parser/kdl_parser.hpp>

#include "rcgain/dynamics.hpp"
#include "rcgain/io.hpp"
#include "test_util.hpp"

namespace rcgain {
namespace {

KDL::Chain chain_from_dh(const Robot& r) {
  KDL::Chain chain;
  for (const auto& j : r.joints) {
    const auto& I = j.link.inertia;
    KDL::RigidBodyInertia rbi(j.link.mass, KDL::Vector(j.link.com.x, j.link.com.y, j.link.com.z),
                              KDL::RotationalInertia(I.xx, I.yy, I.zz, I.xy, I.xz, I.yz));
    chain.addSegment(KDL::Segment(j.name, KDL::Joint(KDL::Joint::RotZ),
                                  KDL::Frame::DH(j.dh.a, j.dh.alpha, j.dh.d, j.dh.offset), rbi));
  }
  return chain;
}

/// Modified DH (Craig): joint i's frame is Rx(α_{i−1}) Tx(a_{i−1}) Rz(θ_i) Tz(d_i) from the last;
/// KDL applies a segment's joint first, so each joint segment carries Tz(d_i) and link i's inertia
/// (in frame i, KDL's segment tip), and a fixed segment before it carries Rx(α_{i−1}) Tx(a_{i−1}).
KDL::Chain chain_from_modified_dh(const Robot& r) {
  KDL::Chain chain;
  for (const auto& j : r.joints) {
    EXPECT_EQ(j.dh.offset, 0.0);
    chain.addSegment(KDL::Segment(j.name + "_pre", KDL::Joint(KDL::Joint::None),
                                  KDL::Frame(KDL::Rotation::RotX(j.dh.alpha), KDL::Vector(j.dh.a, 0, 0))));
    const auto& I = j.link.inertia;
    KDL::RigidBodyInertia rbi(j.link.mass, KDL::Vector(j.link.com.x, j.link.com.y, j.link.com.z),
                              KDL::RotationalInertia(I.xx, I.yy, I.zz, I.xy, I.xz, I.yz));
    chain.addSegment(KDL::Segment(j.name, KDL::Joint(KDL::Joint::RotZ), KDL::Frame(KDL::Vector(0, 0, j.dh.d)), rbi));
  }
  return chain;
}

KDL::Chain chain_from_urdf(const std::string& file, const std::string& root, const std::string& tip) {
  KDL::Tree tree;
  EXPECT_TRUE(kdl_parser::treeFromString(read_file(file), tree));
  KDL::Chain chain;
  EXPECT_TRUE(tree.getChain(root, tip, chain));
  return chain;
}

void compare(const Robot& robot, const KDL::Chain& chain, double rel) {
  const int n = robot.dof();
  ASSERT_EQ(static_cast<int>(chain.getNrOfJoints()), n);
  Model model = build_model(robot);
  Data data(n);
  KDL::ChainDynParam dyn(chain, KDL::Vector(robot.gravity.x, robot.gravity.y, robot.gravity.z));
  KDL::JntArray q(n), qd(n), cor(n), grav(n);
  KDL::JntSpaceInertiaMatrix H(n);
  std::mt19937 rng(5);
  double worst = 0;
  for (int trial = 0; trial < 200; ++trial) {
    auto qv = test::random_vector(rng, n, -M_PI, M_PI);
    auto qdv = test::random_vector(rng, n, -3, 3);
    for (int i = 0; i < n; ++i) {
      q(i) = qv[i];
      qd(i) = qdv[i];
    }
    ASSERT_GE(dyn.JntToMass(q, H), 0);
    ASSERT_GE(dyn.JntToCoriolis(q, qd, cor), 0);
    ASSERT_GE(dyn.JntToGravity(q, grav), 0);
    std::vector<double> M = mass_matrix(model, data, qv.data());
    std::vector<double> c = coriolis_times_qd(model, data, qv.data(), qdv.data());
    std::vector<double> g = gravity_torque(model, data, qv.data());
    double sM = 0, sc = 0, sg = 0;
    for (int i = 0; i < n; ++i) {
      sc = std::max(sc, std::abs(cor(i)));
      sg = std::max(sg, std::abs(grav(i)));
      for (int j = 0; j < n; ++j) sM = std::max(sM, std::abs(H(i, j)));
    }
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < n; ++j) {
        EXPECT_NEAR(M[i * n + j], H(i, j), rel * sM) << "M" << i << j;
        worst = std::max(worst, std::abs(M[i * n + j] - H(i, j)) / sM);
      }
      EXPECT_NEAR(c[i], cor(i), rel * sc + 1e-300) << "C qd " << i;
      EXPECT_NEAR(g[i], grav(i), rel * sg + 1e-300) << "g " << i;
    }
  }
  ::testing::Test::RecordProperty("worst_relative_M", std::to_string(worst));
}

TEST(Kdl, Puma560FromDhTable) {
  Robot robot = load_robot(test::data_path("robots/puma560.json"));
  for (auto& j : robot.joints) j.motor_inertia = 0;  // KDL's ChainDynParam has no reflected motor inertia
  compare(robot, chain_from_dh(robot), 1e-9);
}

TEST(Kdl, PaperArmFromDhTable) {
  Robot robot = load_robot(test::data_path("robots/paper-3dof.json"));
  robot.payload.present = false;  // KDL gets the load as part of link 3 below
  KDL::Chain chain = chain_from_dh(robot);
  Robot with_load = load_robot(test::data_path("robots/paper-3dof.json"));
  KDL::Chain loaded;
  for (unsigned s = 0; s < chain.getNrOfSegments(); ++s) loaded.addSegment(chain.getSegment(s));
  loaded.addSegment(KDL::Segment("load", KDL::Joint(KDL::Joint::None), KDL::Frame::Identity(),
                                 KDL::RigidBodyInertia(with_load.payload.mass_max, KDL::Vector::Zero())));
  compare(with_load, loaded, 1e-9);
}

TEST(Kdl, PaperArmUrdf) {
  std::string file = test::data_path("robots/paper-3dof.urdf");
  compare(load_robot(file), chain_from_urdf(file, "base", "load"), 1e-9);
}

TEST(Kdl, Ur5Urdf) {
  std::string file = test::data_path("robots/ur5.urdf");
  compare(load_robot(file), chain_from_urdf(file, "base_link", "tool0"), 1e-9);
}

TEST(Kdl, PandaFromModifiedDhTable) {
  // Gaz et al.'s parameters in Franka's modified-DH frames: an independent composition of the frames
  const Robot robot = load_robot(test::data_path("robots/panda.json"));
  ASSERT_EQ(robot.convention, Convention::ModifiedDH);
  compare(robot, chain_from_modified_dh(robot), 1e-9);
}

TEST(Kdl, Iiwa14Urdf) {
  const std::string file = test::data_path("robots/iiwa14.urdf");
  compare(load_robot(file), chain_from_urdf(file, "iiwa_link_0", "iiwa_link_7"), 1e-9);
}

}  // namespace
}  // namespace rcgain
