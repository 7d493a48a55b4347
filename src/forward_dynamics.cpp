#include "rcgain/forward_dynamics.hpp"

#include <stdexcept>

namespace rcgain {

void forward_dynamics(const Model& model, ForwardDynamicsWorkspace& ws, const double* q, const double* qd,
                      const double* tau, double* qdd) {
  const int n = model.n;
  update_orientations(model, ws.data, q);
  const auto& h = rnea_oriented(model, ws.data, qd, static_cast<const double*>(nullptr), true);
  for (int i = 0; i < n; ++i) ws.rhs[i] = tau[i] - h[i];
  const auto& M = crba_oriented(model, ws.data);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) ws.M(i, j) = M[i * n + j];
  ws.llt.compute(ws.M);
  if (ws.llt.info() != Eigen::Success) throw std::runtime_error("forward dynamics: M(q) is not positive definite");
  Eigen::Map<Eigen::VectorXd>(qdd, n) = ws.llt.solve(ws.rhs);
}

}  // namespace rcgain
