// Forward-mode dual numbers x = v + d·ε (ε² = 0) over any scalar T, nestable
// (Dual<Dual<double>> gives exact second derivatives, Dual<Interval> enclosures of derivatives).
//
// Why not Eigen's AutoDiffScalar: it needs Eigen NumTraits for the inner scalar (not available
// for the interval type) and allocates for dynamic derivative vectors; one direction per
// evaluation is what the dynamics derivatives need (∂M/∂q_k, ∂²M/∂q_k∂q_l).
#pragma once

#include <cmath>
#include <type_traits>

namespace rcgain {

template <class T>
struct Dual {
  T v{};  ///< value
  T d{};  ///< derivative along the seeded direction

  Dual() = default;
  Dual(double x) : v(x), d(0.0) {}  // NOLINT: implicit lift of constants
  template <class U, class = std::enable_if_t<!std::is_same_v<U, double> && std::is_constructible_v<T, const U&>>>
  Dual(const U& x) : v(x), d(0.0) {}  // NOLINT: implicit lift of inner scalars
  Dual(const T& v_, const T& d_) : v(v_), d(d_) {}

  Dual& operator+=(const Dual& o) {
    v += o.v; d += o.d;
    return *this;
  }
  Dual& operator-=(const Dual& o) {
    v -= o.v; d -= o.d;
    return *this;
  }
};

template <class T> inline Dual<T> operator+(const Dual<T>& a, const Dual<T>& b) { return {a.v + b.v, a.d + b.d}; }
template <class T> inline Dual<T> operator-(const Dual<T>& a, const Dual<T>& b) { return {a.v - b.v, a.d - b.d}; }
template <class T> inline Dual<T> operator-(const Dual<T>& a) { return {-a.v, -a.d}; }
template <class T> inline Dual<T> operator*(const Dual<T>& a, const Dual<T>& b) { return {a.v * b.v, a.v * b.d + a.d * b.v}; }
template <class T> inline Dual<T> sin(const Dual<T>& a) {
  using std::cos;
  using std::sin;
  return {sin(a.v), a.d * cos(a.v)};
}
template <class T> inline Dual<T> cos(const Dual<T>& a) {
  using std::cos;
  using std::sin;
  return {cos(a.v), -(a.d * sin(a.v))};
}

/// Value and derivative parts through any nesting depth, for reading results.
template <class T> inline const T& value(const Dual<T>& a) { return a.v; }
template <class T> inline const T& deriv(const Dual<T>& a) { return a.d; }

}  // namespace rcgain
