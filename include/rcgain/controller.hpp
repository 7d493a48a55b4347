// The repetitive controller (11)–(13) as it runs on a robot: a fixed sample time T, the torque
// held between samples (zero-order hold), real-time safe after construction.
//
// At sample j (t_j = t0 + jT) update(q, q̇) measures q̃ = q − q_d(t_j), q̃̇ = q̇ − q̇_d(t_j), returns
//   u_j = −Kp q̃ − Kd q̃̇ − kD1‖q̃̇‖q̃̇ − (KI z0 + Σ Qk ż_k)                     (11)
// from the states at t_j (control_law.hpp, the law the simulator uses), and advances the
// oscillator bank (12)–(13) exactly over [t_j, t_j + T] with its input w2 = q̃̇ + αq̃ held:
//   z0⁺  = z0 + T w2                                                          (13)
//   z_k⁺ = cos(Ωh) z_k + sin(Ωh)/Ω ż_k + (1 − cos Ωh)/Ω² Qk w2,   Ω = kω, h = T  (12)
//   ż_k⁺ = −Ω sin(Ωh) z_k + cos(Ωh) ż_k + sin(Ωh)/Ω Qk w2
// (the zero-order-hold discretisation of z̈_k + Ω² z_k = Qk w2: no Euler error, and the bank
// stays lossless at any T). PID is the special case kD1 = 0, no oscillators (Law::PID).
//
// update() allocates nothing, throws nothing, does no I/O and takes no lock (tests count the
// allocations); construction and reset with new sizes may allocate.
#pragma once

#include <string>
#include <vector>

#include "rcgain/control_law.hpp"
#include "rcgain/gains.hpp"
#include "rcgain/reference.hpp"

namespace rcgain {

struct ControllerOptions {
  double sample_time = 1e-3;          ///< T, s (> 0, finite)
  Law law = Law::Repetitive;
  std::vector<double> torque_limits;  ///< per joint; empty: no clamp. |u_i| ≤ limit_i after (11)
  double t0 = 0;                      ///< the time of the first sample on the reference
};

class RepetitiveController {
 public:
  /// Throws std::invalid_argument for a sample time that is not positive and finite, or gains
  /// and reference of different sizes.
  RepetitiveController(const Gains& gains, const Reference& reference, const ControllerOptions& options);

  /// The torque for the measured q(t_j), q̇(t_j) (n values each); advances to t_{j+1}. The
  /// returned buffer is the controller's own (valid until the next call).
  ///
  /// Returns nullptr, and leaves the controller exactly as it was (states, time, last torque),
  /// when a measurement is not finite or when the torque or the next state it would give is not
  /// (a finite but huge measurement, 1e308, overflows): a NaN taken into the oscillator bank would
  /// poison every later torque. What to do then (hold the last torque, stop the arm) is the
  /// caller's decision; the next finite measurement is served as if the bad one never came.
  const double* update(const double* q, const double* qd) noexcept;

  /// States to rest (z0 = z_k = ż_k = 0), the next sample at t0.
  void reset(double t0 = 0) noexcept;
  /// States given: z0 (n), z and ż (N·n each, oscillator k's joint i at [k·n + i]); next sample at t0.
  void reset(double t0, const double* z0, const double* z, const double* zd) noexcept;

  int dof() const { return n_; }
  int oscillators() const { return N_; }
  double sample_time() const { return T_; }
  /// The time of the next sample.
  double time() const { return t0_ + static_cast<double>(j_) * T_; }
  long samples() const { return j_; }
  /// y2 = KI z0 + Σ Qk ż_k of the last update (the memory part of −u).
  const std::vector<double>& memory() const { return memory_; }
  /// The torque before the clamp, and whether joint i was clamped, at the last update.
  const std::vector<double>& unclamped() const { return raw_; }
  bool clamped(int i) const { return raw_[i] != u_[i]; }
  const std::vector<double>& z0() const { return z0_; }
  const std::vector<double>& z() const { return z_; }
  const std::vector<double>& zd() const { return zd_; }
  const Gains& gains() const { return gains_; }

 private:
  Gains gains_;
  Reference reference_;
  Law law_;
  int n_, N_;
  double T_, t0_ = 0;
  long j_ = 0;
  std::vector<double> limits_;
  std::vector<double> cos_, sin_over_, one_minus_cos_over2_, omega_sin_;  ///< per oscillator
  std::vector<double> z0_, z_, zd_, qr_, vr_, e_, ed_, raw_, u_, memory_;
  std::vector<double> z0_next_, z_next_, zd_next_, raw_next_, memory_next_;  ///< an update before it is committed
};

/// A controller for a gain set written by rcgain tune (or a case file: its own gains), on the
/// case's reference; sample_time 0 takes the rate the case names in "control": {"rate"}.
/// Throws InputError (file, pointer, reason) when neither gives a rate. The gains are certified again
/// from the constants (recertify, gainset.hpp): gains that are not certified, or a gain set whose
/// record says "failed", throw UncertifiedGains unless `allow_uncertified`.
RepetitiveController controller_from_file(const std::string& path, double sample_time = 0, Law law = Law::Repetitive,
                                          bool clamp_at_torque_limits = false, bool allow_uncertified = false);

}  // namespace rcgain
