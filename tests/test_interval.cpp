// The interval primitives against MPFR at 200 bits: arithmetic on points and ranges, sin and cos
// at points, across their extrema, near multiples of π/2 and on wide and large arguments.
#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <mpfr.h>

#include "rcgain/interval.hpp"

namespace rcgain {
namespace {

class Mp {
 public:
  Mp() { mpfr_init2(x_, 200); }
  explicit Mp(double d) : Mp() { mpfr_set_d(x_, d, MPFR_RNDN); }
  ~Mp() { mpfr_clear(x_); }
  Mp(const Mp&) = delete;
  mpfr_t x_;
};

/// lo ≤ exact ≤ hi, exactly (MPFR comparison, no rounding).
bool encloses(const Interval& I, const Mp& exact) {
  return mpfr_cmp_d(exact.x_, I.lower()) >= 0 && mpfr_cmp_d(exact.x_, I.upper()) <= 0;
}

TEST(Interval, ArithmeticEnclosesExactResults) {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-1, 1);
  std::uniform_int_distribution<int> e(-30, 30);
  for (int t = 0; t < 200000; ++t) {
    double a = std::ldexp(u(rng), e(rng)), b = std::ldexp(u(rng), e(rng));
    Mp A(a), B(b), r;
    mpfr_add(r.x_, A.x_, B.x_, MPFR_RNDN);
    ASSERT_TRUE(encloses(Interval(a) + Interval(b), r)) << a << " + " << b;
    mpfr_sub(r.x_, A.x_, B.x_, MPFR_RNDN);
    ASSERT_TRUE(encloses(Interval(a) - Interval(b), r));
    mpfr_mul(r.x_, A.x_, B.x_, MPFR_RNDN);
    ASSERT_TRUE(encloses(Interval(a) * Interval(b), r)) << a << " * " << b;
    mpfr_div(r.x_, A.x_, B.x_, MPFR_RNDN);
    ASSERT_TRUE(encloses(Interval(a) / Interval(b), r));
  }
}

TEST(Interval, ExactOperationsStayExact) {
  EXPECT_TRUE((Interval(0.0) * Interval(-3.7, 5.1)).is_point());
  EXPECT_EQ((Interval(0.0) * Interval(-3.7, 5.1)).upper(), 0.0);
  EXPECT_TRUE((Interval(0.5) + Interval(0.25)).is_point());
  EXPECT_TRUE((Interval(3.0) * Interval(7.0)).is_point());
  EXPECT_FALSE((Interval(0.1) * Interval(0.3)).is_point());  // inexact: one ulp wide
  EXPECT_EQ(sin(Interval(0.0)).upper(), 0.0);
  EXPECT_EQ(cos(Interval(0.0)).lower(), 1.0);
}

TEST(Interval, RangesEncloseAllPointResults) {
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> u(-10, 10), f(0, 1);
  for (int t = 0; t < 20000; ++t) {
    double a0 = u(rng), a1 = a0 + std::fabs(u(rng)), b0 = u(rng), b1 = b0 + std::fabs(u(rng));
    Interval A(a0, a1), B(b0, b1), S = A + B, D = A - B, P = A * B;
    for (int k = 0; k < 5; ++k) {
      double x = a0 + f(rng) * (a1 - a0), y = b0 + f(rng) * (b1 - b0);
      if (x > a1) x = a1;
      if (y > b1) y = b1;
      Mp X(x), Y(y), r;
      mpfr_add(r.x_, X.x_, Y.x_, MPFR_RNDN);
      ASSERT_TRUE(encloses(S, r));
      mpfr_sub(r.x_, X.x_, Y.x_, MPFR_RNDN);
      ASSERT_TRUE(encloses(D, r));
      mpfr_mul(r.x_, X.x_, Y.x_, MPFR_RNDN);
      ASSERT_TRUE(encloses(P, r));
    }
    // the product's ends are attained at corners: the enclosure is tight to rounding
    double lo = std::min({a0 * b0, a0 * b1, a1 * b0, a1 * b1}), hi = std::max({a0 * b0, a0 * b1, a1 * b0, a1 * b1});
    EXPECT_LE(P.width(), (hi - lo) + 4e-15 * std::max(1.0, std::fabs(hi) + std::fabs(lo)));
  }
}

void check_trig_point(double x) {
  Mp X(x), s, c;
  mpfr_sin(s.x_, X.x_, MPFR_RNDN);
  mpfr_cos(c.x_, X.x_, MPFR_RNDN);
  Interval S = sin(Interval(x)), C = cos(Interval(x));
  ASSERT_TRUE(encloses(S, s)) << "sin " << x << " " << S;
  ASSERT_TRUE(encloses(C, c)) << "cos " << x << " " << C;
  // tight: a few ulps, plus the reduction against an enclosure of 2π for large |x|
  ASSERT_LE(S.width(), 1e-15 * (4 + std::fabs(x))) << x;
  ASSERT_LE(C.width(), 1e-15 * (4 + std::fabs(x))) << x;
}

TEST(Interval, SinCosAtPoints) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-10, 10);
  for (int t = 0; t < 100000; ++t) check_trig_point(u(rng));
  // near multiples of π/2, where one of them is ~0 and the other ~±1
  for (int k = -40; k <= 40; ++k)
    for (double d : {0.0, 1e-16, -1e-16, 1e-12, -1e-12, 1e-8, -1e-8}) check_trig_point(k * M_PI / 2 + d);
  // large arguments
  std::uniform_real_distribution<double> big(1e3, 1e6);
  for (int t = 0; t < 20000; ++t) check_trig_point(big(rng));
}

