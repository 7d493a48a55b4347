// Exact derivatives of the dynamics by forward-mode automatic differentiation of the same
// templated kernels (dynamics.hpp): ∂M/∂q_k, ∂²M/∂q_k∂q_l, ∂g/∂q; and from them the
// Christoffel symbols of the first kind, their derivatives and C(q, q̇) (docs/method.md, (1)).
//
// Index layout (row-major, n joints):
//   dM [(k·n + i)·n + j]         = ∂M_ij/∂q_k
//   d2M[((k·n + l)·n + i)·n + j] = ∂²M_ij/∂q_k∂q_l
//   dg [i·n + j]                 = ∂g_i/∂q_j
//   c  [(i·n + j)·n + k]         = c_ijk
//   dc [((i·n + j)·n + k)·n + l] = ∂c_ijk/∂q_l
#pragma once

#include <vector>

#include "rcgain/dual.hpp"
#include "rcgain/dynamics.hpp"

namespace rcgain {

/// Workspace for the derivative evaluations of one model in scalar S (S = double or Interval).
template <class S>
class DynamicsDerivatives {
 public:
  using D1 = Dual<S>;
  using D2 = Dual<Dual<S>>;

  explicit DynamicsDerivatives(const ModelTpl<S>& model)
      : n_(model.n), model_(model), m1_(model.template cast<D1>()), m2_(model.template cast<D2>()), data_(model.n),
        d1_(model.n), d2_(model.n), q1_(model.n), q2_(model.n) {}

  int dof() const { return n_; }

  /// M(q) and ∂M_ij/∂q_k (n − 1 evaluations of the CRBA in Dual<S>). ∂M/∂q_0 = 0 exactly and is
  /// not evaluated: the CRBA never reads the first joint's rotation (turning the whole chain about
  /// a fixed axis leaves the joint-space inertia unchanged).
  void mass_matrix_jacobian(const S* q, std::vector<S>& M, std::vector<S>& dM) {
    const int n = n_;
    M.assign(static_cast<std::size_t>(n) * n, S(0.0));
    dM.assign(static_cast<std::size_t>(n) * n * n, S(0.0));
    if (n == 1) {
      std::vector<S> q0(q, q + 1);
      M = mass_matrix(model_, data_, q0.data());
      return;
    }
    for (int k = 1; k < n; ++k) {
      for (int i = 0; i < n; ++i) q1_[i] = D1(q[i], S(i == k ? 1.0 : 0.0));
      const auto& Md = mass_matrix(m1_, d1_, q1_.data());
      for (int ij = 0; ij < n * n; ++ij) {
        if (k == 1) M[ij] = Md[ij].v;
        dM[k * n * n + ij] = Md[ij].d;
      }
    }
  }

  /// ∂M_ij/∂q_k and ∂²M_ij/∂q_k∂q_l (n(n−1)/2 evaluations of the CRBA in Dual<Dual<S>>; the
  /// derivatives in q_0 are exactly 0, see mass_matrix_jacobian).
  void mass_matrix_hessian(const S* q, std::vector<S>& dM, std::vector<S>& d2M) {
    const int n = n_;
    const std::size_t nn = static_cast<std::size_t>(n) * n;
    dM.assign(nn * n, S(0.0));
    d2M.assign(nn * nn, S(0.0));
    for (int k = 1; k < n; ++k)
      for (int l = k; l < n; ++l) {
        for (int i = 0; i < n; ++i)
          q2_[i] = D2(Dual<S>(q[i], S(i == l ? 1.0 : 0.0)), Dual<S>(S(i == k ? 1.0 : 0.0), S(0.0)));
        const auto& Md = mass_matrix(m2_, d2_, q2_.data());
        for (std::size_t ij = 0; ij < nn; ++ij) {
          d2M[(k * n + l) * nn + ij] = Md[ij].d.d;
          d2M[(l * n + k) * nn + ij] = Md[ij].d.d;
          if (k == l) dM[k * nn + ij] = Md[ij].d.v;
        }
      }
  }

  /// g(q) and ∂g_i/∂q_j (n evaluations of the gravity recursion in Dual<S>).
  void gravity_jacobian(const S* q, std::vector<S>& g, std::vector<S>& dg) {
    const int n = n_;
    g.assign(n, S(0.0));
    dg.assign(static_cast<std::size_t>(n) * n, S(0.0));
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) q1_[i] = D1(q[i], S(i == j ? 1.0 : 0.0));
      const auto& gd = gravity_torque(m1_, d1_, q1_.data());
      for (int i = 0; i < n; ++i) {
        if (j == 0) g[i] = gd[i].v;
        dg[i * n + j] = gd[i].d;
      }
    }
  }

 private:
  int n_;
  ModelTpl<S> model_;
  ModelTpl<D1> m1_;
  ModelTpl<D2> m2_;
  DataTpl<S> data_;
  DataTpl<D1> d1_;
  DataTpl<D2> d2_;
  std::vector<D1> q1_;
  std::vector<D2> q2_;
};

/// Christoffel symbols of the first kind (docs/method.md):
///   c_ijk = ½ (∂M_kj/∂q_i + ∂M_ki/∂q_j − ∂M_ij/∂q_k),   C(q, q̇)_kj = Σ_i c_ijk q̇_i.
template <class S>
std::vector<S> christoffel(int n, const std::vector<S>& dM) {
  std::vector<S> c(static_cast<std::size_t>(n) * n * n);
  auto d = [&](int k, int i, int j) -> const S& { return dM[(k * n + i) * n + j]; };
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k) c[(i * n + j) * n + k] = S(0.5) * (d(i, k, j) + d(j, k, i) - d(k, i, j));
  return c;
}

/// ∂c_ijk/∂q_l = ½ (∂²M_kj/∂q_i∂q_l + ∂²M_ki/∂q_j∂q_l − ∂²M_ij/∂q_k∂q_l).
template <class S>
std::vector<S> christoffel_derivatives(int n, const std::vector<S>& d2M) {
  const std::size_t nn = static_cast<std::size_t>(n) * n;
  std::vector<S> dc(nn * nn);
  auto d = [&](int a, int b, int i, int j) -> const S& { return d2M[((a * n + b) * n + i) * n + j]; };
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k)
        for (int l = 0; l < n; ++l)
          dc[((i * n + j) * n + k) * n + l] = S(0.5) * (d(i, l, k, j) + d(j, l, k, i) - d(k, l, i, j));
  return dc;
}

/// C(q, q̇)_kj = Σ_i c_ijk q̇_i, row-major n×n, from the Christoffel symbols.
template <class S>
std::vector<S> coriolis_matrix(int n, const std::vector<S>& c, const S* qd) {
  std::vector<S> C(static_cast<std::size_t>(n) * n, S(0.0));
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) C[k * n + j] = C[k * n + j] + c[(i * n + j) * n + k] * qd[i];
  return C;
}

}  // namespace rcgain
