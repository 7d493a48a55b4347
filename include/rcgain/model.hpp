// The kinematic-tree model the dynamics run on (Pinocchio's Model), templated on the parameter
// scalar S so that the same robot can be built in double, or in intervals for certified bounds
// (the DH rotations are then enclosures of the exact ones, and a payload mass may be a range).
//
// Frames: body i's frame B_i is the frame of joint i turned by q_i about its z axis. The fixed
// placement (R_i, p_i) is joint i's frame in B_{i-1} (B_{-1} = base), so
//     B_i in B_{i-1}:  rotation R_i · Rz(q_i),  origin p_i.
// Inertial parameters of body i about the origin of B_i, in B_i axes: mass m_i, first moment
// h_i = m_i c_i, rotational inertia I_i = I_{c,i} + m_i(|c_i|²·1 − c_i c_iᵀ).
#pragma once

#include <cmath>
#include <vector>

#include "rcgain/robot.hpp"
#include "rcgain/vec3.hpp"

namespace rcgain {

template <class S>
struct ModelTpl {
  int n = 0;                       ///< number of joints
  std::vector<Mat3<S>> R;          ///< joint i's frame in B_{i-1}: rotation
  std::vector<Vec3<S>> p;          ///< joint i's frame in B_{i-1}: origin
  std::vector<S> mass;             ///< m_i
  std::vector<Vec3<S>> h;          ///< h_i = m_i c_i
  std::vector<Mat3<S>> I;          ///< inertia about B_i's origin
  std::vector<S> armature;         ///< reflected motor inertia Jm·G², added to M_ii
  Vec3<S> gravity;                 ///< in the base frame

  /// The same model in another scalar type (a lossless lift, e.g. double → Dual<double>).
  template <class T>
  ModelTpl<T> cast() const {
    ModelTpl<T> m;
    m.n = n;
    for (int i = 0; i < n; ++i) {
      m.R.push_back(R[i].template cast<T>());
      m.p.push_back(p[i].template cast<T>());
      m.mass.push_back(T(mass[i]));
      m.h.push_back(h[i].template cast<T>());
      m.I.push_back(I[i].template cast<T>());
      m.armature.push_back(T(armature[i]));
    }
    m.gravity = gravity.template cast<T>();
    return m;
  }
};

using Model = ModelTpl<double>;

namespace detail {

template <class S>
Mat3<S> rot_x(const S& alpha) {
  using std::cos;
  using std::sin;
  S c = cos(alpha), s = sin(alpha);
  Mat3<S> r = Mat3<S>::zero();
  r.m[0][0] = S(1.0);
  r.m[1][1] = c;
  r.m[1][2] = -s;
  r.m[2][1] = s;
  r.m[2][2] = c;
  return r;
}

template <class S>
Mat3<S> rot_z(const S& theta) {
  using std::cos;
  using std::sin;
  S c = cos(theta), s = sin(theta);
  Mat3<S> r = Mat3<S>::zero();
  r.m[0][0] = c;
  r.m[0][1] = -s;
  r.m[1][0] = s;
  r.m[1][1] = c;
  r.m[2][2] = S(1.0);
  return r;
}

/// A rotation whose third column is the unit vector u (so Rz in the new frame turns about u).
/// Axis-aligned u gives an exact signed permutation; otherwise Rodrigues' formula from z to u.
template <class S>
Mat3<S> align_z_to(const Vec3<double>& u) {
  Mat3<double> A = Mat3<double>::zero();
  const double ax[3] = {u.x, u.y, u.z};
  for (int k = 0; k < 3; ++k) {
    if (std::fabs(ax[k]) == 1.0 && ax[(k + 1) % 3] == 0.0 && ax[(k + 2) % 3] == 0.0) {
      double s = ax[k];
      // columns (e_{k+1}, s·e_{k+2}, s·e_k): a right-handed frame with z along s·e_k.
      A.m[(k + 1) % 3][0] = 1.0;
      A.m[(k + 2) % 3][1] = s;
      A.m[k][2] = s;
      return A.template cast<S>();
    }
  }
  // An orthonormal right-handed frame (b1, b2, u) that is well conditioned for every unit u
  // (Duff et al., "Building an orthonormal basis, revisited", JCGT 2017): with s = sign(u_z) and
  // k = 1/(s + u_z), |s + u_z| ≥ 1, so no cancellation anywhere on the sphere.
  //   b1 = (1 − s·x²k, −s·xyk, −s·x),   b2 = (−xyk, s − y²k, −y).
  // Rodrigues' z → u form, 1 + [v]× + [v]×²/(1 + u_z), loses all accuracy as u → −z: an axis 1e-8
  // rad off −z gave a frame with errors ~1e-8. Columns orthonormal for any unit
  // u; u itself was normalised in double, so the frame is orthogonal to within a few ulps.
  const double sg = u.z >= 0 ? 1.0 : -1.0;
  S x(u.x), y(u.y), z(u.z), s(sg);
  S k = S(1.0) / (s + z);
  S xyk = x * y * k;
  Mat3<S> R;
  R.m = {{{S(1.0) - s * x * x * k, -xyk, x}, {-(s * xyk), s - y * y * k, y}, {-(s * x), -y, z}}};
  return R;
}

/// The body-frame pose of a link frame L given in B coordinates: com and inertia transform.
template <class S>
void add_inertial(const LinkInertial& l, const Mat3<S>& R_BL, const Vec3<S>& p_BL, S& m, Vec3<S>& h, Mat3<S>& I) {
  S mass(l.mass);
  Vec3<S> c = R_BL * l.com.cast<S>() + p_BL;
  Mat3<S> Ic = R_BL * l.inertia.matrix().cast<S>() * transpose(R_BL);
  S cc = dot(c, c);
  const S cv[3] = {c.x, c.y, c.z};
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) I.m[a][b] = I.m[a][b] + Ic.m[a][b] + mass * ((a == b ? cc : S(0.0)) - cv[a] * cv[b]);
  m = m + mass;
  h = h + mass * c;
}

}  // namespace detail

