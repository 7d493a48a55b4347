// Structural properties of the dynamics at random states of every bundled robot:
// M symmetric positive definite, Ṁ − 2C skew-symmetric, ∂M_ij/∂q_k = c_kij + c_kji, the
// Christoffel C(q,q̇)q̇ equal to the RNEA's (a second algorithm), exact derivatives against
// central finite differences, g = ∂U/∂q, and forward dynamics inverting inverse dynamics.
#include <cmath>

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include "rcgain/derivatives.hpp"
#include "rcgain/dynamics.hpp"
#include "rcgain/forward_dynamics.hpp"
#include "test_util.hpp"

namespace rcgain {
namespace {

using test::data_path;
using test::max_abs;
using test::random_vector;

class BundledRobot : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    robot = load_robot(data_path(GetParam()));
    model = build_model(robot);
    n = robot.dof();
  }
  Robot robot;
  Model model;
  int n = 0;
};

TEST_P(BundledRobot, MassMatrixSymmetricPositiveDefinite) {
  std::mt19937 rng(1);
  Data data(n);
  for (int trial = 0; trial < 200; ++trial) {
    auto q = random_vector(rng, n, -M_PI, M_PI);
    const auto& M = mass_matrix(model, data, q.data());
    Eigen::MatrixXd A(n, n);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) A(i, j) = M[i * n + j];
    EXPECT_EQ((A - A.transpose()).norm(), 0.0);
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(A);
    EXPECT_GT(es.eigenvalues().minCoeff(), 1e-6 * es.eigenvalues().maxCoeff());
  }
}

TEST_P(BundledRobot, MdotMinus2CSkewAndChristoffelIdentity) {
  std::mt19937 rng(2);
  DynamicsDerivatives<double> der(model);
  Data data(n);
  std::vector<double> M, dM;
  for (int trial = 0; trial < 50; ++trial) {
    auto q = random_vector(rng, n, -M_PI, M_PI);
    auto qd = random_vector(rng, n, -2, 2);
    der.mass_matrix_jacobian(q.data(), M, dM);
    auto c = christoffel(n, dM);
    auto C = coriolis_matrix(n, c, qd.data());
    double scale = max_abs(dM) * max_abs(qd) + 1e-12;
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        double Mdot_ij = 0, Mdot_ji = 0;
        for (int k = 0; k < n; ++k) {
          Mdot_ij += dM[(k * n + i) * n + j] * qd[k];
          Mdot_ji += dM[(k * n + j) * n + i] * qd[k];
        }
        double N_ij = Mdot_ij - 2 * C[i * n + j], N_ji = Mdot_ji - 2 * C[j * n + i];
        EXPECT_NEAR(N_ij + N_ji, 0.0, 1e-12 * scale) << i << "," << j;
        for (int k = 0; k < n; ++k)  // ∂M_ij/∂q_k = c_kij + c_kji
          EXPECT_NEAR(dM[(k * n + i) * n + j], c[(k * n + i) * n + j] + c[(k * n + j) * n + i], 1e-13 * max_abs(dM));
      }
    // C(q, q̇)q̇ from the Christoffel symbols equals the Newton–Euler recursion's.
    const auto& cqd = coriolis_times_qd(model, data, q.data(), qd.data());
    for (int k = 0; k < n; ++k) {
      double v = 0;
      for (int j = 0; j < n; ++j) v += C[k * n + j] * qd[j];
      EXPECT_NEAR(v, cqd[k], 1e-12 * scale * max_abs(qd));
    }
  }
}

