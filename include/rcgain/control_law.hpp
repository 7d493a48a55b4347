// The control law (11) of the repetitive controller, the one definition every user of it calls:
// the continuous-time simulator, the sampled controller class (controller.hpp) and tune's torque
// cuts (which use that it is affine in Kp, Kd and kD1).
//
//   u = −Kp q̃ − Kd q̃̇ − kD1 ‖q̃̇‖ q̃̇ − y2,    y2 = KI z0 + Σ_k Qk ż_k        (11)
//
// PID is the special case kD1 = 0, Qk = 0 (docs/method.md). In coordinates x = S⁻¹q (coordinates.hpp)
// the gains are joint-space (S⁻¹ times those in x times S⁻¹) and the damping term is the x law's,
//   kD1 ‖S⁻¹q̃̇‖ S⁻² q̃̇:   ν = ‖S⁻¹q̃̇‖ and joint i's kD1 weighted by 1/s_i² (damping_weight);
// with S = I (or no scale) both are the paper's exactly.
#pragma once

#include <cmath>

#include "rcgain/gains.hpp"
#include "rcgain/joint_count.hpp"

namespace rcgain {

/// Which law: the repetitive controller (11)–(13), or its PID special case (kD1 = 0, no oscillators).
enum class Law { Repetitive, PID };

/// Joint i of (11): −kp q̃_i − kd q̃̇_i − kD1 ν q̃̇_i − y2_i, with ν = ‖q̃̇‖ and y2_i the memory.
/// Templated so that tune evaluates it on its gain variables.
template <class S>
S joint_torque(const S& kp, const S& kd, const S& kd1, double e, double ed, double nu, double memory) {
  return -kp * e - kd * ed - kd1 * (nu * ed) - memory;
}

/// 1/s_i², the weight of joint i's nonlinear damping kD1‖S⁻¹q̃̇‖ q̃̇_i / s_i² (1 without a scale).
inline double damping_weight(const Gains& g, int i) {
  if (g.coordinates.scale.empty()) return 1.0;
  const double s = g.coordinates.scale[static_cast<std::size_t>(i)];
  return 1.0 / (s * s);
}

/// ν = ‖S⁻¹ q̃̇‖ of the damping term (the Euclidean norm of q̃̇ without a scale).
inline double damping_norm(const Gains& g, int n, const double* ed) {
  double nu2 = 0;
  if (g.coordinates.scale.empty()) {
    for (int i = 0; i < n; ++i) nu2 += ed[i] * ed[i];
  } else {
    const double* s = g.coordinates.scale.data();
    for (int i = 0; i < n; ++i) {
      const double v = ed[i] / s[i];
      nu2 += v * v;
    }
  }
  return std::sqrt(nu2);
}

/// y2_i = KI_i z0_i + Σ_k Q_k,i ż_k,i for all n joints into y: the oscillator bank's output, (11)–(13).
/// `zd` holds ż_k,i at zd[k·n + i]. The sum runs over k in order for each joint; the loops go
/// oscillator by oscillator, so each Q_k is read once and not once per joint.
/// (The joint loop is instantiated for each n up to 8, joint_count.hpp: a run-time bound of a few
/// iterations was mostly loop overhead, a quarter of the law's cost on the paper's 3-joint arm.)
template <int kN>
void oscillator_outputs_n(const Gains& g, int n, int N, const double* z0, const double* zd, double* y) {
  const int m = kN > 0 ? kN : n;
  for (int i = 0; i < m; ++i) y[i] = g.KI[i] * z0[i];
  for (int k = 0; k < N; ++k) {
    const double* Qk = g.Q[k].data();
    const double* zk = zd + k * m;
    for (int i = 0; i < m; ++i) y[i] += Qk[i] * zk[i];
  }
}
inline void oscillator_outputs(const Gains& g, int n, int N, const double* z0, const double* zd, double* y) {
  with_joint_count(n, [&](auto fixed) { oscillator_outputs_n<decltype(fixed)::value>(g, n, N, z0, zd, y); });
}

/// u of (11) for all n joints into u (and y2 into memory when not null), from q̃, q̃̇ and the
/// oscillator states z0 and ż_k (zd[k·n + i]). No allocation; u must not alias the inputs.
inline void control_torque(const Gains& g, Law law, int n, const double* e, const double* ed, const double* z0,
                           const double* zd, double* u, double* memory = nullptr) {
  const int N = law == Law::Repetitive ? g.N : 0;
  const double kd1 = law == Law::Repetitive ? g.kD1 : 0.0;
  const double nu = damping_norm(g, n, ed);
  oscillator_outputs(g, n, N, z0, zd, u);  // y2 into u first
  for (int i = 0; i < n; ++i) {
    const double y2 = u[i];
    u[i] = joint_torque(g.Kp[i], g.Kd[i], kd1 * damping_weight(g, i), e[i], ed[i], nu, y2);
    if (memory) memory[i] = y2;
  }
}

/// du/dt of (11) along a trajectory, for all n joints into udot: from q̃̇, q̃̈, ż0 and z̈_k (zdd[k·n + i]),
///   u̇ = −Kp q̃̇ − Kd q̃̈ − kD1 S⁻²(ν q̃̈ + q̃̇ ν̇) − KI ż0 − Σ_k Qk z̈_k,  ν = ‖S⁻¹q̃̇‖, ν̇ = (S⁻¹q̃̇·S⁻¹q̃̈)/ν.
/// The simulator's peak-torque search models u over a step by the cubic through u and u̇ at its ends.
inline void control_torque_rate(const Gains& g, Law law, int n, const double* ed, const double* edd, const double* z0d,
                                const double* zdd, double* udot) {
  const int N = law == Law::Repetitive ? g.N : 0;
  const double kd1 = law == Law::Repetitive ? g.kD1 : 0.0;
  double dot = 0;
  for (int i = 0; i < n; ++i) dot += ed[i] * edd[i] * damping_weight(g, i);
  const double nu = damping_norm(g, n, ed), proj = nu > 0 ? dot / nu : 0.0;
  oscillator_outputs(g, n, N, z0d, zdd, udot);  // ẏ2 into udot first
  for (int i = 0; i < n; ++i) {
    const double y2d = udot[i];
    udot[i] = -g.Kp[i] * ed[i] - g.Kd[i] * edd[i] - kd1 * damping_weight(g, i) * (nu * edd[i] + ed[i] * proj) - y2d;
  }
}

}  // namespace rcgain
