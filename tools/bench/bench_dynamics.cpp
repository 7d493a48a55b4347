// M(q), C(q, q̇)q̇ and g(q) together for puma560: rcgain against KDL's ChainDynParam, same states.
#include <random>

#include <benchmark/benchmark.h>
#include <kdl/chaindynparam.hpp>

#include "rcgain/derivatives.hpp"
#include "rcgain/dynamics.hpp"

namespace {

constexpr int kStates = 64;

struct Puma {
  Puma() : robot(rcgain::load_robot(std::string(RCGAIN_DATA_DIR) + "/robots/puma560.json")) {
    for (auto& j : robot.joints) j.motor_inertia = 0;  // as KDL sees it
    model = rcgain::build_model(robot);
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-3, 3);
    for (int s = 0; s < kStates; ++s)
      for (int i = 0; i < 6; ++i) {
        q[s][i] = u(rng);
        qd[s][i] = u(rng);
      }
    for (const auto& j : robot.joints) {
      const auto& I = j.link.inertia;
      chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::RotZ), KDL::Frame::DH(j.dh.a, j.dh.alpha, j.dh.d, j.dh.offset),
                                    KDL::RigidBodyInertia(j.link.mass, KDL::Vector(j.link.com.x, j.link.com.y, j.link.com.z),
                                                          KDL::RotationalInertia(I.xx, I.yy, I.zz, I.xy, I.xz, I.yz))));
    }
  }
  rcgain::Robot robot;
  rcgain::Model model;
  KDL::Chain chain;
  double q[kStates][6], qd[kStates][6];
};

const Puma& puma() {
  static Puma p;
  return p;
}

void BM_rcgain_M_Cqd_g_puma560(benchmark::State& st) {
  const Puma& p = puma();
  rcgain::Data data(6);
  int s = 0;
  for (auto _ : st) {
    rcgain::dynamics_terms(p.model, data, p.q[s], p.qd[s]);
    benchmark::DoNotOptimize(data.M.data());
    benchmark::DoNotOptimize(data.tau.data());
    benchmark::DoNotOptimize(data.g.data());
    s = (s + 1) % kStates;
  }
}
BENCHMARK(BM_rcgain_M_Cqd_g_puma560);

void BM_kdl_M_Cqd_g_puma560(benchmark::State& st) {
  const Puma& p = puma();
  KDL::ChainDynParam dyn(p.chain, KDL::Vector(0, 0, -9.81));
  KDL::JntArray q(6), qd(6), c(6), g(6);
  KDL::JntSpaceInertiaMatrix H(6);
  int s = 0;
  for (auto _ : st) {
    for (int i = 0; i < 6; ++i) {
      q(i) = p.q[s][i];
      qd(i) = p.qd[s][i];
    }
    dyn.JntToMass(q, H);
    dyn.JntToCoriolis(q, qd, c);
    dyn.JntToGravity(q, g);
    benchmark::DoNotOptimize(H.data.data());
    benchmark::DoNotOptimize(c.data.data());
    benchmark::DoNotOptimize(g.data.data());
    s = (s + 1) % kStates;
  }
}
BENCHMARK(BM_kdl_M_Cqd_g_puma560);

void BM_rcgain_mass_matrix_hessian_puma560(benchmark::State& st) {
  const Puma& p = puma();
  rcgain::DynamicsDerivatives<double> der(p.model);
  std::vector<double> dM, d2M;
  int s = 0;
  for (auto _ : st) {
    der.mass_matrix_hessian(p.q[s], dM, d2M);
    benchmark::DoNotOptimize(d2M.data());
    s = (s + 1) % kStates;
  }
}
BENCHMARK(BM_rcgain_mass_matrix_hessian_puma560);

}  // namespace

BENCHMARK_MAIN();
