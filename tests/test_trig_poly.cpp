// Trigonometric polynomials: M(q) interpolated on the grid against the CRBA at points off it,
// derivatives against central differences, the Taylor-form box bound against dense sampling
// (and its r² convergence), the rational Bernstein enclosure against dense sampling, a closed
// form and its r² convergence, and the torus maximum against closed forms.
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <thread>

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include "rcgain/dynamics.hpp"
#include "rcgain/model.hpp"
#include "rcgain/trig_bernstein.hpp"
#include "rcgain/trig_max.hpp"
#include "rcgain/trig_poly.hpp"
#include "test_util.hpp"

namespace rcgain {
namespace {

std::vector<TrigPoly> mass_matrix_polys(const Robot& robot) {
  const int n = robot.dof();
  ModelTpl<Interval> model = build_model<Interval>(robot, Interval(robot.payload.present ? robot.payload.mass_min : 0.0));
  DataTpl<Interval> data(n);
  std::vector<int> vars;
  for (int j = 1; j < n; ++j) vars.push_back(j);
  std::vector<Interval> q(n, Interval(0.0));
  return interpolate_trig(vars, 2, n * n, [&](const std::vector<Interval>& th, std::vector<Interval>& v) {
    for (std::size_t l = 0; l < vars.size(); ++l) q[vars[l]] = th[l];
    v = mass_matrix(model, data, q.data());
  });
}

class TrigMassMatrix : public ::testing::TestWithParam<std::string> {};

TEST_P(TrigMassMatrix, InterpolantEqualsTheCrbaOffTheGrid) {
  Robot robot = load_robot(test::data_path(GetParam()));
  const int n = robot.dof();
  std::vector<TrigPoly> M = mass_matrix_polys(robot);
  Model model = build_model<double>(robot, robot.payload.present ? robot.payload.mass_min : 0.0);
  Data data(n);
  std::mt19937 rng(5);
  double worst = 0, width = 0;
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<double> q = test::random_vector(rng, n, -M_PI, M_PI);
    const std::vector<double>& direct = mass_matrix(model, data, q.data());
    std::vector<Interval> qi(q.begin(), q.end());
    for (int e = 0; e < n * n; ++e) {
      const Interval v = M[e](qi);
      worst = std::max(worst, std::fabs(v.mid() - direct[e]) / (1 + std::fabs(direct[e])));
      width = std::max(width, v.width());
    }
  }
  EXPECT_LT(worst, 1e-12);  // degree ≤ 2 per joint: the 5-point grid reproduces M everywhere
  EXPECT_LT(width, 1e-10);  // and the interval coefficients are tight
}

INSTANTIATE_TEST_SUITE_P(Robots, TrigMassMatrix,
                         ::testing::Values("robots/paper-3dof.json", "robots/puma560.json", "robots/ur5.urdf"),
                         [](const auto& pinfo) { return std::string(pinfo.index == 0 ? "paper" : pinfo.index == 1 ? "puma560" : "ur5"); });

TEST(TrigPoly, DerivativeMatchesCentralDifferences) {
  Robot robot = load_robot(test::data_path("robots/puma560.json"));
  std::vector<TrigPoly> M = mass_matrix_polys(robot);
  std::mt19937 rng(6);
  const double h = 1e-5;
  for (int trial = 0; trial < 5; ++trial) {
    std::vector<double> q = test::random_vector(rng, 6, -M_PI, M_PI);
    for (int e : {0, 7, 14, 21, 35})
      for (int j = 1; j < 6; ++j) {
        TrigPoly dp = derivative(M[e], j);
        std::vector<Interval> qi(q.begin(), q.end()), qp = qi, qm = qi;
        qp[j] = Interval(q[j] + h);
        qm[j] = Interval(q[j] - h);
        const double fd = (M[e](qp).mid() - M[e](qm).mid()) / (2 * h);
        EXPECT_NEAR(dp(qi).mid(), fd, 1e-7 * (1 + std::fabs(fd))) << "entry " << e << " joint " << j;
      }
  }
}

TEST(TaylorForm, BoxBoundCoversDenseSamplesAndTightensLikeRSquared) {
  Robot robot = load_robot(test::data_path("robots/puma560.json"));
  std::vector<TrigPoly> M = mass_matrix_polys(robot);
  const TrigPoly f = compact(derivative(M[0 * 6 + 1], 2));  // ∂M_01/∂q_2
  const int d = static_cast<int>(f.vars.size());
  ASSERT_GE(d, 3);
  TaylorForm form(f);
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> u(-1, 1);
  auto value = [&](const std::vector<double>& x) {
    std::vector<Interval> q(6, Interval(0.0));
    for (int l = 0; l < d; ++l) q[f.vars[l]] = Interval(x[l]);
    return f(q).mid();
  };
  for (int trial = 0; trial < 12; ++trial) {
    std::vector<double> c(d), r(d);
    const double size = std::pow(10.0, -2.5 * std::fabs(u(rng)));
    for (int l = 0; l < d; ++l) {
      c[l] = M_PI * u(rng);
      r[l] = size * (0.2 + std::fabs(u(rng)));
    }
    TaylorExpansion t;
    form.expand(c.data(), r.data(), t);
    const double hi = taylor_upper(t, r.data(), 1.0), lo = -taylor_upper(t, r.data(), -1.0);
    double smax = -1e300, smin = 1e300;
    for (int s = 0; s < 500; ++s) {
      std::vector<double> x(d);
      for (int l = 0; l < d; ++l) x[l] = c[l] + r[l] * (s < (1 << d) ? ((s >> l) & 1 ? 1 : -1) : u(rng));  // corners first
      const double v = value(x);
      smax = std::max(smax, v);
      smin = std::min(smin, v);
    }
    EXPECT_GE(hi, smax) << "trial " << trial;
    EXPECT_LE(lo, smin) << "trial " << trial;
  }
  // overestimation of the range at a point, as the box shrinks: the second-order form's excess
  // over the true range falls faster than r (r² near a generic point)
  std::vector<double> c(d, 0.4), r(d);
  double prev = 0;
  for (int k = 0; k < 4; ++k) {
    std::fill(r.begin(), r.end(), 0.1 * std::pow(0.5, k));
    TaylorExpansion t;
    form.expand(c.data(), r.data(), t);
    const double width = taylor_upper(t, r.data(), 1.0) + taylor_upper(t, r.data(), -1.0);
    double lin = 0;
    for (int l = 0; l < d; ++l) lin += 2 * std::fabs(t.g[l]) * r[l];
    const double excess = width - lin;  // beyond the first-order range
    if (k > 0) {
      EXPECT_GT(prev / excess, 3.0) << "k = " << k;
    }
    prev = excess;
  }
}

TEST(BernsteinForm, ClosedFormOfCosineOnAnArc) {
  // cos θ on [−½, ½]: t = tan(x/2), (1 + t²)² cos x = 1 − t⁴ and (1 + t²)² = 1 + 2t² + t⁴ have the
  // degree-4 Bernstein coefficients (1 − τ⁴)(1, 1, 1, 1, 1) − 2τ⁴(0, −1, 0, −1, 0)... so the ratios
  // are cos(½) at the ends (exact at the corners) and (1 − τ⁴)/(1 − ⅔τ² + τ⁴) in the middle
  TrigPoly f;
  f.vars = {0};
  f.K = 2;
  f.c = {Interval(0.0), Interval(1.0), Interval(0.0), Interval(0.0), Interval(0.0)};
  BernsteinForm form(f);
  const double c = 0, r = 0.5, tau = std::tan(0.25);
  double lo = 0, hi = 0;
  ASSERT_TRUE(form.enclose(&c, &r, lo, hi));
  EXPECT_NEAR(lo, std::cos(0.5), 1e-13);
  EXPECT_LE(lo, std::cos(0.5));
  const double t2 = tau * tau, t4 = t2 * t2;
  EXPECT_NEAR(hi, (1 - t4) / (1 - 2 * t2 / 3 + t4), 1e-13);
  EXPECT_GE(hi, 1.0);
  // shifted centre: the rotation by kc, cos θ on [1.2 − ½, 1.2 + ½] contains cos(0.7) and cos(1.7)
  const double c2 = 1.2;
  ASSERT_TRUE(form.enclose(&c2, &r, lo, hi));
  EXPECT_NEAR(lo, std::cos(1.7), 1e-13);
  EXPECT_NEAR(hi, std::cos(0.7), 5e-2);
  EXPECT_GE(hi, std::cos(0.7));
  // wider than kMaxHalfWidth: no enclosure
  const double wide = BernsteinForm::kMaxHalfWidth * 1.01;
  EXPECT_FALSE(form.enclose(&c, &wide, lo, hi));
}

TEST(BernsteinForm, EnclosureCoversDenseSamplesAndTightensLikeRSquared) {
  Robot robot = load_robot(test::data_path("robots/puma560.json"));
  std::vector<TrigPoly> M = mass_matrix_polys(robot);
  // ∂M_01/∂q_2 (degree 2 per joint) and a random degree-1 polynomial in 3 joints (as g's entries)
  TrigPoly g;
  g.vars = {1, 2, 4};
  g.K = 1;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int m = 0; m < 27; ++m) g.c.push_back(Interval(u(rng)));
  for (const TrigPoly& f : {compact(derivative(M[0 * 6 + 1], 2)), g}) {
    const int d = static_cast<int>(f.vars.size());
    BernsteinForm form(f);
    auto value = [&](const std::vector<double>& x) {
      std::vector<Interval> q(6, Interval(0.0));
      for (int l = 0; l < d; ++l) q[f.vars[l]] = Interval(x[l]);
      return f(q).mid();
    };
    for (int trial = 0; trial < 20; ++trial) {
      std::vector<double> c(d), r(d);
      const double size = BernsteinForm::kMaxHalfWidth * std::pow(10.0, -2.0 * std::fabs(u(rng)));
      for (int l = 0; l < d; ++l) {
        c[l] = M_PI * u(rng);
        r[l] = size * (0.3 + 0.7 * std::fabs(u(rng)));
      }
      double lo = 0, hi = 0;
      ASSERT_TRUE(form.enclose(c.data(), r.data(), lo, hi));
      double smax = -1e300, smin = 1e300;
      for (int s = 0; s < 600; ++s) {
        std::vector<double> x(d);
        for (int l = 0; l < d; ++l) x[l] = c[l] + r[l] * (s < (1 << d) ? ((s >> l) & 1 ? 1 : -1) : u(rng));
        const double v = value(x);
        smax = std::max(smax, v);
        smin = std::min(smin, v);
      }
      EXPECT_GE(hi, smax) << "trial " << trial << " d " << d;
      EXPECT_LE(lo, smin) << "trial " << trial << " d " << d;
    }
    // a small box at a generic point, where f is monotone in every variable: the range is
    // attained at corners, and so are the extreme Bernstein ratios (exact there) — the enclosure
    // is the range to within its rounding term and the coefficients' radius Σρ_m on each side
    double radius = 0;
    for (const Interval& cm : f.c) radius += 0.5 * (cm.upper() - cm.lower());
    std::vector<double> c(d, 0.4), r(d);
    for (int k = 0; k < 3; ++k) {
      std::fill(r.begin(), r.end(), 0.02 * std::pow(0.5, k));
      double lo = 0, hi = 0;
      ASSERT_TRUE(form.enclose(c.data(), r.data(), lo, hi));
      double smax = -1e300, smin = 1e300;
      for (int s = 0; s < (1 << d); ++s) {
        std::vector<double> x(d);
        for (int l = 0; l < d; ++l) x[l] = c[l] + r[l] * (((s >> l) & 1) ? 1 : -1);
        smax = std::max(smax, value(x));
        smin = std::min(smin, value(x));
      }
      EXPECT_GE(hi, smax);
      EXPECT_LE(lo, smin);
      EXPECT_LT((hi - lo) - (smax - smin), 2 * radius + 1e-11) << "k = " << k << " d " << d;
    }
  }
  // around an interior maximum the excess falls like r²: f = cos θ1 cos θ2 + ½ sin θ1 sin θ2
  // (max 1 at 0); the middle ratio is 1 + O(r²)
  TrigPoly f;
  f.vars = {0, 1};
  f.K = 2;
  f.c.assign(25, Interval(0.0));
  f.c[1 + 5 * 1] = Interval(1.0);
  f.c[2 + 5 * 2] = Interval(0.5);
  BernsteinForm form(f);
  double prev = 0;
  for (int k = 0; k < 4; ++k) {
    const double c2[2] = {0, 0}, r2[2] = {0.4 * std::pow(0.5, k), 0.4 * std::pow(0.5, k)};
    double lo = 0, hi = 0;
    ASSERT_TRUE(form.enclose(c2, r2, lo, hi));
    EXPECT_GE(hi, 1.0);
    if (k > 0) {
      EXPECT_GT(prev / (hi - 1), 3.5) << "k = " << k;
    }
    prev = hi - 1;
  }
}

