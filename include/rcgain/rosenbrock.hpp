// Linearly implicit Rosenbrock–W method ROS34PW2 (Rang and Angermann, BIT 45 (2005) 761–787):
// 4 stages, order 3 with an embedded order-2 solution for error control, stiffly accurate and
// L-stable. As a W-method its order holds for *any* matrix W standing in for the Jacobian
// ∂f/∂x, so the caller may supply a cheap, structured approximation (the simulator uses the
// stiff linear part of the closed loop: PD and oscillator gains through M(q)⁻¹, see
// simulate.cpp) and skip ∂f/∂t. The stages, in the transformed variables u_i of Hairer and
// Wanner (Solving ODEs II, IV.7 (7.25)):
//
//     (I − hγW) u_i = hγ [ f(t + α_i h, x + Σ_{j<i} a_ij u_j) + Σ_{j<i} (c_ij / h) u_j ],
//     x₁ = x + Σ m_i u_i,   error estimate Σ (m_i − m̂_i) u_i,
//
// with a = αΓ⁻¹, C = diag(1/γ) − Γ⁻¹, m = bᵀΓ⁻¹ computed from the published (α, Γ, b, b̂).
// A non-autonomous f may come with ∂f/∂t, or an approximation f_t of it (WOperator::time_derivative):
// each stage's right-hand side then takes hγ·γ_i h f_t, γ_i = Σ_j Γ_ij (Hairer and Wanner IV.7 (7.4'),
// transformed as above). With t appended to the state, f_t is W's column for t, so any choice keeps
// the W-method's order, and on a linear f it cancels from the step's result. What it changes is
// where the stages evaluate f: in a stiff loop tracking a moving reference (x' = λ(x − φ(t)) + …,
// hλ ≪ −1) the stage arguments are otherwise pulled off the trajectory by the forcing's −λφ', and
// the non-stiff nonlinear terms W leaves out are evaluated there (tests/test_simulate.cpp: a PD loop
// with a v² term, 250× the linear loop's error without f_t, 1.2× with it; the simulator's
// velocities, simulate.cpp's w_time_derivative).
// The caller provides the solve with (I − gW) for g = hγ, and may say what rtol refers to per
// component (set_error_scale: the simulator measures q and q̇ against at least the reference's
// peaks and its oscillators against their joint's memory, simulate.cpp's FreeBank::bank_scale);
// the interpolant over a step is the
// cubic Hermite one through the end values and derivatives (the end derivative is the next
// step's first stage, so it costs nothing extra).
#pragma once

#include <functional>
#include <vector>

#include "rcgain/ode.hpp"

namespace rcgain {

/// The approximate Jacobian W of a Rosenbrock–W method, as the linear solves it needs.
struct WOperator {
  /// Sets the point (t, x) at which W is taken (once per step), with dx = f(t, x) there (a W may use
  /// it, e.g. to look ahead along the step).
  std::function<void(double t, const double* x, const double* dx)> set_point;
  /// out = (I − g W)⁻¹ b, for the point last set.
  std::function<void(double g, const double* b, double* out)> solve;
  /// Optional: ft = ∂f/∂t at the point last set, or an approximation of it (W's column for t; any
  /// keeps the order). Returns false when there is none (f_t = 0, the plain W-method).
  std::function<bool(double* ft)> time_derivative;
};

class RosenbrockW {
 public:
  RosenbrockW(OdeRhs f, WOperator w, int dim, double rtol, double atol);

  /// Attempts a step of size h from (t, x) with dx = f(t, x). On success fills x_new and
  /// dx_new = f(t + h, x_new) and returns true; false when the error estimate rejects it (or the
  /// stages turn non-finite). Either way proposes the next step size in *h_next.
  bool try_step(double t, const std::vector<double>& x, const std::vector<double>& dx, double h,
                std::vector<double>& x_new, std::vector<double>& dx_new, double* h_next);

  /// The accepted step's interpolant at t0 + θh (cubic Hermite).
  double dense(double theta, int i) const;
  void dense(double theta, double* out) const;

  double initial_step(double t, const std::vector<double>& x, const std::vector<double>& dx, double h_max);

  /// The magnitudes the relative tolerance refers to, per component, for a step from x to
  /// x_new: scale[l] = max(|x_l|, |x_new,l|) unless set. The error test is
  /// ‖e_l / (atol + rtol·scale_l)‖_rms ≤ 1.
  using ErrorScale = std::function<void(const double* x, const double* x_new, double* scale)>;
  void set_error_scale(ErrorScale s) { error_scale_ = std::move(s); }

  double rtol, atol;
  static constexpr int kStages = 4;
  static constexpr double kGamma = 4.3586652150845900e-01;

 private:
  OdeRhs f_;
  WOperator w_;
  int n_;
  HermiteStep interpolant_;
  std::vector<double> u_[kStages], y_, r_, fy_, ft_;
  ErrorScale error_scale_;
  std::vector<double> scale_;
};

}  // namespace rcgain
