// The sound interval scalar: Boost.Interval with a rounding policy that never switches the FPU
// rounding mode.
//
// Every operation runs in round-to-nearest; its exact rounding error is found with an error-free
// transformation (Knuth's TwoSum for ±, Dekker's TwoProduct for ×), and the bound moves one ulp
// outward only when the result was inexact, so exact results (0·x, x + 0, small integers) stay
// exact. Division and square root move one ulp outward always (their error is below one ulp).
//
// sin and cos: Boost.Interval reduces the argument against rigorous enclosures of π and splits
// into monotone pieces (boost/numeric/interval/transc.hpp); the policy supplies cos at the piece
// ends. glibc's cos is within 1 ulp in round-to-nearest on x86-64 (glibc manual, "Errors in Math
// Functions"); the policy moves 2 ulps outward and clamps to [−1, 1]. tests/test_interval.cpp
// checks the enclosures against MPFR at 200-bit precision, at points and on ranges across the
// extrema and on wide arguments. A point argument 0 gives exactly sin = 0, cos = 1.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <ostream>

#include <boost/numeric/interval.hpp>

namespace rcgain {

namespace detail {

inline double next_down(double x) {
  if (!(x == x) || x == -std::numeric_limits<double>::infinity()) return x;
  if (x == 0) return -std::numeric_limits<double>::denorm_min();
  std::uint64_t b;
  std::memcpy(&b, &x, 8);
  b = x > 0 ? b - 1 : b + 1;
  std::memcpy(&x, &b, 8);
  return x;
}
inline double next_up(double x) { return -next_down(-x); }

/// Exact error of s = fl(a + b): a + b = s + e (Knuth's TwoSum; exact barring overflow).
inline double two_sum_error(double a, double b, double s) {
  double bb = s - a;
  return (a - (s - bb)) + (b - bb);
}

/// Exact error of p = fl(a·b): a·b = p + e (Dekker's TwoProduct). Returns NaN where the
/// splitting could overflow or underflow, which callers treat as "inexact". That includes a
/// product of non-zero factors that underflowed to 0 (1e-200·1e-200): the error terms underflow
/// too and would report it exact, so [1e-200]·[1e-200] must round outward, not become [0, 0].
inline double two_product_error(double a, double b, double p) {
  const double fa = std::fabs(a), fb = std::fabs(b), fp = std::fabs(p);
  if (fa > 1e150 || fb > 1e150 || fp < 1e-280 || !std::isfinite(p)) return std::numeric_limits<double>::quiet_NaN();
  constexpr double split = 134217729.0;  // 2^27 + 1
  double ca = split * a, ah = ca - (ca - a), al = a - ah;
  double cb = split * b, bh = cb - (cb - b), bl = b - bh;
  return (((ah * bh - p) + ah * bl) + al * bh) + al * bl;
}

/// Boost.Interval rounding policy: round-to-nearest plus exact error detection (see above).
struct NearestOutwardRounding {
  // No FPU state to save or restore: the "unprotected" variant is the same policy.
  using unprotected_rounding = NearestOutwardRounding;
  static double down_if(double r, double err) { return (err < 0 || err != err) ? next_down(r) : r; }
  static double up_if(double r, double err) { return (err > 0 || err != err) ? next_up(r) : r; }

  void init() {}
  template <class U> double conv_down(const U& v) { return static_cast<double>(v); }
  template <class U> double conv_up(const U& v) { return static_cast<double>(v); }
  double add_down(double x, double y) {
    if (x == 0) return y;
    if (y == 0) return x;
    double s = x + y;
    return down_if(s, two_sum_error(x, y, s));
  }
  double add_up(double x, double y) {
    if (x == 0) return y;
    if (y == 0) return x;
    double s = x + y;
    return up_if(s, two_sum_error(x, y, s));
  }
  double sub_down(double x, double y) { return add_down(x, -y); }
  double sub_up(double x, double y) { return add_up(x, -y); }
  double mul_down(double x, double y) {
    if (x == 0 || y == 0) return 0.0;
    double p = x * y;
    return down_if(p, two_product_error(x, y, p));
  }
  double mul_up(double x, double y) {
    if (x == 0 || y == 0) return 0.0;
    double p = x * y;
    return up_if(p, two_product_error(x, y, p));
  }
  double div_down(double x, double y) { return next_down(x / y); }
  double div_up(double x, double y) { return next_up(x / y); }
  double median(double x, double y) { return 0.5 * (x + y); }
  double sqrt_down(double x) { return std::max(0.0, next_down(std::sqrt(x))); }
  double sqrt_up(double x) { return next_up(std::sqrt(x)); }
  double int_down(double x) { return std::floor(x); }
  double int_up(double x) { return std::ceil(x); }
  double cos_down(double x) { return std::max(-1.0, next_down(next_down(std::cos(x)))); }
  double cos_up(double x) { return std::min(1.0, next_up(next_up(std::cos(x)))); }
  double sin_down(double x) { return std::max(-1.0, next_down(next_down(std::sin(x)))); }
  double sin_up(double x) { return std::min(1.0, next_up(next_up(std::sin(x)))); }
};

using BoostInterval = boost::numeric::interval<
    double, boost::numeric::interval_lib::policies<NearestOutwardRounding, boost::numeric::interval_lib::checking_base<double>>>;

}  // namespace detail

/// A closed interval [lower, upper] of reals with sound (outward-rounded) arithmetic.
class Interval {
 public:
  Interval() : b_(0.0) {}
  Interval(double x) : b_(x) {}  // NOLINT: a point
  Interval(double lo, double hi) : b_(lo, hi) {}