// The pieces of a box cut along one variable, enclosed from the contraction over the other
// variables done once (contract_except, enclose_piece), against the whole contraction of each piece
// (enclose): the same enclosure to rounding and the same split weights, over every variable of
// sparse random polynomials of 1 to 6 variables and degrees 1 and 2, and dense samples inside.
TEST(BernsteinForm, PiecesFromTheSharedContractionEncloseAsTheWholeContraction) {
  std::mt19937 rng(23);
  std::uniform_real_distribution<double> u(-1, 1), w(0, 1);
  int pieces = 0;
  for (int K = 1; K <= 2; ++K)
    for (int d = 1; d <= 6; ++d) {
      const int P = 2 * K + 1;
      TrigPoly f;
      for (int l = 0; l < d; ++l) f.vars.push_back(l);
      f.K = K;
      long size = 1;
      for (int l = 0; l < d; ++l) size *= P;
      for (long m = 0; m < size; ++m) f.c.push_back(Interval(w(rng) < 0.6 ? 0.0 : u(rng)));  // 60 % zeros, as kc2's
      const BernsteinForm form(f);
      for (int trial = 0; trial < 4; ++trial) {
        std::vector<double> c(d), r(d);
        for (int v = 0; v < d; ++v) {
          c[v] = M_PI * u(rng);
          r[v] = BernsteinForm::kMaxHalfWidth * (0.02 + 0.98 * w(rng));
        }
        for (int l = 0; l < d; ++l) {
          BernsteinForm::Partial partial;
          ASSERT_TRUE(form.contract_except(c.data(), r.data(), l, partial));
          for (int part = 0; part < 2; ++part) {
            std::vector<double> pc = c, pr = r;
            pr[l] = 0.5 * r[l];
            pc[l] = c[l] + (part == 0 ? -pr[l] : pr[l]);
            double lo = 0, hi = 0, lo1 = 0, hi1 = 0;
            std::vector<double> sw(d), sw1(d);
            ASSERT_TRUE(form.enclose(pc.data(), pr.data(), lo, hi, sw.data()));
            ASSERT_TRUE(form.enclose_piece(partial, pc.data(), pr.data(), lo1, hi1, sw1.data()));
            const double scale = 1e-13 * std::max(1.0, std::fabs(hi) + std::fabs(lo));
            EXPECT_NEAR(lo1, lo, scale) << "K " << K << " d " << d << " l " << l;
            EXPECT_NEAR(hi1, hi, scale) << "K " << K << " d " << d << " l " << l;
            for (int v = 0; v < d; ++v) EXPECT_NEAR(sw1[v], sw[v], scale) << "K " << K << " d " << d << " v " << v;
            for (int s = 0; s < 100; ++s) {
              double q[6];
              for (int v = 0; v < d; ++v) q[v] = pc[v] + pr[v] * (s < 2 ? (s ? 1 : -1) : u(rng));
              const double x = form.value(q);
              if (s == 2) {  // value() against TrigPoly's own evaluation, once a piece
                std::vector<Interval> qi(q, q + d);
                EXPECT_NEAR(x, f(qi).mid(), 1e-12 * (1 + std::fabs(x)));
              }
              EXPECT_LE(lo1, x);
              EXPECT_GE(hi1, x);
            }
            ++pieces;
          }
        }
      }
    }
  EXPECT_EQ(pieces, 2 * 4 * 2 * (1 + 2 + 3 + 4 + 5 + 6));
  // a variable other than the cut one too wide for the form: no partial contraction
  TrigPoly g;
  g.vars = {0, 1};
  g.K = 2;
  g.c.assign(25, Interval(1.0));
  const BernsteinForm form(g);
  BernsteinForm::Partial partial;
  const double c[2] = {0, 0}, r[2] = {0.5, 2.0};
  EXPECT_FALSE(form.contract_except(c, r, 0, partial));
  EXPECT_TRUE(form.contract_except(c, r, 1, partial));  // the cut variable may be wide: its pieces are narrower
  // a piece that differs from the box in a variable not cut is refused, not enclosed
  double lo = 0, hi = 0;
  const double piece_c[2] = {0, 0.5}, piece_r[2] = {0.5, 0.5}, other_c[2] = {0.1, 0.5};
  EXPECT_TRUE(form.enclose_piece(partial, piece_c, piece_r, lo, hi));
  EXPECT_THROW(form.enclose_piece(partial, other_c, piece_r, lo, hi), std::logic_error);
}

