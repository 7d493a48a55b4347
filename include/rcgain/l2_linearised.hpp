// A second figure beside the measured L2 ratios: the loop linearised on its reference, frozen in
// time, and the largest singular value of its frequency response — which also names the input
// direction and frequency worst for it, so that the simulation can probe there.
//
// About the equilibrium of l2_measure.hpp (q = q_d, the bank producing the feedforward), a small
// error e = q − q_d and torque d obey, to first order,
//   M(q_d) ë + (D_q + Kd) ė + (K_q + Kp) e + y2 = d,   y2 = H(s)(ė + αe),
//   H(s) = diag(KI_i/s + Σ_k Q_k,i² s/(s² + (kω)²))      (the bank (12)–(13): z0' = w2, z̈_k + (kω)² z_k = Q_k w2)
// with D_q = ∂τ/∂q̇ and K_q = ∂τ/∂q of the inverse dynamics τ(q, q̇, q̈) at (q_d, q̇_d, q̈_d) (central
// differences), and kD1‖ė‖ė contributing nothing (its derivative at ė = 0 is 0). Frozen at an
// instant t of the reference this is linear time-invariant, with
//   y1 = G(s) d,   G(s) = (s + α) A(s)⁻¹,   A(s) = M s² + (D_q + Kd) s + K_q + Kp + H(s)(s + α),
// and in coordinates x = S⁻¹q (from S d to S⁻¹y1) G_x = S⁻¹ G S⁻¹. The figure is
// max over t and ν of σmax(G_x(iν)). It is an estimate of the loop's L2 gain, not a bound: the loop
// is time-varying along the reference and nonlinear away from it (only γ of the certificate is a
// bound). On a plant whose M is constant and whose C and g vanish it is the exact H∞ norm.
#pragma once

#include <complex>
#include <vector>

#include "rcgain/simulate.hpp"

namespace rcgain {

struct LinearisedGain {
  double hinf = 0;       ///< max over the instants and frequencies of σmax(G_x(iν))
  double frequency = 0;  ///< ν where it is attained, rad/s
  double at_t = 0;       ///< the frozen instant on the reference, s
  /// The joint-space torque direction worst for the loop at (t, ν): d = S⁻¹v with v the right
  /// singular vector of G_x (unit in S d); complex amplitudes d_i, d(t) = Re(d e^{iνt}).
  std::vector<std::complex<double>> direction;
  int instants = 0, frequencies = 0;
};

/// The figure over `instants` equally spaced instants of a reference period and `frequencies`
/// log-spaced ν in [nu_lo, nu_hi], refined around the largest by golden-section search in log ν.
LinearisedGain linearised_l2_gain(const ClosedLoop& loop, double nu_lo, double nu_hi, int instants = 16,
                                  int frequencies = 400);

/// σmax(G_x(iν)) at the instant t, and its right singular vector mapped to joint space (direction).
double linearised_gain_at(const ClosedLoop& loop, double t, double nu, std::vector<std::complex<double>>* direction = nullptr);

}  // namespace rcgain
