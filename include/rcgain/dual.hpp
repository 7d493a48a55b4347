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
  T d{};  ///< derivative along the seeded direction (read only when live)
  bool live = false;  ///< false: the derivative is zero (constants, and bodies before the seed)

  Dual() = default;
  Dual(double x) : v(x), d(0.0) {}  // NOLINT: implicit lift of constants
  template <class U, class = std::enable_if_t<!std::is_same_v<U, double> && std::is_constructible_v<T, const U&>>>
  Dual(const U& x) : v(x), d(0.0) {}  // NOLINT: implicit lift of inner scalars
  Dual(const T& v_, const T& d_) : v(v_), d(d_), live(true) {}

  Dual& operator+=(const Dual& o) { return *this = *this + o; }
  Dual& operator-=(const Dual& o) { return *this = *this - o; }

  friend Dual operator+(const Dual& a, const Dual& b) {
    if (a.live && b.live) return {a.v + b.v, a.d + b.d};
    if (a.live) return {a.v + b.v, a.d};
    if (b.live) return {a.v + b.v, b.d};
    return Dual(a.v + b.v);
  }
  friend Dual operator-(const Dual& a, const Dual& b) {
    if (a.live && b.live) return {a.v - b.v, a.d - b.d};
    if (a.live) return {a.v - b.v, a.d};
    if (b.live) return {a.v - b.v, -b.d};
    return Dual(a.v - b.v);
  }
  friend Dual operator-(const Dual& a) { return a.live ? Dual(-a.v, -a.d) : Dual(-a.v); }
  friend Dual operator*(const Dual& a, const Dual& b) {
    if (a.live && b.live) return {a.v * b.v, a.v * b.d + a.d * b.v};
    if (a.live) return {a.v * b.v, a.d * b.v};
    if (b.live) return {a.v * b.v, a.v * b.d};
    return Dual(a.v * b.v);
  }
  friend Dual sin(const Dual& a) {
    using std::cos;
    using std::sin;
    return a.live ? Dual(sin(a.v), a.d * cos(a.v)) : Dual(sin(a.v));
  }
  friend Dual cos(const Dual& a) {
    using std::cos;
    using std::sin;
    return a.live ? Dual(cos(a.v), -(a.d * sin(a.v))) : Dual(cos(a.v));
  }
};

/// Value and derivative parts through any nesting depth, for reading results.
template <class T> inline const T& value(const Dual<T>& a) { return a.v; }
template <class T> inline const T& deriv(const Dual<T>& a) { return a.d; }

}  // namespace rcgain