// The enclosure of a box does not depend on the boxes enclosed before it on the same thread (the
// per-thread cache of variable tables): a box whose first variable's table sits in the slot the
// next miss overwrites, enclosed after the sequence that puts it there, against the same box on a
// fresh thread. The cache had handed out pointers into its slots, and this box was enclosed with
// its second variable's table in place of its first: upper 11.61 where f reaches
// 23.56 on the box.
TEST(BernsteinForm, EnclosureDoesNotDependOnTheBoxesBefore) {
  std::mt19937 rng(31);
  std::uniform_real_distribution<double> u(-1, 1);
  TrigPoly f;
  f.vars = {0, 1, 2, 3, 4, 5};
  f.K = 2;
  for (int m = 0; m < 15625; ++m) f.c.push_back(Interval(u(rng) * (m % 3 == 0)));
  const BernsteinForm form(f);
  std::vector<double> c{0.3, 0.5, 0.7, 0.9, 1.1, 1.3}, r(6, 0.4);  // six different tables
  std::vector<double> c1 = c, r1 = r;
  c1[1] = -0.9;  // the box after: the first variable's table hit, the second a miss
  r1[1] = 0.25;
  auto enclose = [&](const std::vector<double>& cc, const std::vector<double>& rr) {
    double lo = 0, hi = 0;
    EXPECT_TRUE(form.enclose(cc.data(), rr.data(), lo, hi));
    return std::make_pair(lo, hi);
  };
  std::pair<double, double> fresh, after;
  std::thread([&] { fresh = enclose(c1, r1); }).join();
  std::thread([&] {
    enclose(c, r);  // its six tables in slots 0–5
    for (int k = 0; k < 10; ++k) {  // ten misses in variable 5: slots 6–15, the next miss overwrites slot 0
      std::vector<double> ck = c;
      ck[5] = 1.3 + 0.01 * (k + 1);
      enclose(ck, r);
    }
    after = enclose(c1, r1);
  }).join();
  EXPECT_EQ(after.first, fresh.first);
  EXPECT_EQ(after.second, fresh.second);
  double smax = -1e300, smin = 1e300;
  for (int s = 0; s < 20000; ++s) {
    double q[6];
    for (int v = 0; v < 6; ++v) q[v] = c1[v] + r1[v] * u(rng);
    const double x = form.value(q);
    smax = std::max(smax, x);
    smin = std::min(smin, x);
  }
  EXPECT_GT(smax, 22.5);  // above the 11.61 of the old cache
  EXPECT_GE(after.second, smax);
  EXPECT_LE(after.first, smin);
}

