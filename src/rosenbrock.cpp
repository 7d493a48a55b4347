// ROS34PW2 Rosenbrock–W stepper (rosenbrock.hpp).
#include "rcgain/rosenbrock.hpp"

#include <algorithm>
#include <array>
#include <cmath>

namespace rcgain {

namespace {

constexpr int S = RosenbrockW::kStages;
using Table = std::array<std::array<double, S>, S>;

/// The method in its published form (Rang and Angermann 2005, Table 4.1): α (strictly lower),
/// Γ (lower, γ on the diagonal), b and the embedded b̂.
struct Published {
  Table alpha{}, gamma{};
  std::array<double, S> b{}, bhat{};
  Published() {
    const double g = RosenbrockW::kGamma;
    alpha[1][0] = 8.7173304301691801e-01;
    alpha[2][0] = 8.4457060015369423e-01;
    alpha[2][1] = -1.1299064236484185e-01;
    alpha[3][2] = 1.0;
    for (int i = 0; i < S; ++i) gamma[i][i] = g;
    gamma[1][0] = -8.7173304301691801e-01;
    gamma[2][0] = -9.0338057013044082e-01;
    gamma[2][1] = 5.4180672388095326e-02;
    gamma[3][0] = 2.4212380706095346e-01;
    gamma[3][1] = -1.2232505839045147e+00;
    gamma[3][2] = 5.4526025533510214e-01;
    b = {2.4212380706095346e-01, -1.2232505839045147e+00, 1.5452602553351020e+00, 4.3586652150845900e-01};
    bhat = {3.7810903145819369e-01, -9.6042292212423178e-02, 5.0000000000000000e-01, 2.1793326075422950e-01};
  }
};

/// The transformed coefficients a = αΓ⁻¹, c = diag(1/γ) − Γ⁻¹, m = bᵀΓ⁻¹, m̂ = b̂ᵀΓ⁻¹, the
/// stage abscissae α_i = Σ_j α_ij and the weights of ∂f/∂t, γ_i = Σ_j Γ_ij.
struct Transformed {
  Table a{}, c{};
  std::array<double, S> m{}, e{}, abscissa{}, gamma_sum{};
  Transformed() {
    const Published p;
    Table inv{};  // Γ⁻¹ by forward substitution (lower triangular)
    for (int j = 0; j < S; ++j) {
      inv[j][j] = 1.0 / p.gamma[j][j];
      for (int i = j + 1; i < S; ++i) {
        double s = 0;
        for (int k = j; k < i; ++k) s += p.gamma[i][k] * inv[k][j];
        inv[i][j] = -s / p.gamma[i][i];
      }
    }
    for (int i = 0; i < S; ++i) {
      for (int j = 0; j < S; ++j) {
        double s = 0;
        for (int k = 0; k < S; ++k) s += p.alpha[i][k] * inv[k][j];
        a[i][j] = s;
        c[i][j] = (i == j ? 1.0 / p.gamma[i][i] : 0.0) - inv[i][j];
      }
      for (int k = 0; k < S; ++k) {
        abscissa[i] += p.alpha[i][k];
        gamma_sum[i] += p.gamma[i][k];
      }
    }
    for (int j = 0; j < S; ++j) {
      double s = 0, sh = 0;
      for (int i = 0; i < S; ++i) {
        s += p.b[i] * inv[i][j];
        sh += p.bhat[i] * inv[i][j];
      }
      m[j] = s;
      e[j] = s - sh;
    }
  }
};

const Transformed& coefficients() {
  static const Transformed t;
  return t;
}

}  // namespace

RosenbrockW::RosenbrockW(OdeRhs f, WOperator w, int dim, double rtol_, double atol_)
    : rtol(rtol_), atol(atol_), f_(std::move(f)), w_(std::move(w)), n_(dim), y_(dim), r_(dim), fy_(dim), ft_(dim),
      scale_(dim) {
  for (auto& u : u_) u.resize(dim);
}

double RosenbrockW::initial_step(double t, const std::vector<double>& x, const std::vector<double>& dx, double h_max) {
  return hairer_initial_step(f_, t, x, dx, h_max, rtol, atol, 3, y_, fy_);
}

bool RosenbrockW::try_step(double t, const std::vector<double>& x, const std::vector<double>& dx, double h,
                           std::vector<double>& x_new, std::vector<double>& dx_new, double* h_next) {
  const Transformed& k = coefficients();
  const int n = n_;
  const double g = h * kGamma;
  w_.set_point(t, x.data(), dx.data());
  if (!(w_.time_derivative && w_.time_derivative(ft_.data()))) std::fill(ft_.begin(), ft_.end(), 0.0);
  const double* ft = ft_.data();
  // One pass per stage over the state for its argument and one for its right-hand side (the
  // stage count is fixed, so the sums over earlier stages are written out).
  const double* u0 = u_[0].data();
  const double* u1 = u_[1].data();
  const double* u2 = u_[2].data();
  const double* x0 = x.data();
  double* y = y_.data();
  double* r = r_.data();
  const double* fy = fy_.data();
  for (int i = 0; i < S; ++i) {
    const double* fi = dx.data();
    if (i > 0) {
      const double a0 = k.a[i][0], a1 = k.a[i][1], a2 = k.a[i][2];
      if (i == 1)
        for (int l = 0; l < n; ++l) y[l] = x0[l] + a0 * u0[l];
      else if (i == 2)
        for (int l = 0; l < n; ++l) y[l] = x0[l] + a0 * u0[l] + a1 * u1[l];
      else
        for (int l = 0; l < n; ++l) y[l] = x0[l] + a0 * u0[l] + a1 * u1[l] + a2 * u2[l];
      f_(t + k.abscissa[i] * h, y, fy_.data());
      fi = fy;
    }
    const double c0 = g * k.c[i][0] / h, c1 = g * k.c[i][1] / h, c2 = g * k.c[i][2] / h;
    const double gt = g * k.gamma_sum[i] * h;  // f_t's weight (0 when there is none: ft_ holds zeros)
    if (i == 0)
      for (int l = 0; l < n; ++l) r[l] = g * fi[l] + gt * ft[l];
    else if (i == 1)
      for (int l = 0; l < n; ++l) r[l] = g * fi[l] + c0 * u0[l] + gt * ft[l];
    else if (i == 2)
      for (int l = 0; l < n; ++l) r[l] = g * fi[l] + c0 * u0[l] + c1 * u1[l] + gt * ft[l];
    else
      for (int l = 0; l < n; ++l) r[l] = g * fi[l] + c0 * u0[l] + c1 * u1[l] + c2 * u2[l] + gt * ft[l];
    w_.solve(g, r, u_[i].data());
  }
  static_assert(S == 4, "the stage sums are written out for four stages");
  x_new.resize(n);
  double err = 0;
  bool finite = true;
  const double* u3 = u_[3].data();
  for (int l = 0; l < n; ++l) x_new[l] = x0[l] + k.m[0] * u0[l] + k.m[1] * u1[l] + k.m[2] * u2[l] + k.m[3] * u3[l];
  double* sc = scale_.data();
  const double* s = x_new.data();
  if (error_scale_) error_scale_(x0, s, sc);
  else
    for (int l = 0; l < n; ++l) sc[l] = std::max(std::fabs(x0[l]), std::fabs(s[l]));
  for (int l = 0; l < n; ++l) {
    const double e = (k.e[0] * u0[l] + k.e[1] * u1[l] + k.e[2] * u2[l] + k.e[3] * u3[l]) / (atol + rtol * sc[l]);
    err += e * e;
    finite = finite && std::isfinite(s[l]);
  }
  err = std::sqrt(err / n);
  if (!finite || !std::isfinite(err)) {
    *h_next = 0.25 * h;
    return false;
  }
  // the embedded solution has order 2: the local error estimate scales as h³
  const double fac = err == 0 ? 5.0 : std::min(5.0, std::max(0.2, 0.9 / std::cbrt(err)));
  if (err > 1.0) {
    *h_next = h * std::min(1.0, fac);
    return false;
  }
  *h_next = h * fac;
  dx_new.resize(n);
  f_(t + h, x_new.data(), dx_new.data());
  interpolant_.set(h, x, dx, x_new, dx_new);
  return true;
}

double RosenbrockW::dense(double theta, int i) const { return interpolant_.at(theta, i); }

void RosenbrockW::dense(double theta, double* out) const { interpolant_.at(theta, out); }

}  // namespace rcgain
