// The paper arm (data/robots/paper-3dof.json and .urdf) against closed forms.
//
// Derivation. Joint 1 turns about the vertical; joints 2 and 3 are parallel and horizontal (DH
// α1 = π/2), q2 measured from the horizontal. Links 2 and 3 are uniform rods of mass m2, m3 and
// length l2, l3 (com at mid-length, inertia m l²/12 about the com across the rod, 0 along it);
// the load m is a point at the tip of link 3; link 1 has I1 about the vertical. Write
// c2 = cos q2, c3 = cos q3, c23 = cos(q2 + q3).
// * A point at distance s along link 2 is l... at horizontal radius s·c2 from axis 1, so rod 2 adds
//   ∫ (m2/l2)(s c2)² ds = m2 l2² c2²/3 to M11; a point on link 3 is at radius l2 c2 + s c23, so rod 3
//   adds m3(l2² c2² + l2 l3 c2 c23 + l3² c23²/3); the load adds m(l2 c2 + l3 c23)².
//   M11 = I1 + m2 l2² c2²/3 + m3(l2² c2² + l2 l3 c2 c23 + l3² c23²/3) + m(l2 c2 + l3 c23)².
// * Motion of joints 2, 3 is in the vertical plane of the arm, joint 1 moves every point normal to
//   it, and the thin rods have no inertia coupling the two: M12 = M13 = 0.
// * The planar two-link part with rods and a tip mass:
//   M22 = m2 l2²/3 + m3(l2² + l3²/3 + l2 l3 c3) + m(l2² + l3² + 2 l2 l3 c3),
//   M23 = m3(l3²/3 + l2 l3 c3/2) + m(l3² + l2 l3 c3),   M33 = m3 l3²/3 + m l3².
// * Potential energy U = g0 (A sin q2 + B sin(q2 + q3)) with A = m2 l2/2 + (m3 + m) l2,
//   B = m3 l3/2 + m l3, so g(q) = ∂U/∂q = (0, g0(A c2 + B c23), g0 B c23).
#include <cmath>

#include <gtest/gtest.h>

#include "rcgain/dynamics.hpp"
#include "test_util.hpp"

namespace rcgain {
namespace {

constexpr double I1 = 0.35, m2 = 17.4, m3 = 4.8, m = 0.5, l2 = 0.4318, l3 = 0.4331, g0 = 9.8;

void closed_form(const double* q, double M[3][3], double g[3]) {
  double c2 = std::cos(q[1]), c3 = std::cos(q[2]), c23 = std::cos(q[1] + q[2]);
  M[0][0] = I1 + m2 * l2 * l2 * c2 * c2 / 3 + m3 * (l2 * l2 * c2 * c2 + l2 * l3 * c2 * c23 + l3 * l3 * c23 * c23 / 3) +
            m * std::pow(l2 * c2 + l3 * c23, 2);
  M[0][1] = M[1][0] = M[0][2] = M[2][0] = 0;
  M[1][1] = m2 * l2 * l2 / 3 + m3 * (l2 * l2 + l3 * l3 / 3 + l2 * l3 * c3) + m * (l2 * l2 + l3 * l3 + 2 * l2 * l3 * c3);
  M[1][2] = M[2][1] = m3 * (l3 * l3 / 3 + l2 * l3 * c3 / 2) + m * (l3 * l3 + l2 * l3 * c3);
  M[2][2] = m3 * l3 * l3 / 3 + m * l3 * l3;
  double A = m2 * l2 / 2 + (m3 + m) * l2, B = m3 * l3 / 2 + m * l3;
  g[0] = 0;
  g[1] = g0 * (A * c2 + B * std::cos(q[1] + q[2]));
  g[2] = g0 * B * std::cos(q[1] + q[2]);
}

class PaperArm : public ::testing::TestWithParam<std::string> {};

TEST_P(PaperArm, MassMatrixAndGravityMatchClosedForm) {
  Robot robot = load_robot(test::data_path(GetParam()));
  ASSERT_EQ(robot.dof(), 3);
  Model model = build_model(robot);
  Data data(3);
  std::mt19937 rng(11);
  for (int trial = 0; trial < 500; ++trial) {
    auto q = test::random_vector(rng, 3, -M_PI, M_PI);
    double Mc[3][3], gc[3];
    closed_form(q.data(), Mc, gc);
    std::vector<double> M = mass_matrix(model, data, q.data());
    std::vector<double> g = gravity_torque(model, data, q.data());
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) EXPECT_NEAR(M[i * 3 + j], Mc[i][j], 1e-13) << i << j;
      EXPECT_NEAR(g[i], gc[i], 1e-12) << i;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(JsonAndUrdf, PaperArm, ::testing::Values("robots/paper-3dof.json", "robots/paper-3dof.urdf"),
                         [](const auto& pinfo) { return pinfo.index == 0 ? std::string("json") : std::string("urdf"); });

}  // namespace
}  // namespace rcgain