// range() (vectorised) against std::minmax_element at every length and position of the extremes,
// and ±∞ when any entry is NaN or infinite; neighbour_steps against a direct loop over the tensor.
TEST(BernsteinForm, RangeAndNeighbourStepsAgainstDirectLoops) {
  std::mt19937 rng(29);
  std::uniform_real_distribution<double> u(-1, 1);
  for (long n = 1; n <= 41; ++n)
    for (int trial = 0; trial < 5; ++trial) {
      std::vector<double> x(n);
      for (double& v : x) v = u(rng);
      double lo = 0, hi = 0;
      BernsteinForm::range(x.data(), n, lo, hi);
      EXPECT_EQ(lo, *std::min_element(x.begin(), x.end())) << n;
      EXPECT_EQ(hi, *std::max_element(x.begin(), x.end())) << n;
      for (double bad : {std::nan(""), std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()}) {
        std::vector<double> y = x;
        y[static_cast<std::size_t>(trial * 7) % n] = bad;
        BernsteinForm::range(y.data(), n, lo, hi);
        EXPECT_EQ(lo, -std::numeric_limits<double>::infinity()) << n;
        EXPECT_EQ(hi, std::numeric_limits<double>::infinity()) << n;
      }
    }
  for (int P : {3, 5})
    for (int d = 1; d <= 5; ++d) {
      long size = 1;
      for (int l = 0; l < d; ++l) size *= P;
      std::vector<double> x(size);
      for (double& v : x) v = u(rng);
      std::vector<double> w(d);
      BernsteinForm::neighbour_steps(x.data(), d, P, w.data());
      long stride = 1;
      for (int l = 0; l < d; ++l, stride *= P) {
        double expect = 0;
        for (long i = 0; i < size; ++i)
          if ((i / stride) % P < P - 1) expect = std::max(expect, std::fabs(x[i + stride] - x[i]));
        EXPECT_EQ(w[l], expect) << "P " << P << " d " << d << " l " << l;
      }
    }
}

