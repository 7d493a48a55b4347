// Explicit integrators for x' = f(t, x): fixed-step classical Runge–Kutta 4 and adaptive
// Dormand–Prince 5(4) with error control and dense output (Hairer, Nørsett, Wanner, "Solving
// Ordinary Differential Equations I", II.5 and the DOPRI5 code).
//
// Why not Boost.Odeint: the simulator steps one step at a time and must cut a step at a velocity
// reversal (friction event), redo it and resume with a new right-hand side; that needs direct
// access to the step, its error estimate and its interpolant, which a hand-held stepper makes
// simple. The tableau is checked in tests/test_simulate.cpp against closed-form solutions.
#pragma once

#include <functional>
#include <vector>

namespace rcgain {

using OdeRhs = std::function<void(double t, const double* x, double* dxdt)>;

/// One classical RK4 step of size h from (t, x) into x_out; `k` is scratch (4 × dim).
void rk4_step(const OdeRhs& f, double t, const std::vector<double>& x, double h, std::vector<double>& x_out,
              std::vector<double>& k1, std::vector<double>& scratch);
/// The same step with its first stage k1 = f(t, x) given (the previous step's end derivative):
/// three evaluations of f instead of four.
void rk4_step_from(const OdeRhs& f, double t, const std::vector<double>& x, const std::vector<double>& k1, double h,
                   std::vector<double>& x_out, std::vector<double>& scratch);

/// Hairer's starting step size for a method of the given order: h₀ = 0.01·‖x‖/‖f‖ in the
/// scaled norm (atol + rtol|x|), refined by one explicit Euler step's change of f; at most h_max.
/// `y`, `fy` are scratch of the state's size.
double hairer_initial_step(const OdeRhs& f, double t, const std::vector<double>& x, const std::vector<double>& dx,
                           double h_max, double rtol, double atol, int order, std::vector<double>& y,
                           std::vector<double>& fy);

/// The cubic Hermite basis at θ for a step of size h: x(t0 + θh) = c0 x0 + c1 f0 + c2 x1 + c3 f1
/// (the derivative weights carry h).
struct HermiteBasis {
  double c0, c1, c2, c3;
  HermiteBasis(double theta, double h) {
    const double t2 = theta * theta, t3 = t2 * theta;
    c0 = 2 * t3 - 3 * t2 + 1;
    c1 = (t3 - 2 * t2 + theta) * h;
    c2 = -2 * t3 + 3 * t2;
    c3 = (t3 - t2) * h;
  }
  double operator()(double x0, double f0, double x1, double f1) const { return c0 * x0 + c1 * f0 + c2 * x1 + c3 * f1; }
};

/// The derivative of the same cubic at θ, d/dt x(t0 + θh) = c0 x0 + c1 f0 + c2 x1 + c3 f1.
struct HermiteSlopeBasis {
  double c0, c1, c2, c3;
  HermiteSlopeBasis(double theta, double h) {
    const double t2 = theta * theta;
    c0 = (6 * t2 - 6 * theta) / h;
    c1 = 3 * t2 - 4 * theta + 1;
    c2 = -c0;
    c3 = 3 * t2 - 2 * theta;
  }
  double operator()(double x0, double f0, double x1, double f1) const { return c0 * x0 + c1 * f0 + c2 * x1 + c3 * f1; }
};

/// The cubic Hermite interpolant at t0 + θh through (x0, f0) at θ = 0 and (x1, f1) at θ = 1.
inline double hermite(double theta, double h, double x0, double f0, double x1, double f1) {
  return HermiteBasis(theta, h)(x0, f0, x1, f1);
}

/// The cubic Hermite interpolant over one accepted step, kept from its end values and derivatives.
class HermiteStep {
 public:
  void set(double h, const std::vector<double>& x0, const std::vector<double>& f0, const std::vector<double>& x1,
           const std::vector<double>& f1) {
    h_ = h;
    x0_ = x0;
    f0_ = f0;
    x1_ = x1;
    f1_ = f1;
  }
  /// Component i at t0 + θh.
  double at(double theta, int i) const { return hermite(theta, h_, x0_[i], f0_[i], x1_[i], f1_[i]); }
  /// Every component: the basis is formed once and the pass over the state vectorises (the
  /// simulator fills its metric samples from it: 8000 on the paper case).
  void at(double theta, double* __restrict out) const {
    const HermiteBasis basis(theta, h_);
    const double c0 = basis.c0, c1 = basis.c1, c2 = basis.c2, c3 = basis.c3;
    const double* __restrict a = x0_.data();
    const double* __restrict b = f0_.data();
    const double* __restrict c = x1_.data();
    const double* __restrict d = f1_.data();
    const std::size_t n = x0_.size();
    for (std::size_t i = 0; i < n; ++i) out[i] = c0 * a[i] + c1 * b[i] + c2 * c[i] + c3 * d[i];
  }

 private:
  double h_ = 0;
  std::vector<double> x0_, f0_, x1_, f1_;
};

/// Adaptive Dormand–Prince 5(4) stepper.
class DormandPrince {
 public:
  DormandPrince(OdeRhs f, int dim, double rtol, double atol);

  /// Attempts a step of size h from (t, x) with derivative dx (= f(t, x)). On success fills
  /// x_new, dx_new (FSAL), the dense-output coefficients, and returns true; returns false when the
  /// error estimate rejects it. Either way proposes the next step size in *h_next.
  bool try_step(double t, const std::vector<double>& x, const std::vector<double>& dx, double h,
                std::vector<double>& x_new, std::vector<double>& dx_new, double* h_next);

  /// The accepted step's interpolant at t0 + θh, θ ∈ [0, 1] (4th order).
  void dense(double theta, double* out) const;
  /// One component of it.
  double dense(double theta, int i) const;

  double initial_step(double t, const std::vector<double>& x, const std::vector<double>& dx, double h_max);
  double rtol, atol;

 private:
  OdeRhs f_;
  int n_;
  std::vector<double> k2_, k3_, k4_, k5_, k6_, y_, err_;
  std::vector<double> r1_, r2_, r3_, r4_, r5_;  // dense output
};

}  // namespace rcgain
