#include "rcgain/ode.hpp"

#include <algorithm>
#include <cmath>

namespace rcgain {

void rk4_step(const OdeRhs& f, double t, const std::vector<double>& x, double h, std::vector<double>& x_out,
              std::vector<double>& k1, std::vector<double>& s) {
  k1.resize(x.size());
  f(t, x.data(), k1.data());
  rk4_step_from(f, t, x, k1, h, x_out, s);
}

void rk4_step_from(const OdeRhs& f, double t, const std::vector<double>& x, const std::vector<double>& k1, double h,
                   std::vector<double>& x_out, std::vector<double>& s) {
  const std::size_t n = x.size();
  s.resize(4 * n);
  double* k2 = s.data();
  double* k3 = k2 + n;
  double* k4 = k3 + n;
  double* y = k4 + n;
  for (std::size_t i = 0; i < n; ++i) y[i] = x[i] + 0.5 * h * k1[i];
  f(t + 0.5 * h, y, k2);
  for (std::size_t i = 0; i < n; ++i) y[i] = x[i] + 0.5 * h * k2[i];
  f(t + 0.5 * h, y, k3);
  for (std::size_t i = 0; i < n; ++i) y[i] = x[i] + h * k3[i];
  f(t + h, y, k4);
  x_out.resize(n);
  for (std::size_t i = 0; i < n; ++i) x_out[i] = x[i] + h / 6.0 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
}

namespace {
// Dormand–Prince 5(4) tableau.
constexpr double c2 = 1.0 / 5, c3 = 3.0 / 10, c4 = 4.0 / 5, c5 = 8.0 / 9;
constexpr double a21 = 1.0 / 5;
constexpr double a31 = 3.0 / 40, a32 = 9.0 / 40;
constexpr double a41 = 44.0 / 45, a42 = -56.0 / 15, a43 = 32.0 / 9;
constexpr double a51 = 19372.0 / 6561, a52 = -25360.0 / 2187, a53 = 64448.0 / 6561, a54 = -212.0 / 729;
constexpr double a61 = 9017.0 / 3168, a62 = -355.0 / 33, a63 = 46732.0 / 5247, a64 = 49.0 / 176, a65 = -5103.0 / 18656;
constexpr double a71 = 35.0 / 384, a73 = 500.0 / 1113, a74 = 125.0 / 192, a75 = -2187.0 / 6784, a76 = 11.0 / 84;
// error coefficients b − b*
constexpr double e1 = 71.0 / 57600, e3 = -71.0 / 16695, e4 = 71.0 / 1920, e5 = -17253.0 / 339200, e6 = 22.0 / 525,
                 e7 = -1.0 / 40;
// dense output (Hairer's CONTD5)
constexpr double d1 = -12715105075.0 / 11282082432, d3 = 87487479700.0 / 32700410799, d4 = -10690763975.0 / 1880347072,
                 d5 = 701980252875.0 / 199316789632, d6 = -1453857185.0 / 822651844, d7 = 69997945.0 / 29380423;
}  // namespace

DormandPrince::DormandPrince(OdeRhs f, int dim, double rtol_, double atol_)
    : rtol(rtol_), atol(atol_), f_(std::move(f)), n_(dim), k2_(dim), k3_(dim), k4_(dim), k5_(dim), k6_(dim), y_(dim),
      err_(dim), r1_(dim), r2_(dim), r3_(dim), r4_(dim), r5_(dim) {}

double hairer_initial_step(const OdeRhs& f, double t, const std::vector<double>& x, const std::vector<double>& dx,
                           double h_max, double rtol, double atol, int order, std::vector<double>& y,
                           std::vector<double>& fy) {
  const std::size_t n = x.size();
  y.resize(n);
  fy.resize(n);
  double d0 = 0, d1s = 0;
  for (std::size_t i = 0; i < n; ++i) {
    double sc = atol + rtol * std::fabs(x[i]);
    d0 += (x[i] / sc) * (x[i] / sc);
    d1s += (dx[i] / sc) * (dx[i] / sc);
  }
  d0 = std::sqrt(d0 / n);
  d1s = std::sqrt(d1s / n);
  double h0 = (d0 < 1e-5 || d1s < 1e-5) ? 1e-6 : 0.01 * d0 / d1s;
  h0 = std::min(h0, h_max);
  for (std::size_t i = 0; i < n; ++i) y[i] = x[i] + h0 * dx[i];
  f(t + h0, y.data(), fy.data());
  double d2 = 0;
  for (std::size_t i = 0; i < n; ++i) {
    double sc = atol + rtol * std::fabs(x[i]);
    d2 += ((fy[i] - dx[i]) / sc) * ((fy[i] - dx[i]) / sc);
  }
  d2 = std::sqrt(d2 / n) / h0;
  double m = std::max(d1s, d2);
  double h1 = m <= 1e-15 ? std::max(1e-6, h0 * 1e-3) : std::pow(0.01 / m, 1.0 / (order + 1));
  return std::min({100 * h0, h1, h_max});
}

double DormandPrince::initial_step(double t, const std::vector<double>& x, const std::vector<double>& dx, double h_max) {
  return hairer_initial_step(f_, t, x, dx, h_max, rtol, atol, 5, y_, k2_);
}

bool DormandPrince::try_step(double t, const std::vector<double>& x, const std::vector<double>& k1, double h,
                             std::vector<double>& x_new, std::vector<double>& k7, double* h_next) {
  const int n = n_;
  x_new.resize(n);
  k7.resize(n);
  for (int i = 0; i < n; ++i) y_[i] = x[i] + h * a21 * k1[i];
  f_(t + c2 * h, y_.data(), k2_.data());
  for (int i = 0; i < n; ++i) y_[i] = x[i] + h * (a31 * k1[i] + a32 * k2_[i]);
  f_(t + c3 * h, y_.data(), k3_.data());
  for (int i = 0; i < n; ++i) y_[i] = x[i] + h * (a41 * k1[i] + a42 * k2_[i] + a43 * k3_[i]);
  f_(t + c4 * h, y_.data(), k4_.data());
  for (int i = 0; i < n; ++i) y_[i] = x[i] + h * (a51 * k1[i] + a52 * k2_[i] + a53 * k3_[i] + a54 * k4_[i]);
  f_(t + c5 * h, y_.data(), k5_.data());
  for (int i = 0; i < n; ++i) y_[i] = x[i] + h * (a61 * k1[i] + a62 * k2_[i] + a63 * k3_[i] + a64 * k4_[i] + a65 * k5_[i]);
  f_(t + h, y_.data(), k6_.data());
  for (int i = 0; i < n; ++i)
    x_new[i] = x[i] + h * (a71 * k1[i] + a73 * k3_[i] + a74 * k4_[i] + a75 * k5_[i] + a76 * k6_[i]);
  f_(t + h, x_new.data(), k7.data());
  double err = 0;
  bool finite = true;
  for (int i = 0; i < n; ++i) {
    double e = h * (e1 * k1[i] + e3 * k3_[i] + e4 * k4_[i] + e5 * k5_[i] + e6 * k6_[i] + e7 * k7[i]);
    double sc = atol + rtol * std::max(std::fabs(x[i]), std::fabs(x_new[i]));
    err += (e / sc) * (e / sc);
    finite = finite && std::isfinite(x_new[i]);
  }
  err = std::sqrt(err / n);
  if (!finite || !std::isfinite(err)) {
    *h_next = 0.25 * h;
    return false;
  }
  double fac = err == 0 ? 5.0 : std::min(5.0, std::max(0.2, 0.9 * std::pow(err, -0.2)));
  if (err > 1.0) {
    *h_next = h * std::min(1.0, fac);
    return false;
  }
  *h_next = h * fac;
  for (int i = 0; i < n; ++i) {
    r1_[i] = x[i];
    double dy = x_new[i] - x[i];
    r2_[i] = dy;
    double bspl = h * k1[i] - dy;
    r3_[i] = bspl;
    r4_[i] = dy - h * k7[i] - bspl;
    r5_[i] = h * (d1 * k1[i] + d3 * k3_[i] + d4 * k4_[i] + d5 * k5_[i] + d6 * k6_[i] + d7 * k7[i]);
  }
  return true;
}

double DormandPrince::dense(double th, int i) const {
  double th1 = 1.0 - th;
  return r1_[i] + th * (r2_[i] + th1 * (r3_[i] + th * (r4_[i] + th1 * r5_[i])));
}

void DormandPrince::dense(double th, double* out) const {
  for (int i = 0; i < n_; ++i) out[i] = dense(th, i);
}

}  // namespace rcgain