// Coefficients whose intervals hold 0 (the interpolation's noise around the coefficients a mass
// matrix entry does not have) are taken as 0 with their whole width moved into the radius: the
// enclosure still holds every polynomial with coefficients in the intervals, at their ends too.
TEST(BernsteinForm, CoefficientsAroundZeroStayInsideTheEnclosure) {
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> u(-1, 1), w(0, 1);
  TrigPoly f;
  f.vars = {0, 1, 2};
  f.K = 2;
  std::vector<double> lo_c, hi_c;
  for (int m = 0; m < 125; ++m) {
    double a, b;
    if (m % 4 == 0) {  // significant: an interval not holding 0
      a = 0.5 + w(rng);
      b = a + 1e-3 * w(rng);
      if (u(rng) < 0) {
        const double t = -b;
        b = -a;
        a = t;
      }
    } else {  // noise around 0, up to 2e-2 wide and lopsided
      a = -1e-2 * w(rng);
      b = 1e-2 * w(rng);
    }
    lo_c.push_back(a);
    hi_c.push_back(b);
    f.c.push_back(Interval(a, b));
  }
  BernsteinForm form(f);
  for (int trial = 0; trial < 30; ++trial) {
    double c[3], r[3];
    for (int l = 0; l < 3; ++l) {
      c[l] = M_PI * u(rng);
      r[l] = BernsteinForm::kMaxHalfWidth * (0.05 + 0.95 * w(rng));
    }
    double lo = 0, hi = 0;
    ASSERT_TRUE(form.enclose(c, r, lo, hi));
    for (int s = 0; s < 200; ++s) {
      // a polynomial with coefficients in the intervals (at their ends for s even)
      TrigPoly g = f;
      for (int m = 0; m < 125; ++m) {
        const double t = s % 2 == 0 ? (u(rng) < 0 ? 0.0 : 1.0) : w(rng);
        g.c[m] = Interval(lo_c[m] + t * (hi_c[m] - lo_c[m]));
      }
      std::vector<Interval> q(3);
      for (int l = 0; l < 3; ++l) q[l] = Interval(c[l] + r[l] * (s < 8 ? ((s >> l) & 1 ? 1 : -1) : u(rng)));
      const Interval v = g(q);
      EXPECT_LE(lo, v.lower()) << trial << " " << s;
      EXPECT_GE(hi, v.upper()) << trial << " " << s;
    }
  }
  // all-noise: the enclosure is ±(Σ|c_m| bound) around 0, holding 0 and no wider than that sum
  TrigPoly z = f;
  double total = 0;
  for (int m = 0; m < 125; ++m) {
    z.c[m] = Interval(-1e-3, 2e-3);
    total += 2e-3;
  }
  BernsteinForm fz(z);
  const double c0[3] = {0.3, -1.0, 2.0}, r0[3] = {0.5, 0.5, 0.5};
  double lo = 0, hi = 0;
  ASSERT_TRUE(fz.enclose(c0, r0, lo, hi));
  EXPECT_LT(lo, 0);
  EXPECT_GT(hi, 0);
  EXPECT_LE(hi - lo, 4 * total);
}