/// Builds the model of `robot` in scalar S with payload mass `payload_mass` (ignored when the
/// robot has no payload). All trigonometry of the DH parameters is done in S.
template <class S>
ModelTpl<S> build_model(const Robot& robot, const S& payload_mass) {
  using detail::rot_x;
  using detail::rot_z;
  const int n = robot.dof();
  ModelTpl<S> M;
  M.n = n;
  M.gravity = robot.gravity.cast<S>();
  // Link frame L_i in body frame B_i, per convention.
  std::vector<Mat3<S>> R_BL(n);
  std::vector<Vec3<S>> p_BL(n);
  std::vector<Mat3<S>> align(n);
  for (int i = 0; i < n; ++i) {
    const JointDesc& j = robot.joints[i];
    switch (robot.convention) {
      case Convention::StandardDH: {
        // B_i = frame_{i-1}·Rz(offset_i + q_i); L_i = B_i · Tz(d_i) Tx(a_i) Rx(α_i).
        R_BL[i] = rot_x(S(j.dh.alpha));
        p_BL[i] = {S(j.dh.a), S(0.0), S(j.dh.d)};
        Mat3<S> Rz = rot_z(S(j.dh.offset));
        if (i == 0) {
          M.R.push_back(Rz);
          M.p.push_back({S(0.0), S(0.0), S(0.0)});
        } else {
          M.R.push_back(R_BL[i - 1] * Rz);
          M.p.push_back(p_BL[i - 1]);
        }
        break;
      }
      case Convention::ModifiedDH: {
        // B_i = L_i = B_{i-1} · Rx(α_{i-1}) Tx(a_{i-1}) Rz(offset_i + q_i) Tz(d_i).
        using std::cos;
        using std::sin;
        S al(j.dh.alpha), d(j.dh.d);
        R_BL[i] = Mat3<S>::identity();
        p_BL[i] = {S(0.0), S(0.0), S(0.0)};
        M.R.push_back(rot_x(al) * rot_z(S(j.dh.offset)));
        M.p.push_back({S(j.dh.a), -(d * sin(al)), d * cos(al)});
        break;
      }
      case Convention::Frames: {
        // B_i = L_i · A_i with A_i e_z = axis_i; joint frame in L_{i-1} is (R, p).
        align[i] = detail::align_z_to<S>(j.frame.axis);
        R_BL[i] = transpose(align[i]);
        p_BL[i] = {S(0.0), S(0.0), S(0.0)};
        Mat3<S> Rj = j.frame.R.cast<S>();
        Vec3<S> pj = j.frame.p.cast<S>();
        if (i > 0) {
          Rj = transpose(align[i - 1]) * Rj;
          pj = transpose(align[i - 1]) * pj;
        }
        M.R.push_back(Rj * align[i]);
        M.p.push_back(pj);
        break;
      }
    }
    S m(0.0);
    Vec3<S> h{S(0.0), S(0.0), S(0.0)};
    Mat3<S> I = Mat3<S>::zero();
    detail::add_inertial(j.link, R_BL[i], p_BL[i], m, h, I);
    if (i == n - 1 && robot.payload.present) {
      LinkInertial point;  // a point mass of unit mass, scaled by payload_mass below
      point.mass = 1.0;
      point.com = robot.payload.com;
      S m1(0.0);
      Vec3<S> h1{S(0.0), S(0.0), S(0.0)};
      Mat3<S> I1 = Mat3<S>::zero();
      detail::add_inertial(point, R_BL[i], p_BL[i], m1, h1, I1);
      m = m + payload_mass * m1;
      h = h + payload_mass * h1;
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) I.m[a][b] = I.m[a][b] + payload_mass * I1.m[a][b];
    }
    M.mass.push_back(m);
    M.h.push_back(h);
    M.I.push_back(I);
    M.armature.push_back(S(j.motor_inertia) * S(j.gear_ratio) * S(j.gear_ratio));  // Jm·G², rounded in S
  }
  return M;
}

/// The double-precision model at the payload's nominal (heaviest) mass.
inline Model build_model(const Robot& robot) { return build_model<double>(robot, robot.payload.nominal()); }

}  // namespace rcgain
