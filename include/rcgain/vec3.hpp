// Small fixed-size 3-vectors and 3x3 matrices over any scalar type.
//
// Why not Eigen here: the dynamics kernels run on double, on dual numbers and on intervals
// (nested, e.g. Dual<Dual<Interval>>). Eigen needs a NumTraits specialisation and comparison
// semantics for every such scalar and would route interval products through its generic
// expression machinery; these ~100 lines need only +, -, * of the scalar and compile to the same
// straight-line code for double. Eigen is used for everything that is double-only (eigenvalues,
// Cholesky, linear solves).
#pragma once

#include <array>

namespace rcgain {

template <class T>
struct Vec3 {
  T x{}, y{}, z{};

  Vec3() = default;
  Vec3(T x_, T y_, T z_) : x(x_), y(y_), z(z_) {}

  template <class U>
  Vec3<U> cast() const {
    return {U(x), U(y), U(z)};
  }
  Vec3& operator+=(const Vec3& o) {
    x += o.x; y += o.y; z += o.z;
    return *this;
  }
  Vec3& operator-=(const Vec3& o) {
    x -= o.x; y -= o.y; z -= o.z;
    return *this;
  }
};

template <class T> inline Vec3<T> operator+(const Vec3<T>& a, const Vec3<T>& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
template <class T> inline Vec3<T> operator-(const Vec3<T>& a, const Vec3<T>& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
template <class T> inline Vec3<T> operator-(const Vec3<T>& a) { return {-a.x, -a.y, -a.z}; }
template <class T> inline Vec3<T> operator*(const T& s, const Vec3<T>& a) { return {s * a.x, s * a.y, s * a.z}; }
template <class T> inline T dot(const Vec3<T>& a, const Vec3<T>& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
/// a × b
template <class T> inline Vec3<T> cross(const Vec3<T>& a, const Vec3<T>& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

/// Row-major 3x3 matrix m[r][c].
template <class T>
struct Mat3 {
  std::array<std::array<T, 3>, 3> m{};

  static Mat3 identity() {
    Mat3 r;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) r.m[i][j] = T(i == j ? 1.0 : 0.0);
    return r;
  }
  static Mat3 zero() {
    Mat3 r;
    for (auto& row : r.m)
      for (auto& v : row) v = T(0.0);
    return r;
  }
  T& operator()(int r, int c) { return m[r][c]; }
  const T& operator()(int r, int c) const { return m[r][c]; }

  template <class U>
  Mat3<U> cast() const {
    Mat3<U> r;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) r.m[i][j] = U(m[i][j]);
    return r;
  }
  Vec3<T> col(int c) const { return {m[0][c], m[1][c], m[2][c]}; }
};

/// A v
template <class T> inline Vec3<T> operator*(const Mat3<T>& A, const Vec3<T>& v) {
  return {A.m[0][0] * v.x + A.m[0][1] * v.y + A.m[0][2] * v.z,
          A.m[1][0] * v.x + A.m[1][1] * v.y + A.m[1][2] * v.z,
          A.m[2][0] * v.x + A.m[2][1] * v.y + A.m[2][2] * v.z};
}
/// Aᵀ v
template <class T> inline Vec3<T> transpose_times(const Mat3<T>& A, const Vec3<T>& v) {
  return {A.m[0][0] * v.x + A.m[1][0] * v.y + A.m[2][0] * v.z,
          A.m[0][1] * v.x + A.m[1][1] * v.y + A.m[2][1] * v.z,
          A.m[0][2] * v.x + A.m[1][2] * v.y + A.m[2][2] * v.z};
}
/// A B
template <class T> inline Mat3<T> operator*(const Mat3<T>& A, const Mat3<T>& B) {
  Mat3<T> r;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r.m[i][j] = A.m[i][0] * B.m[0][j] + A.m[i][1] * B.m[1][j] + A.m[i][2] * B.m[2][j];
  return r;
}
template <class T> inline Mat3<T> operator+(const Mat3<T>& A, const Mat3<T>& B) {
  Mat3<T> r;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r.m[i][j] = A.m[i][j] + B.m[i][j];
  return r;
}
template <class T> inline Mat3<T> transpose(const Mat3<T>& A) {
  Mat3<T> r;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r.m[i][j] = A.m[j][i];
  return r;
}
/// A · Rz(c, s) where Rz is the rotation by θ about z with c = cos θ, s = sin θ.
template <class T> inline Mat3<T> times_rot_z(const Mat3<T>& A, const T& c, const T& s) {
  Mat3<T> r;
  for (int i = 0; i < 3; ++i) {
    r.m[i][0] = A.m[i][0] * c + A.m[i][1] * s;
    r.m[i][1] = A.m[i][1] * c - A.m[i][0] * s;
    r.m[i][2] = A.m[i][2];
  }
  return r;
}

}  // namespace rcgain