TEST(TrigMax, ClosedFormMaxima) {
  // f1 = 3 cos θ1 + 4 sin θ1: max |f| = 5;  f2 = cos θ1 + ½ cos(θ1 + θ2) (in the tensor basis:
  // cos θ1 + ½(cos θ1 cos θ2 − sin θ1 sin θ2)): max |f| = 1.5 at θ = 0
  TrigPoly f1;
  f1.vars = {1};
  f1.K = 1;
  f1.c = {Interval(0.0), Interval(3.0), Interval(4.0)};
  TrigPoly f2;
  f2.vars = {1, 2};
  f2.K = 1;
  f2.c.assign(9, Interval(0.0));
  f2.c[1] = Interval(1.0);          // cos θ1 · 1
  f2.c[1 + 3 * 1] = Interval(0.5);  // cos θ1 cos θ2
  f2.c[2 + 3 * 2] = Interval(-0.5);  // sin θ1 sin θ2
  TrigMaxOptions o;
  o.tolerance = 1e-9;
  TrigMaxSummary a = max_abs_over_torus({f1}, 3, o), b = max_abs_over_torus({f2}, 3, o);
  EXPECT_TRUE(a.complete && b.complete);
  EXPECT_GE(a.upper, 5.0);
  EXPECT_LE(a.upper, 5.0 * (1 + 2e-9));
  EXPECT_NEAR(std::atan2(4.0, 3.0), a.at[1], 1e-4);
  EXPECT_GE(b.upper, 1.5);
  EXPECT_LE(b.upper, 1.5 * (1 + 2e-9));
  TrigMaxSummary both = max_abs_over_torus({f2, f1}, 3, o);
  EXPECT_EQ(both.function, 1);
  EXPECT_GE(both.upper, 5.0);
}