/// Exact range of sin (or cos) on [a, b]: the values at the ends and at every critical point
/// (π/2 + kπ for sin, kπ for cos) inside, computed in MPFR.
void exact_range(double a, double b, bool is_sin, Mp& lo, Mp& hi) {
  Mp A(a), B(b), v, pi, t, k;
  auto f = [&](Mp& out, const mpfr_t x) { is_sin ? mpfr_sin(out.x_, x, MPFR_RNDN) : mpfr_cos(out.x_, x, MPFR_RNDN); };
  f(lo, A.x_);
  f(hi, A.x_);
  f(v, B.x_);
  mpfr_min(lo.x_, lo.x_, v.x_, MPFR_RNDN);
  mpfr_max(hi.x_, hi.x_, v.x_, MPFR_RNDN);
  mpfr_const_pi(pi.x_, MPFR_RNDN);
  // critical points c_k = offset + kπ, offset = π/2 (sin) or 0 (cos); k from ceil((a−offset)/π)
  Mp off;
  mpfr_div_ui(off.x_, pi.x_, is_sin ? 2 : 1, MPFR_RNDN);
  if (!is_sin) mpfr_set_ui(off.x_, 0, MPFR_RNDN);
  mpfr_sub(t.x_, A.x_, off.x_, MPFR_RNDN);
  mpfr_div(t.x_, t.x_, pi.x_, MPFR_RNDN);
  mpfr_ceil(k.x_, t.x_);
  for (int guard = 0; guard < 10; ++guard) {
    Mp c;
    mpfr_mul(c.x_, k.x_, pi.x_, MPFR_RNDN);
    mpfr_add(c.x_, c.x_, off.x_, MPFR_RNDN);
    if (mpfr_cmp(c.x_, B.x_) > 0) break;
    f(v, c.x_);
    mpfr_min(lo.x_, lo.x_, v.x_, MPFR_RNDN);
    mpfr_max(hi.x_, hi.x_, v.x_, MPFR_RNDN);
    mpfr_add_ui(k.x_, k.x_, 1, MPFR_RNDN);
  }
}

TEST(Interval, SinCosOnRangesAcrossExtrema) {
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(-20, 20), lw(-12, 0.5);
  int crossing = 0;
  for (int t = 0; t < 50000; ++t) {
    double a = u(rng), w = std::pow(10.0, lw(rng));
    if (t % 4 == 0) a = std::round(a / (M_PI / 2)) * (M_PI / 2) - 0.5 * w;  // centred on an extremum or zero
    double b = a + w;
    for (bool is_sin : {true, false}) {
      Interval R = is_sin ? sin(Interval(a, b)) : cos(Interval(a, b));
      Mp lo, hi;
      exact_range(a, b, is_sin, lo, hi);
      ASSERT_TRUE(mpfr_cmp_d(lo.x_, R.lower()) >= 0 && mpfr_cmp_d(hi.x_, R.upper()) <= 0)
          << (is_sin ? "sin" : "cos") << " [" << a << ", " << b << "] -> " << R;
      // tight: no wider than the exact range plus a few ulps (and the reduction error)
      double exact_w = mpfr_get_d(hi.x_, MPFR_RNDU) - mpfr_get_d(lo.x_, MPFR_RNDD);
      EXPECT_LE(R.width(), exact_w + 1e-15 * (4 + std::fabs(a)));
      if (R.upper() == 1.0 || R.lower() == -1.0) ++crossing;
    }
  }
  EXPECT_GT(crossing, 1000);  // the sample did cross extrema
}

TEST(Interval, WideArgumentsGiveTheFullRange) {
  for (double a : {-100.0, 0.0, 3.0, 1e5}) {
    Interval s = sin(Interval(a, a + 7.0)), c = cos(Interval(a, a + 7.0));
    EXPECT_EQ(s.lower(), -1.0);
    EXPECT_EQ(s.upper(), 1.0);
    EXPECT_EQ(c.lower(), -1.0);
    EXPECT_EQ(c.upper(), 1.0);
  }
  Interval torus = cos(Interval(-M_PI, M_PI));
  EXPECT_EQ(torus.lower(), -1.0);
  EXPECT_EQ(torus.upper(), 1.0);
}

}  // namespace
}  // namespace rcgain