TEST_P(BundledRobot, DerivativesMatchFiniteDifferences) {
  std::mt19937 rng(3);
  DynamicsDerivatives<double> der(model);
  Data data(n);
  const double h = 1e-5;
  std::vector<double> M, dM, dM1, d2M, g, dg, Mp, Mm, dMp, dMm, d2dummy;
  for (int trial = 0; trial < 20; ++trial) {
    auto q = random_vector(rng, n, -M_PI, M_PI);
    der.mass_matrix_jacobian(q.data(), M, dM);
    der.mass_matrix_hessian(q.data(), dM1, d2M);
    der.gravity_jacobian(q.data(), g, dg);
    const double sM = max_abs(M), sdM = max_abs(dM) + 1e-12, sg = max_abs(g) + 1e-12;
    for (std::size_t i = 0; i < dM.size(); ++i) EXPECT_NEAR(dM1[i], dM[i], 1e-14 * sdM);
    for (int k = 0; k < n; ++k) {
      auto qp = q, qm = q;
      qp[k] += h;
      qm[k] -= h;
      Mp = mass_matrix(model, data, qp.data());
      Mm = mass_matrix(model, data, qm.data());
      for (int ij = 0; ij < n * n; ++ij) EXPECT_NEAR(dM[k * n * n + ij], (Mp[ij] - Mm[ij]) / (2 * h), 1e-8 * sM);
      std::vector<double> gp = gravity_torque(model, data, qp.data());
      std::vector<double> gm = gravity_torque(model, data, qm.data());
      for (int i = 0; i < n; ++i) EXPECT_NEAR(dg[i * n + k], (gp[i] - gm[i]) / (2 * h), 1e-8 * sg);
      std::vector<double> Md;
      der.mass_matrix_jacobian(qp.data(), Md, dMp);
      der.mass_matrix_jacobian(qm.data(), Md, dMm);
      for (int l = 0; l < n; ++l)
        for (int ij = 0; ij < n * n; ++ij)
          EXPECT_NEAR(d2M[(l * n + k) * n * n + ij], (dMp[l * n * n + ij] - dMm[l * n * n + ij]) / (2 * h), 1e-8 * sdM);
      // g = ∂U/∂q
      double Up = potential_energy(model, data, qp.data()), Um = potential_energy(model, data, qm.data());
      EXPECT_NEAR(g[k], (Up - Um) / (2 * h), 1e-8 * sg);
    }
  }
}

TEST_P(BundledRobot, InverseAndForwardDynamicsAgree) {
  std::mt19937 rng(4);
  Data data(n);
  ForwardDynamicsWorkspace ws(n);
  for (int trial = 0; trial < 50; ++trial) {
    auto q = random_vector(rng, n, -M_PI, M_PI);
    auto qd = random_vector(rng, n, -2, 2);
    auto qdd = random_vector(rng, n, -5, 5);
    std::vector<double> tau = rnea(model, data, q.data(), qd.data(), qdd.data());
    // τ = M q̈ + (C q̇ + g) with M from the CRBA
    std::vector<double> M = mass_matrix(model, data, q.data());
    std::vector<double> nle = nonlinear_effects(model, data, q.data(), qd.data());
    double scale = max_abs(tau) + max_abs(nle);
    for (int i = 0; i < n; ++i) {
      double v = nle[i];
      for (int j = 0; j < n; ++j) v += M[i * n + j] * qdd[j];
      EXPECT_NEAR(tau[i], v, 1e-12 * scale);
    }
    std::vector<double> back(n);
    forward_dynamics(model, ws, q.data(), qd.data(), tau.data(), back.data());
    for (int i = 0; i < n; ++i) EXPECT_NEAR(back[i], qdd[i], 1e-9 * (1 + max_abs(qdd)));
  }
}

TEST_P(BundledRobot, CombinedTermsEqualSeparateOnes) {
  std::mt19937 rng(6);
  Data data(n), combined(n);
  for (int trial = 0; trial < 50; ++trial) {
    auto q = random_vector(rng, n, -M_PI, M_PI);
    auto qd = random_vector(rng, n, -2, 2);
    dynamics_terms(model, combined, q.data(), qd.data());
    std::vector<double> M = mass_matrix(model, data, q.data());
    std::vector<double> g = gravity_torque(model, data, q.data());
    std::vector<double> c = coriolis_times_qd(model, data, q.data(), qd.data());
    for (int i = 0; i < n * n; ++i) EXPECT_EQ(combined.M[i], M[i]);
    for (int i = 0; i < n; ++i) {
      EXPECT_NEAR(combined.g[i], g[i], 1e-12 * (1 + max_abs(g)));
      EXPECT_NEAR(combined.tau[i], c[i], 1e-12 * (1 + max_abs(c)));
    }
  }
}

INSTANTIATE_TEST_SUITE_P(AllBundled, BundledRobot, ::testing::ValuesIn(test::bundled_robots()),
                         [](const auto& pinfo) {
                           std::string s = pinfo.param;
                           for (char& ch : s)
                             if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                           return s;
                         });

}  // namespace
}  // namespace rcgain