// The torus-wide bound: Σ over frequency groups of their Frobenius norms, against closed forms
// (3 cos θ + 4 sin θ: 5, tight; cos θ1 cos θ2 + sin θ1 sin θ2 = cos(θ1 − θ2): √2 against the
// true 1 and the coefficient sum 2) and dense sampling of a random polynomial.
TEST(TaylorForm, TorusWideBoundSumsTheFrequencyGroupsFrobeniusNorms) {
  TrigPoly f;
  f.vars = {1};
  f.K = 1;
  f.c = {Interval(0.0), Interval(3.0), Interval(4.0)};
  EXPECT_NEAR(TaylorForm(f).global_bound(), 5.0, 1e-14);
  EXPECT_GE(TaylorForm(f).global_bound(), 5.0);
  TrigPoly g;
  g.vars = {1, 2};
  g.K = 1;
  g.c.assign(9, Interval(0.0));
  g.c[1 + 3 * 1] = Interval(1.0);  // cos θ1 cos θ2
  g.c[2 + 3 * 2] = Interval(1.0);  // sin θ1 sin θ2
  EXPECT_NEAR(TaylorForm(g).global_bound(), std::sqrt(2.0), 1e-14);
  EXPECT_GE(TaylorForm(g).global_bound(), std::sqrt(2.0));
  // a random degree-2 polynomial in three variables with interval coefficients: the bound holds
  // at 20 000 random points for every choice within the coefficients (their ends)
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  TrigPoly h;
  h.vars = {1, 2, 3};
  h.K = 2;
  for (int i = 0; i < 125; ++i) {
    const double c = u(rng);
    h.c.push_back(Interval(c, c + 1e-3 * std::fabs(u(rng))));
  }
  const double bound = TaylorForm(h).global_bound();
  double sum = 0, sampled = 0;
  for (const Interval& c : h.c) sum += c.mag();
  EXPECT_LT(bound, sum);
  for (int trial = 0; trial < 20000; ++trial) {
    std::vector<Interval> q{Interval(0.0), Interval(u(rng) * M_PI), Interval(u(rng) * M_PI), Interval(u(rng) * M_PI)};
    sampled = std::max(sampled, h(q).mag());
  }
  EXPECT_GE(bound, sampled);
}

