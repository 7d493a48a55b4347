// Forward dynamics in double precision: q̈ = M(q)⁻¹ (τ + d − C(q, q̇) q̇ − g(q))  (docs/method.md, (1)).
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "rcgain/dynamics.hpp"

namespace rcgain {

/// Workspace: the dynamics data and a Cholesky factorisation reused between calls.
struct ForwardDynamicsWorkspace {
  explicit ForwardDynamicsWorkspace(int n) : data(n), M(n, n), rhs(n), llt(n) {}
  Data data;
  Eigen::MatrixXd M;
  Eigen::VectorXd rhs;
  Eigen::LLT<Eigen::MatrixXd> llt;
};

/// q̈ = M(q)⁻¹ (tau − C(q, q̇) q̇ − g(q)); `tau` is the total generalised force u + d.
/// Throws std::runtime_error when M(q) is not numerically positive definite.
void forward_dynamics(const Model& model, ForwardDynamicsWorkspace& ws, const double* q, const double* qd,
                      const double* tau, double* qdd);

}  // namespace rcgain