  double lower() const { return b_.lower(); }
  double upper() const { return b_.upper(); }
  double mid() const { return 0.5 * (lower() + upper()); }
  double width() const { return upper() - lower(); }
  /// max |x| over the interval (magnitude).
  double mag() const { return std::max(std::fabs(lower()), std::fabs(upper())); }
  /// min |x| over the interval (mignitude).
  double mig() const { return (lower() <= 0 && upper() >= 0) ? 0.0 : std::min(std::fabs(lower()), std::fabs(upper())); }
  bool contains(double x) const { return lower() <= x && x <= upper(); }
  bool is_point() const { return lower() == upper(); }

  Interval& operator+=(const Interval& o) { b_ += o.b_; return *this; }
  Interval& operator-=(const Interval& o) { b_ -= o.b_; return *this; }
  Interval& operator*=(const Interval& o) { b_ *= o.b_; return *this; }

  friend Interval operator+(const Interval& a, const Interval& b) { return Interval(a.b_ + b.b_); }
  friend Interval operator-(const Interval& a, const Interval& b) { return Interval(a.b_ - b.b_); }
  friend Interval operator*(const Interval& a, const Interval& b) { return Interval(a.b_ * b.b_); }
  friend Interval operator/(const Interval& a, const Interval& b) { return Interval(a.b_ / b.b_); }
  friend Interval operator-(const Interval& a) { return Interval(-a.b_); }

  friend Interval sin(const Interval& x) {
    if (x.lower() == 0 && x.upper() == 0) return Interval(0.0);
    return Interval(boost::numeric::sin(x.b_));
  }
  friend Interval cos(const Interval& x) {
    if (x.lower() == 0 && x.upper() == 0) return Interval(1.0);
    return Interval(boost::numeric::cos(x.b_));
  }
  friend Interval sqrt(const Interval& x) { return Interval(boost::numeric::sqrt(x.b_)); }
  friend Interval abs(const Interval& x) { return Interval(boost::numeric::abs(x.b_)); }
  friend Interval square(const Interval& x) { return Interval(boost::numeric::square(x.b_)); }
  /// Smallest interval containing both.
  friend Interval hull(const Interval& a, const Interval& b) { return Interval(boost::numeric::hull(a.b_, b.b_)); }
  /// a ∩ b, assuming they overlap (both enclose the same quantity).
  friend Interval intersect(const Interval& a, const Interval& b) {
    return Interval(std::max(a.lower(), b.lower()), std::min(a.upper(), b.upper()));
  }
  friend std::ostream& operator<<(std::ostream& os, const Interval& x) {
    return os << "[" << x.lower() << ", " << x.upper() << "]";
  }

 private:
  explicit Interval(const detail::BoostInterval& b) : b_(b) {}
  detail::BoostInterval b_;
};

/// An enclosure of π: the double nearest π, 3.141592653589793115997963…, lies 1.2e-16 below it.
inline Interval pi_enclosure() {
  const double p = 3.141592653589793;
  return Interval(p, detail::next_up(p));
}

/// [−π⁺, π⁺] with π⁺ the double above π: one period of the joint torus, covered exactly
/// ([−M_PI, M_PI] would miss an arc of 2.4e-16 at ±π, M_PI being below π).
inline Interval torus_interval() {
  const double p = detail::next_up(pi_enclosure().lower());
  return Interval(-p, p);
}

/// A sound upper bound of x·k for a positive integer factor k (for the n, n², n³ scalings).
inline double mul_up(double x, double k) { return (Interval(x) * Interval(k)).upper(); }

}  // namespace rcgain