// Members equal up to sign and rounding merge into their coefficient hull; others stay apart; the
// merged family's certified maximum is the original's (against the members' closed forms).
TEST(TrigMax, MembersEqualUpToSignAndRoundingMergeIntoTheirHull) {
  // f = 3 cos θ1 + 4 sin θ1 (max 5); g = −f rounded differently; h = f + 1e-9 (not within 1e-12);
  // k = 2 cos θ1 (max 2) on the same variable
  auto poly = [](double a0, double a1, double a2) {
    TrigPoly p;
    p.vars = {1};
    p.K = 1;
    p.c = {Interval(a0), Interval(a1), Interval(a2)};
    return p;
  };
  const TrigPoly f = poly(0, 3, 4);
  TrigPoly g = poly(0, -3, -4);
  g.c[1] = Interval(-3 - 4e-16, -3 + 4e-16);
  g.c[2] = Interval(std::nextafter(-4.0, 0.0));
  const TrigPoly h = poly(1e-9, 3, 4), k = poly(0, 2, 0);
  std::vector<int> origin;
  const std::vector<TrigPoly> m = merge_equal_up_to_sign({k, f, g, h, f}, 1e-12, &origin);
  ASSERT_EQ(m.size(), 3u);  // k; f with g and the second f; h
  EXPECT_EQ(origin, (std::vector<int>{0, 1, 3}));
  // f's hull holds f's and −g's coefficients
  EXPECT_LE(m[1].c[1].lower(), 3 - 4e-16);
  EXPECT_GE(m[1].c[1].upper(), 3 + 4e-16);
  EXPECT_LE(m[1].c[2].lower(), 4.0);
  EXPECT_GE(m[1].c[2].upper(), -std::nextafter(-4.0, 0.0));
  EXPECT_EQ(m[1].c[0].lower(), 0.0);
  EXPECT_EQ(m[1].c[0].upper(), 0.0);
  // nothing merges at a negative tolerance; a different variable set never merges
  EXPECT_EQ(merge_equal_up_to_sign({f, f}, -1.0).size(), 2u);
  TrigPoly f2 = f;
  f2.vars = {2};
  EXPECT_EQ(merge_equal_up_to_sign({f, f2}, 1e-12).size(), 2u);
  // the search over the family with its duplicates: max 5 (+1e-9 for h), attained by h (index 3)
  TrigMaxOptions o;
  o.tolerance = 1e-9;
  const TrigMaxSummary s = max_abs_over_torus({k, f, g, h, f}, 3, o);
  EXPECT_TRUE(s.complete);
  EXPECT_GE(s.upper, 5.0 + 1e-9 * 0.99);
  EXPECT_LE(s.upper, (5.0 + 1e-9) * (1 + 2e-9));
  EXPECT_EQ(s.function, 3);
}

// Half turns of a joint that leave the spectrum of M unchanged (to the slack they report), against
// the eigenvalues at random configurations and their half-turned images; joints that are not
// such symmetries are not reported, and indeed move the spectrum.
TEST(HalfTurnSymmetry, ReportedJointsLeaveTheSpectrumWithinTheirSlack) {
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> U(-M_PI, M_PI);
  for (const auto& [file, expected] : {std::pair<std::string, std::vector<int>>{"robots/panda.json", {1}},
                                       {"robots/iiwa14.urdf", {1, 6}}, {"robots/puma560.json", {1, 5}},
                                       {"robots/paper-3dof.json", {1}}}) {
    const Robot robot = load_robot(test::data_path(file));
    const int n = robot.dof();
    const std::vector<TrigPoly> M = mass_matrix_polys(robot);
    const std::vector<HalfTurn> h = half_turn_symmetries(M, n, 1e-3);
    std::vector<int> joints;
    for (const HalfTurn& t : h) joints.push_back(t.joint);
    EXPECT_EQ(joints, expected) << file;
    const Model model = build_model<double>(robot, 0.0);
    Data data(n);
    auto spectrum = [&](const std::vector<double>& q) {
      const std::vector<double>& m = mass_matrix(model, data, q.data());
      Eigen::MatrixXd A(n, n);
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) A(i, j) = m[i * n + j];
      return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(A, Eigen::EigenvaluesOnly).eigenvalues().eval();
    };
    for (int joint = 1; joint < n; ++joint) {
      double slack = -1, moved = 0;
      for (const HalfTurn& t : h)
        if (t.joint == joint) slack = t.slack;
      for (int s = 0; s < 200; ++s) {
        std::vector<double> q(n);
        for (double& x : q) x = U(rng);
        std::vector<double> turned = q;
        turned[joint] += M_PI;
        moved = std::max(moved, (spectrum(q) - spectrum(turned)).cwiseAbs().maxCoeff());
      }
      if (slack >= 0) {
        EXPECT_LT(slack, 1e-8) << file << " joint " << joint;
        EXPECT_LE(moved, slack + 1e-12) << file << " joint " << joint;
      } else {
        EXPECT_GT(moved, 1e-6) << file << " joint " << joint;  // not reported: the spectrum does move
      }
    }
  }
  // a tolerance too fine for the slack: nothing is reported
  EXPECT_TRUE(half_turn_symmetries(mass_matrix_polys(load_robot(test::data_path("robots/panda.json"))), 7, 1e-12).empty());
}

}  // namespace
}  // namespace rcgain
