// Rigid-body dynamics of the serial chain, M(q) q̈ + C(q, q̇) q̇ + g(q) = τ  (docs/method.md, (1)).
//
// Free functions templated on the scalar T (double, Dual<…>, Interval), Pinocchio style: a
// constant ModelTpl<T> and a mutable DataTpl<T> workspace, so the double instantiation allocates
// nothing. Recursions in body frames (Luh–Walker–Paul RNEA, Walker–Orin composite-rigid-body):
// no branch depends on a scalar value, so interval evaluation is an enclosure.
#pragma once

#include <vector>

#include "rcgain/model.hpp"

namespace rcgain {

template <class T>
struct DataTpl {
  explicit DataTpl(int n)
      : E(n), w(n), wd(n), a(n), f(n), nt(n), mc(n), hc(n), Ic(n), M(static_cast<std::size_t>(n) * n), tau(n), g(n) {}
  std::vector<Mat3<T>> E;   ///< orientation of B_i in B_{i-1}: R_i Rz(q_i)
  std::vector<Vec3<T>> w;   ///< angular velocity of body i, B_i axes
  std::vector<Vec3<T>> wd;  ///< angular acceleration
  std::vector<Vec3<T>> a;   ///< linear acceleration of B_i's origin, gravity included
  std::vector<Vec3<T>> f;   ///< force on body i from its parent
  std::vector<Vec3<T>> nt;  ///< moment about B_i's origin on body i from its parent
  std::vector<T> mc;        ///< composite mass of the subtree at i
  std::vector<Vec3<T>> hc;  ///< composite first moment
  std::vector<Mat3<T>> Ic;  ///< composite inertia about B_i's origin
  std::vector<T> M;         ///< M(q), row-major n×n (crba)
  std::vector<T> tau;       ///< joint torques (rnea)
  std::vector<T> g;         ///< g(q) (dynamics_terms)
};

using Data = DataTpl<double>;

/// E_i = R_i Rz(q_i) for all bodies.
template <class T>
void update_orientations(const ModelTpl<T>& model, DataTpl<T>& data, const T* q) {
  using std::cos;
  using std::sin;
  for (int i = 0; i < model.n; ++i) data.E[i] = times_rot_z(model.R[i], cos(q[i]), sin(q[i]));
}

/// Inverse dynamics τ = M(q) q̈ + C(q, q̇) q̇ + g(q) by the recursive Newton–Euler algorithm.
/// qdd == nullptr means q̈ = 0 (then τ = C(q, q̇) q̇ + g(q)); qd == nullptr means q̇ = 0;
/// with_gravity = false drops g(q). Orientations must be current (update_orientations).
/// Forward pass (body frames, e_z the joint axis):
///   ω_i = E_iᵀ ω_{i−1} + e_z q̇_i,   ω̇_i = E_iᵀ ω̇_{i−1} + e_z q̈_i + (E_iᵀ ω_{i−1}) × e_z q̇_i,
///   a_i = E_iᵀ (a_{i−1} + ω̇_{i−1} × p_i + ω_{i−1} × (ω_{i−1} × p_i)),   a_{−1} = −gravity,
///   f_i = m_i a_i + ω̇_i × h_i + ω_i × (ω_i × h_i),   n_i = I_i ω̇_i + ω_i × I_i ω_i + h_i × a_i;
/// backward pass: F_i = f_i + E_{i+1} F_{i+1},  N_i = n_i + E_{i+1} N_{i+1} + p_{i+1} × E_{i+1} F_{i+1},
///   τ_i = e_z · N_i + armature_i q̈_i.
template <class T>
const std::vector<T>& rnea_oriented(const ModelTpl<T>& model, DataTpl<T>& data, const T* qd, const T* qdd,
                                    bool with_gravity = true) {
  const int n = model.n;
  const T zero(0.0);
  Vec3<T> w{zero, zero, zero}, wd{zero, zero, zero};
  Vec3<T> a = with_gravity ? -model.gravity : Vec3<T>{zero, zero, zero};
  for (int i = 0; i < n; ++i) {
    const Mat3<T>& E = data.E[i];
    Vec3<T> a_par = a + cross(wd, model.p[i]) + cross(w, cross(w, model.p[i]));
    Vec3<T> wr = transpose_times(E, w);  // parent's ω in B_i axes
    Vec3<T> wdr = transpose_times(E, wd);
    a = transpose_times(E, a_par);
    if (qd) {
      w = {wr.x, wr.y, wr.z + qd[i]};
      // (E_iᵀ ω_{i−1}) × e_z q̇_i = (wr.y q̇, −wr.x q̇, 0)
      wd = {wdr.x + wr.y * qd[i], wdr.y - wr.x * qd[i], wdr.z};
    } else {
      w = wr;
      wd = wdr;
    }
    if (qdd) wd.z = wd.z + qdd[i];
    data.w[i] = w;
    data.wd[i] = wd;
    data.a[i] = a;
    const Vec3<T>& h = model.h[i];
    const Mat3<T>& I = model.I[i];
    data.f[i] = model.mass[i] * a + cross(wd, h) + cross(w, cross(w, h));
    data.nt[i] = I * wd + cross(w, I * w) + cross(h, a);
  }
  for (int i = n - 1; i >= 0; --i) {
    if (i + 1 < n) {
      const Mat3<T>& E = data.E[i + 1];
      Vec3<T> Fc = E * data.f[i + 1];
      data.f[i] += Fc;
      data.nt[i] += E * data.nt[i + 1] + cross(model.p[i + 1], Fc);
    }
    data.tau[i] = data.nt[i].z;
    if (qdd) data.tau[i] = data.tau[i] + model.armature[i] * qdd[i];
  }
  return data.tau;
}

/// Inverse dynamics τ = M(q) q̈ + C(q, q̇) q̇ + g(q) (docs/method.md (1) with d = 0).
template <class T>
const std::vector<T>& rnea(const ModelTpl<T>& model, DataTpl<T>& data, const T* q, const T* qd, const T* qdd) {
  update_orientations(model, data, q);
  return rnea_oriented(model, data, qd, qdd, true);
}

/// C(q, q̇) q̇ + g(q).
template <class T>
const std::vector<T>& nonlinear_effects(const ModelTpl<T>& model, DataTpl<T>& data, const T* q, const T* qd) {
  update_orientations(model, data, q);
  return rnea_oriented(model, data, qd, static_cast<const T*>(nullptr), true);
}

/// g(q) = ∂U/∂q, the gravity torque, from composite first moments (no velocity terms):
/// hc_i = h_i + Σ_children (E_c hc_c + m_c p_c) (composite mass m_c), a_i = E_iᵀ a_{i−1} with
/// a_{−1} = −gravity, and g_i = e_z · (hc_i × a_i). Result in data.g.
template <class T>
const std::vector<T>& gravity_torque(const ModelTpl<T>& model, DataTpl<T>& data, const T* q) {
  update_orientations(model, data, q);
  const int n = model.n;
  for (int i = n - 1; i >= 0; --i) {
    data.mc[i] = model.mass[i];
    data.hc[i] = model.h[i];
    if (i + 1 < n) {
      data.mc[i] = data.mc[i] + data.mc[i + 1];
      data.hc[i] += data.E[i + 1] * data.hc[i + 1] + data.mc[i + 1] * model.p[i + 1];
    }
  }
  Vec3<T> a = -model.gravity;
  for (int i = 0; i < n; ++i) {
    a = transpose_times(data.E[i], a);
    data.g[i] = data.hc[i].x * a.y - data.hc[i].y * a.x;
  }
  return data.g;
}

/// C(q, q̇) q̇, the Coriolis and centrifugal torque.
template <class T>
const std::vector<T>& coriolis_times_qd(const ModelTpl<T>& model, DataTpl<T>& data, const T* q, const T* qd) {
  update_orientations(model, data, q);
  return rnea_oriented(model, data, qd, static_cast<const T*>(nullptr), false);
}

/// M(q) by the composite-rigid-body algorithm; orientations must be current.
/// Composite inertia of the subtree at i, moved into B_{i−1} (rotation E = E_i, offset p = p_i,
/// s = E hc_i):  m' = m,  h' = s + m p,  I' = E I Eᵀ + m(|p|²1 − p pᵀ) + 2(p·s)1 − s pᵀ − p sᵀ.
/// Column i: the spatial force of unit q̇_i on the composite body, L = e_z × hc_i, A = Ic_i e_z,
/// carried to the root (L ← E L, A ← E A + p × L); M_ji = e_z · A in B_j.
template <class T>
const std::vector<T>& crba_oriented(const ModelTpl<T>& model, DataTpl<T>& data) {
  const int n = model.n;
  for (int i = 0; i < n; ++i) {
    data.mc[i] = model.mass[i];
    data.hc[i] = model.h[i];
    data.Ic[i] = model.I[i];
  }
  for (int i = n - 1; i > 0; --i) {
    const Mat3<T>& E = data.E[i];
    const Vec3<T>& p = model.p[i];
    const T& m = data.mc[i];
    Vec3<T> s = E * data.hc[i];
    const Mat3<T> EI = E * data.Ic[i];
    T pp = dot(p, p);
    T ps2 = T(2.0) * dot(p, s);
    const T pv[3] = {p.x, p.y, p.z};
    const T sv[3] = {s.x, s.y, s.z};
    Mat3<T>& P = data.Ic[i - 1];
    // I' is symmetric: its upper triangle, (E Ic) Eᵀ entry by entry, mirrored (an enclosure of
    // an upper entry encloses the equal lower one)
    for (int r = 0; r < 3; ++r)
      for (int c = r; c < 3; ++c) {
        T v = EI.m[r][0] * E.m[c][0] + EI.m[r][1] * E.m[c][1] + EI.m[r][2] * E.m[c][2] - m * (pv[r] * pv[c]) -
              sv[r] * pv[c] - pv[r] * sv[c];
        if (r == c) v = v + m * pp + ps2;
        P.m[r][c] = P.m[r][c] + v;
        if (c != r) P.m[c][r] = P.m[r][c];
      }
    data.mc[i - 1] = data.mc[i - 1] + m;
    data.hc[i - 1] += s + m * p;
  }
  for (int i = 0; i < n; ++i) {
    Vec3<T> L{-data.hc[i].y, data.hc[i].x, T(0.0)};
    Vec3<T> A = data.Ic[i].col(2);
    data.M[i * n + i] = A.z + model.armature[i];
    for (int j = i - 1; j >= 0; --j) {
      const Mat3<T>& E = data.E[j + 1];
      L = E * L;
      A = E * A + cross(model.p[j + 1], L);
      data.M[j * n + i] = A.z;
      data.M[i * n + j] = A.z;
    }
  }
  return data.M;
}

/// M(q), the joint-space inertia matrix (row-major), reflected motor inertia on the diagonal.
template <class T>
const std::vector<T>& mass_matrix(const ModelTpl<T>& model, DataTpl<T>& data, const T* q) {
  update_orientations(model, data, q);
  return crba_oriented(model, data);
}

/// M(q), C(q, q̇)q̇ and g(q) together, sharing the orientations: data.M, data.tau = C q̇, data.g.
/// After the CRBA the composite first moments give gravity without another pass: with a_i the
/// gravity acceleration −gravity in B_i axes, g_i = e_z · (hc_i × a_i).
template <class T>
void dynamics_terms(const ModelTpl<T>& model, DataTpl<T>& data, const T* q, const T* qd) {
  update_orientations(model, data, q);
  crba_oriented(model, data);
  Vec3<T> a = -model.gravity;
  for (int i = 0; i < model.n; ++i) {
    a = transpose_times(data.E[i], a);
    const Vec3<T>& h = data.hc[i];
    data.g[i] = h.x * a.y - h.y * a.x;
  }
  rnea_oriented(model, data, qd, static_cast<const T*>(nullptr), false);
}

/// World pose of every body frame (for energies and tests): R0[i], o0[i] of B_i in the base.
template <class T>
void body_poses(const ModelTpl<T>& model, DataTpl<T>& data, const T* q, std::vector<Mat3<T>>& R0,
                std::vector<Vec3<T>>& o0) {
  update_orientations(model, data, q);
  R0.resize(model.n);
  o0.resize(model.n);
  Mat3<T> R = Mat3<T>::identity();
  Vec3<T> o{T(0.0), T(0.0), T(0.0)};
  for (int i = 0; i < model.n; ++i) {
    o = o + R * model.p[i];
    R = R * data.E[i];
    R0[i] = R;
    o0[i] = o;
  }
}

/// Potential energy U(q) = −Σ gravityᵀ (m_i o_i + R_i h_i), so that g(q) = ∂U/∂q.
template <class T>
T potential_energy(const ModelTpl<T>& model, DataTpl<T>& data, const T* q) {
  std::vector<Mat3<T>> R0;
  std::vector<Vec3<T>> o0;
  body_poses(model, data, q, R0, o0);
  T U(0.0);
  for (int i = 0; i < model.n; ++i) U = U - dot(model.gravity, model.mass[i] * o0[i] + R0[i] * model.h[i]);
  return U;
}

/// Kinetic energy ½ q̇ᵀ M(q) q̇.
template <class T>
T kinetic_energy(const ModelTpl<T>& model, DataTpl<T>& data, const T* q, const T* qd) {
  const auto& M = mass_matrix(model, data, q);
  T K(0.0);
  for (int i = 0; i < model.n; ++i)
    for (int j = 0; j < model.n; ++j) K = K + qd[i] * M[i * model.n + j] * qd[j];
  return T(0.5) * K;
}

}  // namespace rcgain
