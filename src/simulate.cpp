// Closed-loop simulator (simulate.hpp).
#include "rcgain/simulate.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>
#include <sstream>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "rcgain/control_law.hpp"
#include "rcgain/controller.hpp"
#include "rcgain/dynamics.hpp"
#include "rcgain/error.hpp"
#include "rcgain/joint_count.hpp"
#include "rcgain/ode.hpp"
#include "rcgain/rosenbrock.hpp"

namespace rcgain {

const char* controller_name(ControllerKind k) {
  switch (k) {
    case ControllerKind::RC: return "rc";
    case ControllerKind::PID: return "pid";
    case ControllerKind::CT: return "ct";
    default: return "none";
  }
}
const char* integrator_name(Integrator k) {
  return k == Integrator::RK4 ? "rk4" : k == Integrator::Dopri5 ? "dopri5" : "rosw";
}
std::optional<Integrator> integrator_from_name(const std::string& s) {
  for (Integrator k : {Integrator::RK4, Integrator::Dopri5, Integrator::RosenbrockW})
    if (s == integrator_name(k)) return k;
  return std::nullopt;
}
double StepSchedule::at(double time, double cap) const {
  if (t.empty()) return cap;
  const std::size_t k = std::upper_bound(t.begin(), t.end(), time) - t.begin();
  return std::min(cap, dt[k == 0 ? 0 : k - 1]);
}

double StepSchedule::steps(double t_end, double cap) const {
  if (t.empty()) return t_end / cap;
  double s = 0;
  for (std::size_t k = 0; k < t.size() && t[k] < t_end; ++k)
    s += ((k + 1 < t.size() ? std::min(t[k + 1], t_end) : t_end) - t[k]) / std::min(cap, dt[k]);
  return s;
}

std::string timing_name(const SimulationOptions& o) {
  if (!(o.control_rate > 0)) return "continuous";
  std::ostringstream s;
  s << "sampled at " << o.control_rate << " Hz (zero-order hold)";
  return s.str();
}
const char* friction_name(FrictionMode k) {
  return k == FrictionMode::On ? "on" : k == FrictionMode::Off ? "off" : "compensated";
}

namespace {

/// LDLᵀ factorisation of a small symmetric positive definite matrix, A = L D Lᵀ with L unit
/// lower triangular, and its solves (Golub and Van Loan, Matrix Computations, Alg. 4.1.2), with
/// the pivots' reciprocals kept: one division per column and none in the solves. Hand-written, not
/// Eigen's LDLT: the simulator factors M(q) at every right-hand side, and at n ≤ 7 Eigen's
/// dynamic-size LDLT (pivoting, size dispatch) costs several times the arithmetic; and no square
/// roots: on the Panda the 7×7 Cholesky's sqrt and division chains were a fifth of an evaluation.
class SmallLdlt {
 public:
  /// Factors the row-major n × n matrix A (its lower triangle is read). A pivot that is not
  /// positive gives NaN, which the solve carries into the state, where the simulator's divergence
  /// check ends the run.
  void compute(const double* A, int n) {
    n_ = n;
    L_.resize(static_cast<std::size_t>(n) * n);
    W_.resize(static_cast<std::size_t>(n) * n);
    dinv_.resize(n);
    with_joint_count(n, [&](auto fixed) { factor<decltype(fixed)::value>(A); });
  }
  /// b ← A⁻¹ b: L y = b, then D z = y, then Lᵀ x = z. Both substitutions by columns (each
  /// solved unknown updates the rest at once): the updates are independent, where the dot product
  /// of a row-by-row substitution is one chain of dependent subtractions.
  void solve(double* b) const {
    with_joint_count(n_, [&](auto fixed) { substitute<decltype(fixed)::value>(b); });
  }

 private:
  // The loops over a joint count known at compile time (with_joint_count; kN = 0: n_ at run
  // time), unrolled: on the Panda (callgrind) the 7 × 7 solve takes 189 instructions against 484,
  // and factor and solve together save 4 % of a right-hand side.
  template <int kN>
  void factor(const double* A) {
    const int n = kN > 0 ? kN : n_;
    double* L = L_.data();
    double* W = W_.data();
    for (int j = 0; j < n; ++j) {
      const double* Lj = L + j * n;
      const double* Wj = W + j * n;
      double d = A[j * n + j];
      for (int k = 0; k < j; ++k) d -= Lj[k] * Wj[k];
      const double di = d > 0 ? 1.0 / d : std::numeric_limits<double>::quiet_NaN();
      dinv_[j] = di;
      for (int i = j + 1; i < n; ++i) {
        const double* Li = L + i * n;
        double v = A[i * n + j];
        for (int k = 0; k < j; ++k) v -= Li[k] * Wj[k];
        const double l = v * di;
        W[i * n + j] = v;  // L_ij d_j
        L[i * n + j] = l;  // L_ij
        W[j * n + i] = l;  // and as row j of Lᵀ, for the forward substitution
      }
    }
  }
  template <int kN>
  void substitute(double* out) const {
    const int n = kN > 0 ? kN : n_;
    // a fixed count works on a local copy, which the compiler keeps in registers (b may alias
    // the factor's storage as far as it knows)
    double local[kN > 0 ? kN : 1];
    double* b = kN > 0 ? local : out;
    if (kN > 0) std::copy(out, out + n, local);
    const double* Lt = W_.data();  // Lᵀ, row k holding column k of L
    for (int k = 0; k < n; ++k) {
      const double bk = b[k];
      const double* c = Lt + k * n;
      for (int i = k + 1; i < n; ++i) b[i] -= c[i] * bk;
    }
    for (int i = 0; i < n; ++i) b[i] *= dinv_[i];
    for (int k = n - 1; k > 0; --k) {
      const double bk = b[k];
      const double* r = L_.data() + k * n;
      for (int i = 0; i < k; ++i) b[i] -= r[i] * bk;
    }
    if (kN > 0) std::copy(local, local + n, out);
  }

  int n_ = 0;
  std::vector<double> L_;     ///< L, strictly below the diagonal (row-major)
  std::vector<double> W_;     ///< L D strictly below the diagonal; Lᵀ strictly above it
  std::vector<double> dinv_;  ///< 1 / d_j
};

/// LU factorisation with partial pivoting of a small general matrix, P A = L U, and its solve
/// (Golub and Van Loan, Alg. 3.4.1), for the Rosenbrock–W stage matrix. Hand-written for the same
/// reason as SmallLdlt: at n ≤ 7 Eigen's dynamic-size PartialPivLU and its triangular-solve kernels
/// were a tenth of the paper case's simulation. A zero pivot gives NaN, as in SmallLdlt.
class SmallLu {
 public:
  /// Factors the row-major n × n matrix A (copied).
  void compute(const double* A, int n) {
    n_ = n;
    lu_.assign(A, A + static_cast<std::size_t>(n) * n);
    piv_.resize(n);
    with_joint_count(n, [&](auto fixed) { factor<decltype(fixed)::value>(); });
  }
  /// b ← A⁻¹ b.
  void solve(double* b) const {
    with_joint_count(n_, [&](auto fixed) { substitute<decltype(fixed)::value>(b); });
  }

 private:
  // over a compile-time joint count, as SmallLdlt's
  template <int kN>
  void factor() {
    const int n = kN > 0 ? kN : n_;
    double* a = lu_.data();
    for (int j = 0; j < n; ++j) {
      int p = j;
      for (int i = j + 1; i < n; ++i)
        if (std::fabs(a[i * n + j]) > std::fabs(a[p * n + j])) p = i;
      piv_[j] = p;
      if (p != j)
        for (int c = 0; c < n; ++c) std::swap(a[j * n + c], a[p * n + c]);
      const double d = a[j * n + j];
      const double di = d != 0 ? 1.0 / d : std::numeric_limits<double>::quiet_NaN();
      for (int i = j + 1; i < n; ++i) {
        const double l = a[i * n + j] * di;
        a[i * n + j] = l;
        for (int c = j + 1; c < n; ++c) a[i * n + c] -= l * a[j * n + c];
      }
    }
  }
  template <int kN>
  void substitute(double* b) const {
    const int n = kN > 0 ? kN : n_;
    const double* a = lu_.data();
    for (int j = 0; j < n; ++j)
      if (piv_[j] != j) std::swap(b[j], b[piv_[j]]);
    for (int i = 1; i < n; ++i) {
      double s = b[i];
      for (int c = 0; c < i; ++c) s -= a[i * n + c] * b[c];
      b[i] = s;
    }
    for (int i = n - 1; i >= 0; --i) {
      double s = b[i];
      for (int c = i + 1; c < n; ++c) s -= a[i * n + c] * b[c];
      b[i] = s / a[i * n + i];
    }
  }

  int n_ = 0;
  std::vector<double> lu_;  ///< L (unit, strictly below the diagonal) and U, row-major
  std::vector<int> piv_;    ///< row j was swapped with row piv_[j]
};

/// body(m, i, k) for every bank entry m = k·n + i (k < N), with its joint i and oscillator k.
template <class Body>
void bank_each(int n, int N, const Body& body) {
  with_joint_count(n, [&](auto fixed) {
    const int J = decltype(fixed)::value > 0 ? decltype(fixed)::value : n;
    for (int k = 0; k < N; ++k)
      for (int i = 0; i < J; ++i) body(k * J + i, i, k);
  });
}

/// out[i] += Σ_k term(k·n + i, k) for each joint i < n, each joint's sum in a register.
template <class Term>
void bank_sum(int n, int N, double* out, const Term& term) {
  with_joint_count(n, [&](auto fixed) {
    constexpr int J = decltype(fixed)::value;
    if constexpr (J > 0) {
      double acc[J];
      for (int i = 0; i < J; ++i) acc[i] = out[i];
      for (int k = 0; k < N; ++k)
        for (int i = 0; i < J; ++i) acc[i] += term(k * J + i, k);
      for (int i = 0; i < J; ++i) out[i] = acc[i];
    } else {
      for (int k = 0; k < N; ++k)
        for (int i = 0; i < n; ++i) out[i] += term(k * n + i, k);
    }
  });
}

/// Every |x_i| ≤ limit (false for NaN and ±∞). One pass without early exit or branches, which the
/// compiler vectorises: it runs on every step.
bool within_limit(const std::vector<double>& x, double limit) {
  // the largest |x_i| and a NaN flag, each a reduction the compiler keeps in vector registers
  double top = 0;
  bool nan = false;
  for (double v : x) {
    top = std::max(top, std::fabs(v));
    nan |= v != v;
  }
  return !nan && top <= limit;
}

/// The oscillator bank's free motion over a step, which the Rosenbrock–W stepper takes exactly.
///
/// Over a step from t0 the bank's state x_b = [z; ż] of (12) splits as
///     x_b(t0 + τ) = e^{τA} x_b(t0) + σ(τ),   A: z' = ż, ż' = −k²ω² z (the bank's own block),
/// so that σ(0) = 0 and σ' = Aσ + B w (w = q̃̇ + αq̃): the bank's own equation, started from rest.
/// The stepper integrates (robot, σ), whose Jacobian is the original system's (W serves
/// unchanged), and adds the free rotation e^{τA}x_b(t0) in closed form: the oscillators' phase
/// no longer costs steps (with the bank in the error norm as it stood, ż of harmonics 11 and 12
/// set 58 % of the paper case's steps). Unlike a Lawson frame e^{−Aτ} rotating the whole bank
/// (tried: it took more steps), σ stays in physical coordinates and obeys the bank's own
/// equation, so the right-hand side of (robot, σ) is the original one evaluated on σ, except
/// that the law's memory Σ Qk ż_k also takes the free part Σ Qk ż_k,free(τ)
/// (ClosedLoopRhs::set_shift).
class FreeBank {
 public:
  /// Q: the oscillator gains in the bank's layout [k·n + i] (n·N entries).
  FreeBank(int n, int N, double omega, const std::vector<double>& Q)
      : n_(n), N_(N), nN_(n * N), omega_(omega), xb0_(2 * n * N), xb0_acc_(2 * n * N), qzd0_(n * N), qwz0_(n * N),
        om_(N), inv_om_(N), abs_q_(n * N), joint_peak_(n) {
    for (int k = 0; k < N; ++k) {
      om_[k] = (k + 1) * omega;
      inv_om_[k] = 1 / om_[k];
    }
    for (int m = 0; m < nN_; ++m) abs_q_[m] = std::fabs(Q[m]);
    for (Slot& s : slots_) {
      s.c.resize(N);
      s.s.resize(N);
    }
  }
  bool active() const { return N_ > 0; }
  int begin() const { return 3 * n_; }  ///< the bank's first state index
  /// A step (attempt) from t0 with the full state X0.
  void start(double t0, const double* X0) {
    t0_ = t0;
    q_ = nullptr;  // free_memory's products are of the new start
    std::copy(X0 + 3 * n_, X0 + 3 * n_ + 2 * nN_, xb0_.begin());
  }
  /// The attempt just started was accepted with step h: the interpolant's context.
  void accept(double h) {
    t0_acc_ = t0_;
    h_acc_ = h;
    xb0_acc_ = xb0_;
  }
  /// X = Y on the robot, Y + e^{τA}x_b(t0) on the bank (τ = t − t0); X may be Y.
  void to_full(double t, const double* Y, double* X) { add_free(t - t0_, xb0_, Y, X); }
  /// d += d/dτ e^{τA}x_b(t0) = (ż_free, −k²ω² z_free) on the bank: the full state's rate from σ's.
  void to_full_rate(double t, double* d) {
    double* __restrict dz = d + 3 * n_;
    double* __restrict dzd = dz + nN_;
    each_free(trig(t - t0_), xb0_, [&](int m, int k, const Free& f) {
      dz[m] += f.zd;
      dzd[m] -= om_[k] * om_[k] * f.z;
    });
  }
  /// σ's rate at the step's start from the full one: d −= A x_b(t0) on the bank.
  void to_shifted_start_rate(double* d) const {
    const double* z0 = xb0_.data();
    const double* zd0 = z0 + nN_;
    bank_each(n_, N_, [&](int m, int, int k) {
      d[3 * n_ + m] -= zd0[m];
      d[3 * n_ + nN_ + m] += om_[k] * om_[k] * z0[m];
    });
  }
  /// The free part of the memory, Σ_k Q_k,i ż_k,i,free(τ) = Σ_k (Q ż(t0))_k,i cos kωτ −
  /// (Q kω z(t0))_k,i sin kωτ, into out (n); Q in the bank's layout, the products formed once a step.
  void free_memory(double t, const double* Q, double* out) {
    if (q_ != Q) {
      q_ = Q;
      const double* z0 = xb0_.data();
      const double* zd0 = z0 + nN_;
      bank_each(n_, N_, [&](int m, int, int k) {
        qzd0_[m] = Q[m] * zd0[m];
        qwz0_[m] = Q[m] * om_[k] * z0[m];
      });
    }
    const Slot& c = trig(t - t0_);
    std::fill(out, out + n_, 0.0);
    const double* a = qzd0_.data();
    const double* b = qwz0_.data();
    const double* cc = c.c.data();
    const double* ss = c.s.data();
    bank_sum(n_, N_, out, [&](int m, int k) { return a[m] * cc[k] - b[m] * ss[k]; });
  }
  /// The accepted step's interpolant at θ, from σ's: out += e^{θhA}x_b(t0) on the bank.
  void dense_to_full(double theta, double* out) { add_free(theta * h_acc_, xb0_acc_, out, out); }
  double dense_component(double theta, int i, double shifted) {
    if (i < 3 * n_ || i >= 3 * n_ + 2 * nN_) return shifted;
    const int m = (i - 3 * n_) % nN_;
    const Free f = free_at(trig(theta * h_acc_), xb0_acc_, m, m / n_);
    return shifted + (i >= 3 * n_ + nN_ ? f.zd : f.z);
  }
  /// The magnitudes rtol refers to on the bank. An oscillator's own is its amplitude
  /// a = √(ż² + k²ω²z²) (over kω for z), the larger at the two ends of the step (the full state:
  /// x_b(t0) and e^{hA}x_b(t0) + σ(h), whose free part has x_b(t0)'s amplitude): the amplitude is
  /// what the free motion keeps, where the instantaneous values pass through zero twice a cycle.
  /// An oscillator acts on the loop only through its joint's memory y2_i = KI z0_i + Σ_k Q_k,i ż_k,i
  /// (11), so its ż is measured against at least the largest term of that sum over its Q:
  ///     scale(ż_k,i) = max(a_k,i, max_j |Q_j,i| a_j,i / |Q_k,i|),
  /// rtol relative to the memory, as q and q̇ are relative to at least the reference's peaks. Its own
  /// amplitude alone held the harmonics the tracking error hardly contains (a of 12ω a small
  /// fraction of 1ω's on the paper case) to errors far below what moves y2: they set 87 % of the
  /// paper case's steps, 10335 against 5997 at 3.3e-8 and 2.0e-7 rad.
  void bank_scale(double h, const double* y1, double* sc) {
    const double* sz = y1 + 3 * n_;
    const double* szd = sz + nN_;
    double* azd = sc + 3 * n_ + nN_;
    std::fill(joint_peak_.begin(), joint_peak_.end(), 0.0);
    each_free(trig(h), xb0_, [&](int m, int k, const Free& f) {
      const double w = om_[k], z0 = xb0_[m], zd0 = xb0_[nN_ + m];
      const double z1 = f.z + sz[m], zd1 = f.zd + szd[m];
      const double a0 = zd0 * zd0 + w * w * z0 * z0, a1 = zd1 * zd1 + w * w * z1 * z1;
      const double a = std::sqrt(std::max(a0, a1));
      azd[m] = a;
      const int i = m - k * n_;
      joint_peak_[i] = std::max(joint_peak_[i], abs_q_[m] * a);
    });
    bank_each(n_, N_, [&](int m, int i, int k) {
      // a gain of 0 leaves the oscillator out of y2 (and undriven): its own amplitude
      const double a = abs_q_[m] > 0 ? std::max(azd[m], joint_peak_[i] / abs_q_[m]) : azd[m];
      azd[m] = a;
      sc[3 * n_ + m] = a * inv_om_[k];
    });
  }

 private:
  struct Slot {
    double tau = std::numeric_limits<double>::quiet_NaN();
    std::vector<double> c, s;  ///< cos, sin of kωτ, k = 1..N
  };
  /// An oscillator's free motion τ after the start: z_free, ż_free.
  struct Free {
    double z, zd;
  };
  /// The free motion of bank entry m (oscillator k) from xb0: z(t0) cos kωτ + ż(t0) sin kωτ / kω and
  /// ż(t0) cos kωτ − kω z(t0) sin kωτ. The one place the rotation e^{τA} is written.
  Free free_at(const Slot& c, const std::vector<double>& xb0, int m, int k) const {
    const double cm = c.c[k], sm = c.s[k], z0 = xb0[m], zd0 = xb0[nN_ + m];
    return {z0 * cm + zd0 * sm * inv_om_[k], zd0 * cm - z0 * om_[k] * sm};
  }
  /// body(m, k, free) over the bank, oscillator by oscillator.
  template <class Body>
  void each_free(const Slot& c, const std::vector<double>& xb0, const Body& body) const {
    bank_each(n_, N_, [&](int m, int, int k) { body(m, k, free_at(c, xb0, m, k)); });
  }
  /// cos and sin of kωτ for every k: one sincos and the angle-addition recurrence (rounding
  /// grows as k·u: below 1e-13 for N ≤ 1000). The stages' few instants are kept.
  const Slot& trig(double tau) {
    for (const Slot& s : slots_)
      if (s.tau == tau) return s;
    Slot& s = slots_[next_];
    next_ = (next_ + 1) % kSlots;
    const double c1 = std::cos(omega_ * tau), s1 = std::sin(omega_ * tau);
    double c = c1, sn = s1;
    for (int k = 0; k < N_; ++k) {
      s.c[k] = c;
      s.s[k] = sn;
      const double cn = c * c1 - sn * s1;
      sn = sn * c1 + c * s1;
      c = cn;
    }
    s.tau = tau;
    return s;
  }
  void add_free(double tau, const std::vector<double>& xb0, const double* Y, double* X) {
    if (X != Y) std::copy(Y, Y + 3 * n_, X);
    const double* yz = Y + 3 * n_;
    const double* yzd = yz + nN_;
    double* xz = X + 3 * n_;
    double* xzd = xz + nN_;
    each_free(trig(tau), xb0, [&](int m, int, const Free& f) {
      xz[m] = yz[m] + f.z;
      xzd[m] = yzd[m] + f.zd;
    });
  }
  static constexpr int kSlots = 6;
  int n_, N_, nN_;
  double omega_;
  double t0_ = 0, t0_acc_ = 0, h_acc_ = 0;
  std::vector<double> xb0_, xb0_acc_;
  const double* q_ = nullptr;        ///< the Q of qzd0_, qwz0_ (null: not formed for this start)
  std::vector<double> qzd0_, qwz0_;  ///< Q ż(t0) and Q kω z(t0), entry by entry
  std::vector<double> om_, inv_om_;  ///< kω (k = 1..N) and its reciprocal, by oscillator
  std::vector<double> abs_q_;        ///< |Q_k,i| in the bank's layout
  std::vector<double> joint_peak_;   ///< max_k |Q_k,i| a_k,i per joint (bank_scale's scratch)
  Slot slots_[kSlots];
  int next_ = 0;
};

/// The closed-loop right-hand side. State x = [q, q̇, z0, z_1..z_N, ż_1..ż_N] (each n long).
class ClosedLoopRhs {
 public:
  ClosedLoopRhs(const ClosedLoop& loop, const SimulationOptions& o)
      : L_(loop), o_(o), n_(loop.plant_model.n), sampled_(o.control_rate > 0),
        N_(o.controller == ControllerKind::RC && !sampled_ ? loop.gains.N : 0), plant_(n_), ctrl_(n_), M_(n_, n_),
        tau_(n_), qref_(n_), vref_(n_), aref_(n_), e_(n_), ed_(n_), edd_(n_), u_(n_), memory_(n_, 0.0),
        held_(n_, 0.0), held_memory_(n_, 0.0), mode_(n_, 1), required_(n_, 0.0) {
    if (o.friction == FrictionMode::Compensated && o.controller != ControllerKind::CT)
      throw InputError("", "--friction", "friction compensation is part of computed torque (--controller ct)");
    compensated_ = o.friction == FrictionMode::Compensated;
    Fv_ = o.friction == FrictionMode::Off ? std::vector<double>(n_, 0.0) : o.Fv;
    Fc_ = o.friction == FrictionMode::Off ? std::vector<double>(n_, 0.0) : o.Fc;
    plant_model_ = loop.plant_model;
    Qf_.resize(n_ * N_);
    kw2f_.resize(n_ * N_);
    for (int k = 0; k < N_; ++k)
      for (int i = 0; i < n_; ++i) {
        Qf_[k * n_ + i] = loop.gains.Q[k][i];
        const double kw = (k + 1) * loop.reference.omega;
        kw2f_[k * n_ + i] = kw * kw;
      }
    for (auto* v : {&w_inv_s_, &w_gkw2_, &w_gQ_, &w_rQ_, &w_rQk_}) v->resize(n_ * N_);
    free_memory_.resize(n_);
    for (auto* v : {&w_s_, &w_w_, &w2_, &w_rhs_}) v->resize(n_);
    if (!o.gravity) plant_model_.gravity = {0, 0, 0};
  }

  int dim() const { return 3 * n_ + 2 * n_ * N_; }
  /// While a Rosenbrock–W step integrates the bank's forced part σ (FreeBank), the law's memory
  /// takes the free part too: Σ Qk ż_k = Σ Qk (σ_ζk + ż_k,free(τ)). nullptr: the state is the full one.
  void set_shift(FreeBank* b) { shift_ = b; }
  /// The number of oscillators in the state (the continuous RC's bank, else 0).
  int bank_size() const { return N_; }
  /// Their gains Q_k,i in the bank's layout [k·n + i].
  const std::vector<double>& bank_gains() const { return Qf_; }
  double omega() const { return L_.reference.omega; }
  const Reference& reference() const { return L_.reference; }
  int n() const { return n_; }
  std::vector<int>& modes() { return mode_; }
  /// Event-driven Coulomb friction (modes, sticking) is in force: exact sign, and not cancelled
  /// by a compensating controller.
  bool exact_coulomb() const { return o_.friction_smoothing <= 0 && !compensated_; }
  const std::vector<double>& Fc() const { return Fc_; }

  /// The control torque u(t, x) (before saturation) into u_: the continuous law, or under a
  /// sampled controller the torque held since the last sample (set_held).
  const std::vector<double>& control(double t, const double* x) {
    if (sampled_) {
      reference_at(t);
      u_ = held_;
      memory_ = held_memory_;
      return u_;
    }
    return law(t, x);
  }
  /// The law has a time derivative the peak search can use: the continuous RC or PID law.
  bool has_rate() const { return !sampled_ && (o_.controller == ControllerKind::RC || o_.controller == ControllerKind::PID); }
  /// u(t, x) into u and u̇ along ẋ = dx into udot (control_torque_rate), for has_rate().
  /// last_law: the last law() call was at (t, x), so u_ holds u (Stepper::end_law_calls).
  void control_and_rate(double t, const double* x, const double* dx, double* u, double* udot, bool last_law = false) {
    if (last_law) reference_at(t);
    const std::vector<double>& uu = last_law ? u_ : law(t, x);
    std::copy(uu.begin(), uu.end(), u);
    const int n = n_;
    for (int i = 0; i < n; ++i) {
      ed_[i] = x[n + i] - vref_[i];
      edd_[i] = dx[n + i] - aref_[i];
    }
    control_torque_rate(L_.gains, o_.controller == ControllerKind::RC ? Law::Repetitive : Law::PID, n, ed_.data(),
                        edd_.data(), dx + 2 * n, dx + 3 * n + n * N_, udot);
  }
  /// Sampled-data: the torque (and memory) to hold until the next sample.
  void set_held(const double* u, const double* memory) {
    std::copy(u, u + n_, held_.begin());
    if (memory) std::copy(memory, memory + n_, held_memory_.begin());
    else std::fill(held_memory_.begin(), held_memory_.end(), 0.0);
  }
  bool sampled() const { return sampled_; }
  /// The friction and injected disturbance torque d at (t, x) (the last evaluation's modes).
  double disturbance(int i, double t, const double* x) const {
    const double qd = x[n_ + i];
    double d = -Fv_[i] * qd;
    if (!exact_coulomb() || mode_[i] != 0) d -= Fc_[i] * friction_sign(i, qd);
    else d += required_[i];
    for (const DisturbanceTerm& w : o_.disturbance)
      if (w.joint == i) d += w.at(t, L_.reference.omega);
    return d;
  }

  /// q_d, q̇_d, q̈_d at t into qref_, vref_, aref_ (kept: a step evaluates the same instants
  /// several times, for its stages, W, the peak search and the samples).
  void reference_at(double t) {
    if (t == ref_t_) return;
    // two instants kept: a step's start and end alternate with its stages
    RefSlot* hit = nullptr;
    for (RefSlot& r : ref_slots_)
      if (r.t == t) hit = &r;
    if (!hit) {
      hit = &ref_slots_[ref_next_];
      ref_next_ = 1 - ref_next_;
      hit->q.resize(n_);
      hit->v.resize(n_);
      hit->a.resize(n_);
      L_.reference.eval(t, hit->q.data(), hit->v.data(), hit->a.data());
      hit->t = t;
    }
    std::copy(hit->q.begin(), hit->q.end(), qref_.begin());
    std::copy(hit->v.begin(), hit->v.end(), vref_.begin());
    std::copy(hit->a.begin(), hit->a.end(), aref_.begin());
    ref_t_ = t;
  }

  /// The continuous law at (t, x) into u_.
  /// How many times law() has run: a caller that saw the count after a law call at (t, x) knows
  /// u_ is still u(t, x) while it is unchanged.
  long law_calls() const { return law_calls_; }

  const std::vector<double>& law(double t, const double* x) {
    ++law_calls_;
    const int n = n_;
    const double* q = x;
    const double* qd = x + n;
    const double* z0 = x + 2 * n;
    const double* zd = x + 3 * n + n * N_;
    reference_at(t);
    const Gains& g = L_.gains;
    switch (o_.controller) {
      case ControllerKind::None: std::fill(u_.begin(), u_.end(), 0.0); break;
      case ControllerKind::RC:
      case ControllerKind::PID:
        for (int i = 0; i < n; ++i) {
          e_[i] = q[i] - qref_[i];
          ed_[i] = qd[i] - vref_[i];
        }
        control_torque(g, o_.controller == ControllerKind::RC ? Law::Repetitive : Law::PID, n, e_.data(), ed_.data(), z0, zd,
                       u_.data(), memory_.data());
        if (shift_) {
          // u is affine in the memory y2 (11): u(full) = u(σ) − y2,free
          shift_->free_memory(t, Qf_.data(), free_memory_.data());
          for (int i = 0; i < n; ++i) {
            u_[i] -= free_memory_[i];
            memory_[i] += free_memory_[i];
          }
        }
        break;
      case ControllerKind::CT: {
        // u = M(q)(q̈_d − Kd q̃̇ − Kp q̃) + C(q, q̇)q̇ + g(q) on the controller's model
        const CtGains& c = *L_.ct_gains;
        std::vector<double>& v = tau_;
        for (int i = 0; i < n; ++i) v[i] = aref_[i] - c.Kd[i] * (qd[i] - vref_[i]) - c.Kp[i] * (q[i] - qref_[i]);
        update_orientations(L_.controller_model, ctrl_, q);
        const auto& Mc = crba_oriented(L_.controller_model, ctrl_);
        const auto& h = rnea_oriented(L_.controller_model, ctrl_, qd, static_cast<const double*>(nullptr), true);
        for (int i = 0; i < n; ++i) {
          double s = h[i];
          for (int j = 0; j < n; ++j) s += Mc[i * n + j] * v[j];
          if (o_.friction == FrictionMode::Compensated) s += Fv_[i] * qd[i] + Fc_[i] * friction_sign(i, qd[i]);
          u_[i] = s;
        }
        break;
      }
    }
    return u_;
  }

  /// sign(q̇_i) as the friction law sees it: the frozen mode, or tanh(q̇/ε). Under computed
  /// torque with compensation, the controller applies the plant's own friction law with the
  /// opposite sign (the paper's Fig. 3a): the two cancel identically, static part included, so
  /// no joint ever sticks and the plain sign is used on both sides.
  double friction_sign(int i, double v) const {
    if (o_.friction_smoothing > 0) return std::tanh(v / o_.friction_smoothing);
    if (compensated_) return v > 0 ? 1.0 : (v < 0 ? -1.0 : 0.0);
    return static_cast<double>(mode_[i]);
  }

  /// Applied torque: u, clipped at the limits when saturating.
  double applied(int i, double u) const {
    if (!o_.saturate) return u;
    const double lim = L_.torque_limits[i];
    return std::max(-lim, std::min(lim, u));
  }

  void operator()(double t, const double* x, double* dx) {
    const int n = n_;
    const double* q = x;
    const double* qd = x + n;
    const double* z = x + 3 * n;
    const double* zd = x + 3 * n + n * N_;
    const std::vector<double>& u = control(t, x);
    // generalised force u + d − (C q̇ + g), with the Coulomb part of slipping joints
    update_orientations(plant_model_, plant_, q);
    const auto& h = rnea_oriented(plant_model_, plant_, qd, static_cast<const double*>(nullptr), true);
    const auto& M = crba_oriented(plant_model_, plant_);
    for (int i = 0; i < n; ++i) {
      double d = -Fv_[i] * qd[i];
      if (!exact_coulomb() || mode_[i] != 0) d -= Fc_[i] * friction_sign(i, qd[i]);
      for (const DisturbanceTerm& w : o_.disturbance)
        if (w.joint == i) d += w.at(t, L_.reference.omega);
      tau_[i] = applied(i, u[i]) + d - h[i];
    }
    std::copy(M.begin(), M.end(), M_.data());  // symmetric: its row-major entries are its column-major ones
    M_q_.assign(q, q + n);
    chol_.compute(M.data(), n);
    if (exact_coulomb()) hold_stuck_joints();
    std::copy(tau_.begin(), tau_.end(), dx + n);
    chol_.solve(dx + n);
    for (int i = 0; i < n; ++i) dx[i] = qd[i];
    // (13) ż0 = q̃̇ + αq̃ and (12) z̈_k = −k²ω² z_k + Q_k(q̃̇ + αq̃), over the bank's contiguous
    // [k·n + i] layout
    const double a = L_.gains.alpha;
    const bool bank = !sampled_ && (o_.controller == ControllerKind::RC || o_.controller == ControllerKind::PID);
    for (int i = 0; i < n; ++i) {
      w2_[i] = (qd[i] - vref_[i]) + a * (q[i] - qref_[i]);
      dx[2 * n + i] = bank ? w2_[i] : 0.0;
    }
    const int nN = n * N_;
    std::copy(zd, zd + nN, dx + 3 * n);
    // (12) over the bank, the joint loop instantiated for the arm (bank_each)
    double* __restrict zdd = dx + 3 * n + nN;
    const double* w2 = w2_.data();
    const double* kw2 = kw2f_.data();
    const double* Qf = Qf_.data();
    bank_each(n, N_, [&](int m, int i, int) { zdd[m] = -kw2[m] * z[m] + Qf[m] * w2[i]; });
  }

  /// The point of the Rosenbrock–W matrix W ≈ ∂f/∂x: the stiff linear part of the loop at (t, x).
  /// Velocity rows: q̈ ≈ −M⁻¹(D_q q + D_v q̇ + KI z0 + Σ Qk ż_k) with the plant's M(q) and
  ///   RC/PID: D_q = Kp, D_v = Kd + kD1(νW + Wq̃̇(Wq̃̇)ᵀ/ν) + Fv with ν = ‖S⁻¹q̃̇‖, W = S⁻² (the
  ///           exact derivative of the nonlinear damping kD1‖S⁻¹q̃̇‖S⁻²q̃̇, control_law.hpp);
  ///   CT:     D_q = M_c Kp', D_v = M_c Kd' (+ Fv unless compensated), on the controller's M_c;
  ///   none:   D_v = Fv.
  /// Joints saturated at the point keep only Fv; smoothed friction adds its slope Fc/ε·sech²(v/ε)
  /// at the velocity v = q̇ + h q̈ the step is predicted to end with (w_solve, per step size h; dx
  /// gives q̈ at the point). The z0 and oscillator rows, (12)–(13), are
  /// linear and exact. M's derivatives, C(q, q̇) and g(q) are left out: the W-method's order
  /// does not depend on W, only its stability does, and these are the non-stiff terms.
  void w_point(double t, const double* x, const double* dx) {
    const int n = n_;
    const double* q = x;
    const double* qd = x + n;
    // the torque only to find the joints saturated at the point; otherwise the reference suffices
    const std::vector<double>* u = nullptr;
    if (o_.saturate) u = &control(t, x);
    else reference_at(t);
    w_m_is_rhs_ = M_q_.size() == static_cast<std::size_t>(n) && std::equal(q, q + n, M_q_.begin());
    if (w_m_is_rhs_) {
      Wm_ = M_;  // the step's start is the last right-hand side's point (the previous step's end)
    } else {
      update_orientations(plant_model_, plant_, q);
      const auto& M = crba_oriented(plant_model_, plant_);
      Wm_.resize(n, n);
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) Wm_(i, j) = M[i * n + j];
    }
    Dq_.setZero(n, n);
    Dv_.setZero(n, n);
    const Gains& g = L_.gains;
    // under a sampled controller the held torque does not depend on the state within a step
    integrating_ = !sampled_ && (o_.controller == ControllerKind::RC || o_.controller == ControllerKind::PID);
    if (integrating_) {
      Eigen::VectorXd& ed = w_ed_;
      ed.resize(n);
      for (int i = 0; i < n; ++i) ed[i] = qd[i] - vref_[i];
      // ∂/∂q̃̇ of kD1‖S⁻¹q̃̇‖S⁻²q̃̇ = kD1(ν S⁻² + (S⁻²q̃̇)(S⁻²q̃̇)ᵀ/ν)
      const double kd1 = o_.controller == ControllerKind::RC ? g.kD1 : 0.0, nrm = damping_norm(g, n, ed.data());
      for (int i = 0; i < n; ++i) {
        Dq_(i, i) = g.Kp[i];
        Dv_(i, i) = g.Kd[i] + kd1 * nrm * damping_weight(g, i);
        ed[i] *= damping_weight(g, i);
      }
      if (nrm > 0) Dv_ += (kd1 / nrm) * ed * ed.transpose();
    } else if (!sampled_ && o_.controller == ControllerKind::CT) {
      const CtGains& c = *L_.ct_gains;
      update_orientations(L_.controller_model, ctrl_, q);
      const auto& Mc = crba_oriented(L_.controller_model, ctrl_);
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
          Dq_(i, j) = Mc[i * n + j] * c.Kp[j];
          Dv_(i, j) = Mc[i * n + j] * c.Kd[j];
        }
    }
    // A stuck joint's velocity row is exactly zero (friction holds q̈_s = 0) and the free joints
    // then move with their own block M_FF: decouple it in W.
    w_stuck_.clear();
    if (exact_coulomb())
      for (int i = 0; i < n; ++i)
        if (mode_[i] == 0) w_stuck_.push_back(i);
    for (int s : w_stuck_) {
      Wm_.row(s).setZero();
      Wm_.col(s).setZero();
      Wm_(s, s) = 1;
    }
    for (int i = 0; i < n; ++i) {
      if (u && std::fabs((*u)[i]) > L_.torque_limits[i]) {
        Dq_.row(i).setZero();
        Dv_.row(i).setZero();
      }
    }
    // ∂u/∂t at the point, before Fv joins D_v (w_time_derivative)
    with_rate_ = integrating_ || (!sampled_ && o_.controller == ControllerKind::CT);
    if (with_rate_) {
      w_ut_.resize(n);
      for (int i = 0; i < n; ++i) {
        double s = 0;
        for (int j = 0; j < n; ++j) s += Dq_(i, j) * vref_[j] + Dv_(i, j) * aref_[j];
        w_ut_[i] = s;
      }
      for (int s : w_stuck_) w_ut_[s] = 0;
      w_wt_.resize(n);  // ∂w/∂t of the oscillators' input w = q̃̇ + αq̃
      const double a = integrating_ ? L_.gains.alpha : 0.0;
      for (int i = 0; i < n; ++i) w_wt_[i] = -(aref_[i] + a * vref_[i]);
      // M's factor from that right-hand side serves while no joint is decoupled
      if (w_m_is_rhs_ && w_stuck_.empty()) {
        chol_.solve(w_ut_.data());
      } else {
        w_ldlt_.compute(Wm_.data(), n);
        w_ldlt_.solve(w_ut_.data());
      }
    }
    if (!compensated_)
      for (int i = 0; i < n; ++i) Dv_(i, i) += Fv_[i];
    if (smoothed_slope()) {
      w_qd_.assign(qd, qd + n);
      w_qdd_.assign(dx + n, dx + 2 * n);
    }
    w_g_ = -1;  // factor on the next solve
  }

  /// ∂f/∂t at W's point, its part through the loop's stiff linear terms (W's column for t,
  /// rosenbrock.hpp): at a fixed state the reference moves q̃ by −q̇_d and q̃̇ by −q̈_d, so
  ///   velocity rows  M⁻¹(D_q q̇_d + D_v q̈_d)   (∂u/∂t, with D_v without Fv; zero on saturated and
  ///                                             stuck joints, as in W),
  ///   z0 rows        −(q̈_d + α q̇_d)   and  ż_k rows −Q_k(q̈_d + α q̇_d)   ((12)–(13), exact),
  ///   q and z_k rows 0.
  /// Left out, as W leaves out the non-stiff terms: computed torque's M_c q⃛_d, disturbances, and
  /// the free memory's rotation under the shift (FreeBank). False when the loop has no such terms.
  ///
  /// Why (paper case, each step redone from its start by RK4 at h/64 to measure its true local
  /// error): without it the velocity loop's forcing Kd q̈_d + Kp q̇_d through M⁻¹ (stiff: Kd/M ≈
  /// 10³ s⁻¹) pulled the stages off the trajectory, where C(q, q̇)q̇ and above all the nonlinear
  /// damping kD1‖q̃̇‖q̃̇ were evaluated. The velocities' true local error was 1.1–1.4× the embedded
  /// estimate at the median and 2.3–6.2× at the 90th percentile, of one sign over many steps, and the
  /// integrator z0 and the bank summed it: 3.5e-6 rad at rtol 1e-6 with the bank out of the error
  /// norm (8.2e-7 with kD1 = 0). With it the ratio is 0.4–0.6 at the median, the 90th percentile
  /// of the true error 0.05–0.18 of the tolerance, and q within 3.3e-8 rad.
  bool w_time_derivative(double* ft) const {
    if (!with_rate_) return false;
    const int n = n_, nN = n * N_;
    std::fill(ft, ft + dim(), 0.0);
    for (int i = 0; i < n; ++i) ft[n + i] = w_ut_[i];
    if (integrating_) {
      const double* wt = w_wt_.data();
      for (int i = 0; i < n; ++i) ft[2 * n + i] = wt[i];
      double* __restrict fzd = ft + 3 * n + nN;
      const double* Qf = Qf_.data();
      bank_each(n, N_, [&](int m, int i, int) { fzd[m] = Qf[m] * wt[i]; });
    }
    return true;
  }

  /// W has the smoothed Coulomb law's slope (add_friction_slope): tanh friction, not cancelled by a
  /// compensating controller.
  bool smoothed_slope() const { return o_.friction_smoothing > 0 && !compensated_; }

  /// The smoothed Coulomb law's slope Fc/ε·sech²(v/ε) into the diagonal of A (n × n, row-major),
  /// times g: stiff near a reversal (Fc/ε = 5000 N·m·s on the paper arm at ε = 1e-3), and without
  /// it in W the steps there were set by stability. It is taken at the velocity the step of size
  /// h = g/γ is predicted to end with, v = q̇ + h q̈ from the point's derivative: a step that lands
  /// in the tanh's steep band then has its stiffness in W (as backward Euler's Jacobian is the new
  /// point's), and one that leaves it is not over-damped. On the paper case at ε = 1e-3 this took
  /// 18 % (RC: 22416 against 27467), 21 % (PID) and 20 % (CT) fewer step attempts than the slope
  /// at the step's start, at the same accuracy against Dormand–Prince (4.7e-7 rad); 7 % fewer on
  /// the Panda. Any W keeps the W-method's order; the choice only moves its stability and error
  /// constants.
  void add_friction_slope(double g, double* A) const {
    const int n = n_;
    const double eps = o_.friction_smoothing, h = g / RosenbrockW::kGamma;
    for (int i = 0; i < n; ++i) {
      const double th = std::tanh((w_qd_[i] + h * w_qdd_[i]) / eps);
      A[i * n + i] += g * Fc_[i] / eps * (1 - th * th);
    }
  }

  /// out = (I − gW)⁻¹ b for the point of w_point. The position, z0 and oscillator unknowns are
  /// eliminated joint by joint (x_q = b_q + g x_v, x_z0 = b_z0 + g w, x_ζk = (b_ζk − g k²ω² b_zk
  /// + g Qk w)/(1 + g²k²ω²), x_zk = b_zk + g x_ζk, with w = x_v + αx_q), leaving the n × n system
  ///   [M + gD_v + g²D_q + g²(1 + αg)(KI + Σ Qk²/(1 + g²k²ω²))] x_v
  ///       = M b_v − g D_q b_q − g KI (b_z0 + gα b_q) − g Σ Qk (b_ζk − g k²ω² b_zk)/(1 + g²k²ω²)
  ///         − g²α Σ Qk²/(1 + g²k²ω²) b_q.
  void w_solve(double g, const double* b, double* out) {
    const int n = n_, N = N_, nN = n * N;
    const double a = integrating_ ? L_.gains.alpha : 0.0;
    const double* bq = b;
    const double* bv = b + n;
    const double* bz0 = b + 2 * n;
    const double* bz = b + 3 * n;
    const double* bzd = b + 3 * n + nN;
    const double* Wm = Wm_.data();  // symmetric, or with its stuck rows and columns replaced by I
    const double* Dq = Dq_.data();
    if (g != w_g_) {
      // the bank's coefficients for this g, over its [k·n + i] layout: 1/(1 + g²k²ω²) = s_m, and
      // s_m·g k²ω², s_m·g Q_m, and for the reduction into the velocity system Q_m s_m, Q_m g k²ω² s_m
      for (int m = 0; m < nN; ++m) {
        const double inv = 1.0 / (1 + g * g * kw2f_[m]);
        w_inv_s_[m] = inv;
        w_gkw2_[m] = g * kw2f_[m] * inv;
        w_gQ_[m] = g * Qf_[m] * inv;
        w_rQ_[m] = Qf_[m] * inv;
        w_rQk_[m] = Qf_[m] * g * kw2f_[m] * inv;
      }
      sq_.assign(n, 0.0);
      w_A_.resize(static_cast<std::size_t>(n) * n);
      const double* Dv = Dv_.data();
      for (int r = 0; r < n * n; ++r) w_A_[r] = Wm[r] + g * Dv[r] + (g * g) * Dq[r];
      if (smoothed_slope()) add_friction_slope(g, w_A_.data());
      if (integrating_) {
        const double* Qf = Qf_.data();
        const double* rQ = w_rQ_.data();
        bank_sum(n, N, sq_.data(), [&](int m, int) { return Qf[m] * rQ[m]; });
        for (int i = 0; i < n; ++i) w_A_[i * n + i] += g * g * (1 + a * g) * (L_.gains.KI[i] + sq_[i]);
      }
      for (int s : w_stuck_) {
        std::fill(w_A_.begin() + s * n, w_A_.begin() + (s + 1) * n, 0.0);
        w_A_[s * n + s] = 1;
      }
      w_lu_.compute(w_A_.data(), n);
      w_g_ = g;
    }
    double* rhs = w_rhs_.data();
    for (int i = 0; i < n; ++i) {
      double sm = 0, sd = 0;
      for (int j = 0; j < n; ++j) {
        sm += Wm[i * n + j] * bv[j];
        sd += Dq[i * n + j] * bq[j];
      }
      rhs[i] = sm - g * sd;
    }
    if (integrating_) {
      double* ws = w_s_.data();
      for (int i = 0; i < n; ++i) ws[i] = L_.gains.KI[i] * (bz0[i] + g * a * bq[i]) + g * a * sq_[i] * bq[i];
      // Σ_k Qk (b_ζk − g k²ω² b_zk)/(1 + g²k²ω²), in one pass over the bank
      const double* rQ = w_rQ_.data();
      const double* rQk = w_rQk_.data();
      bank_sum(n, N, ws, [&](int m, int) { return rQ[m] * bzd[m] - rQk[m] * bz[m]; });
      for (int i = 0; i < n; ++i) rhs[i] -= g * ws[i];
    }
    for (int s : w_stuck_) rhs[s] = bv[s];
    w_lu_.solve(rhs);
    double* ww = w_w_.data();
    for (int i = 0; i < n; ++i) {
      const double xv = rhs[i];
      out[n + i] = xv;
      out[i] = bq[i] + g * xv;
      ww[i] = xv + a * out[i];
      out[2 * n + i] = integrating_ ? bz0[i] + g * ww[i] : bz0[i];
    }
    double* __restrict oz = out + 3 * n;
    double* __restrict ozd = out + 3 * n + nN;
    const double* inv_s = w_inv_s_.data();
    const double* gkw2 = w_gkw2_.data();
    const double* gQ = w_gQ_.data();
    bank_each(n, N, [&](int m, int i, int) {
      const double zd = inv_s[m] * bzd[m] - gkw2[m] * bz[m] + gQ[m] * ww[i];
      ozd[m] = zd;
      oz[m] = bz[m] + g * zd;
    });
  }

  /// Stuck joints S (mode 0): the friction f_S that keeps them at rest, (M⁻¹(τ + f))_S = 0 (exact;
  /// the step is cut where |f_i| reaches Fc_i, so it stays within [−Fc, Fc] on accepted steps).
  void hold_stuck_joints() {
    stuck_.clear();
    for (int i = 0; i < n_; ++i)
      if (mode_[i] == 0) stuck_.push_back(i);
    if (stuck_.empty()) return;
    const int s = static_cast<int>(stuck_.size());
    // (M⁻¹)_SS f = −(M⁻¹τ)_S, in buffers kept between calls (this runs at every right-hand side
    // while a joint sticks)
    if (hold_A_.rows() != s) {
      hold_A_.resize(s, s);
      hold_b_.resize(s);
    }
    hold_a_.assign(tau_.begin(), tau_.end());
    chol_.solve(hold_a_.data());
    for (int r = 0; r < s; ++r) {
      hold_col_.assign(n_, 0.0);
      hold_col_[stuck_[r]] = 1;
      chol_.solve(hold_col_.data());
      for (int c = 0; c < s; ++c) hold_A_(c, r) = hold_col_[stuck_[c]];
      hold_b_[r] = -hold_a_[stuck_[r]];
    }
    hold_ldlt_.compute(hold_A_);
    hold_f_ = hold_ldlt_.solve(hold_b_);
    for (int r = 0; r < s; ++r) {
      const int i = stuck_[r];
      // held exactly within a step: the step is cut where |f_i| reaches Fc_i (simulate's break-away
      // event), so the right-hand side stays smooth and the hold never exceeds Fc on an accepted step
      required_[i] = hold_f_[r];
      tau_[i] += hold_f_[r];
    }
  }

  /// The friction torque a stuck joint i would need (last evaluation).
  double required(int i) const { return required_[i]; }
  const std::vector<double>& required_all() const { return required_; }
  /// q_d, q̇_d at the time of the last control() call.
  const std::vector<double>& q_ref() const { return qref_; }
  const std::vector<double>& qd_ref() const { return vref_; }
  /// KI z0 + Σ Qk ż_k of the last control() call (0 outside RC and PID): the controller's memory.
  const std::vector<double>& memory() const { return memory_; }

 private:
  const ClosedLoop& L_;
  const SimulationOptions& o_;
  int n_;
  bool sampled_;
  int N_;
  bool compensated_ = false;
  Model plant_model_;
  Data plant_, ctrl_;
  Eigen::MatrixXd M_;
  std::vector<double> M_q_;  ///< the q at which M_ was last formed (w_point reuses it)
  SmallLdlt chol_;  ///< of the plant's M(q) at the last right-hand side
  Eigen::MatrixXd hold_A_;
  Eigen::VectorXd hold_b_, hold_f_;
  std::vector<double> hold_a_, hold_col_;
  Eigen::LDLT<Eigen::MatrixXd> hold_ldlt_;
  double ref_t_ = std::numeric_limits<double>::quiet_NaN();  ///< the time of qref_, vref_, aref_
  struct RefSlot {
    double t = std::numeric_limits<double>::quiet_NaN();
    std::vector<double> q, v, a;
  };
  RefSlot ref_slots_[2];
  int ref_next_ = 0;
  // Rosenbrock–W matrix: plant M, stiffness and damping at the point, its factor for g = w_g_
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  RowMajor Wm_, Dq_, Dv_;  ///< row-major: w_solve reads them as arrays
  Eigen::VectorXd w_ed_;
  std::vector<double> w_A_, w_rhs_;
  /// The bank's gains in its state layout [k·n + i]: Q_k,i and (kω)², and per g of W's factor
  /// 1/(1 + g²k²ω²), g k²ω², g Q_k,i.
  std::vector<double> Qf_, kw2f_, w_inv_s_, w_gkw2_, w_gQ_, w_rQ_, w_rQk_, w_s_, w_w_, w2_;
  FreeBank* shift_ = nullptr;
  long law_calls_ = 0;
  std::vector<double> free_memory_;
  SmallLu w_lu_;
  SmallLdlt w_ldlt_;          ///< of W's M (stuck joints decoupled), for w_time_derivative
  std::vector<double> w_ut_;  ///< M⁻¹ ∂u/∂t at W's point (w_time_derivative)
  std::vector<double> w_wt_;  ///< ∂w/∂t = −(q̈_d + αq̇_d) at W's point
  bool with_rate_ = false;
  bool w_m_is_rhs_ = false;   ///< W's M is M_ of the last right-hand side (chol_ factors it)
  std::vector<double> sq_;
  std::vector<int> w_stuck_;
  double w_g_ = -1;
  std::vector<double> w_qd_, w_qdd_;  ///< q̇ and q̈ at W's point (smoothed_slope())
  bool integrating_ = false;
  std::vector<double> Fv_, Fc_, tau_, qref_, vref_, aref_, e_, ed_, edd_, u_, memory_, held_, held_memory_;
  std::vector<int> mode_, stuck_;
  std::vector<double> required_;
};

/// max over a period of |q_d,i(t)| and of |q̇_d,i(t)|, on a grid of 256 instants, as [q; q̇] (2n long).
std::vector<double> reference_peaks(const Reference& r, int n) {
  std::vector<double> peak(2 * n, 0.0), q(n), qd(n);
  constexpr int kGrid = 256;
  for (int s = 0; s < kGrid; ++s) {
    r.eval(r.period() * s / kGrid, q.data(), qd.data(), static_cast<double*>(nullptr));
    for (int i = 0; i < n; ++i) {
      peak[i] = std::max(peak[i], std::fabs(q[i]));
      peak[n + i] = std::max(peak[n + i], std::fabs(qd[i]));
    }
  }
  return peak;
}

/// A step of the chosen integrator with an interpolant over it.
class Stepper {
 public:
  Stepper(ClosedLoopRhs& f, const SimulationOptions& o)
      : f_(f), o_(o), bank_(f.n(), o.integrator == Integrator::RosenbrockW ? f.bank_size() : 0, f.omega(), f.bank_gains()),
        dp_([&f](double t, const double* x, double* dx) { f(t, x, dx); }, f.dim(), o.rtol, o.atol),
        rw_([&f](double t, const double* x, double* dx) { f(t, x, dx); },
            WOperator{[&f](double t, const double* x, const double* dx) { f.w_point(t, x, dx); },
                      [&f](double g, const double* b, double* out) { f.w_solve(g, b, out); },
                      [&f](double* ft) { return f.w_time_derivative(ft); }},
            f.dim(), o.rtol, o.atol),
        robot_floor_(reference_peaks(f.reference(), f.n())) {
    // What rtol refers to, per component: q_i and q̇_i at least the reference's peak |q_d,i|,
    // |q̇_d,i| (pointwise max(|x0|, |x1|) alone turned the relative tolerance into atol at every
    // velocity reversal, 6 a period on the paper case, where the steps collapsed to 0.3 ms for
    // tens of steps: 21 % fewer steps at the same accuracy, 13192 to 10410 against 4.8e-7 and
    // 5.3e-7 rad (rtol 3e-6 without the floor: 10588 steps, 9.0e-7 rad)); the bank against its
    // oscillators' amplitudes (FreeBank::bank_scale); z0 pointwise.
    rw_.set_error_scale([this](const double* y0, const double* y1, double* sc) {
      const int robot = 2 * f_.n();
      for (int l = 0; l < robot; ++l) sc[l] = std::max({std::fabs(y0[l]), std::fabs(y1[l]), robot_floor_[l]});
      const int end = bank_.active() ? bank_.begin() : f_.dim();
      for (int l = robot; l < end; ++l) sc[l] = std::max(std::fabs(y0[l]), std::fabs(y1[l]));
      if (bank_.active()) bank_.bank_scale(attempt_h_, y1, sc);
    });
  }

  /// Attempts a step; on success x1, f1 hold the end state and derivative.
  bool step(double t, const std::vector<double>& x0, const std::vector<double>& f0, double h, std::vector<double>& x1,
            std::vector<double>& f1, double* h_next) {
    switch (o_.integrator) {
      case Integrator::Dopri5: return dp_.try_step(t, x0, f0, h, x1, f1, h_next);
      case Integrator::RosenbrockW: {
        // the step's last right-hand side is its end's, f(t + h, x1): its law call gave u there
        end_law_calls_ = -1;
        if (!bank_.active()) {
          const bool ok = rw_.try_step(t, x0, f0, h, x1, f1, h_next);
          if (ok) end_law_calls_ = f_.law_calls();
          return ok;
        }
        shift(t, x0, f0);
        attempt_h_ = h;
        const bool ok = rw_.try_step(t, y0_, dy0_, h, x1, f1, h_next);
        f_.set_shift(nullptr);
        if (!ok) return false;
        end_law_calls_ = f_.law_calls();
        bank_.to_full(t + h, x1.data(), x1.data());
        bank_.to_full_rate(t + h, f1.data());
        bank_.accept(h);
        return true;
      }
      case Integrator::RK4: break;
    }
    // f0 = f(t, x0) under the current friction modes (the simulator keeps it so across events)
    rk4_step_from([this](double tt, const double* x, double* dx) { f_(tt, x, dx); }, t, x0, f0, h, x1, scratch_);
    f1.resize(x1.size());
    f_(t + h, x1.data(), f1.data());
    rk4_interpolant_.set(h, x0, f0, x1, f1);
    *h_next = o_.dt;
    return within_limit(x1, std::numeric_limits<double>::max());  // finite
  }

  /// Component i of the state at t0 + θh on the accepted step.
  double at(double theta, int i) {
    switch (o_.integrator) {
      case Integrator::Dopri5: return dp_.dense(theta, i);
      case Integrator::RosenbrockW: return bank_.active() ? bank_.dense_component(theta, i, rw_.dense(theta, i)) : rw_.dense(theta, i);
      case Integrator::RK4: break;
    }
    return rk4_interpolant_.at(theta, i);
  }
  void at(double theta, double* out) {
    switch (o_.integrator) {
      case Integrator::Dopri5: return dp_.dense(theta, out);
      case Integrator::RosenbrockW:
        rw_.dense(theta, out);
        if (bank_.active()) bank_.dense_to_full(theta, out);
        return;
      case Integrator::RK4: break;
    }
    rk4_interpolant_.at(theta, out);
  }
  /// ClosedLoopRhs::law_calls() just after the last accepted step's end was evaluated (−1: unknown):
  /// while the count is the same, the law's u is that of the step's end.
  long end_law_calls() const { return end_law_calls_; }
  double initial_step(double t, const std::vector<double>& x, const std::vector<double>& dx, double h_max) {
    switch (o_.integrator) {
      case Integrator::Dopri5: return dp_.initial_step(t, x, dx, h_max);
      case Integrator::RosenbrockW: {
        if (!bank_.active()) return rw_.initial_step(t, x, dx, h_max);
        shift(t, x, dx);
        const double h0 = rw_.initial_step(t, y0_, dy0_, h_max);
        f_.set_shift(nullptr);
        return h0;
      }
      case Integrator::RK4: break;
    }
    return o_.dt;
  }

 private:
  /// The shifted start of a step from (t, x0) with derivative f0: the robot as it is, σ = 0 and
  /// σ' = f0 − A x_b(t); the right-hand side takes the bank's free part from here on.
  void shift(double t, const std::vector<double>& x0, const std::vector<double>& f0) {
    bank_.start(t, x0.data());
    y0_ = x0;
    std::fill(y0_.begin() + bank_.begin(), y0_.end(), 0.0);
    dy0_ = f0;
    bank_.to_shifted_start_rate(dy0_.data());
    f_.set_shift(&bank_);
  }

  ClosedLoopRhs& f_;
  const SimulationOptions& o_;
  FreeBank bank_;
  DormandPrince dp_;
  RosenbrockW rw_;
  HermiteStep rk4_interpolant_;
  std::vector<double> scratch_, y0_, dy0_;
  double attempt_h_ = 0;
  long end_law_calls_ = -1;
  /// The magnitudes rtol refers to for q and q̇ at least: the reference's peak |q_d,i| and |q̇_d,i|
  /// over a period ([q; q̇], 2n long).
  std::vector<double> robot_floor_;
};

}  // namespace

// Least-squares slope of ln(max error per period) against time, over the converging periods.
double fit_convergence_rate(const std::vector<PeriodMetrics>& p, double period) {
  if (p.size() < 3) return 0;
  const double final = p.back().max_error;
  std::size_t end = p.size();
  for (std::size_t k = 0; k < p.size(); ++k)
    if (p[k].max_error <= 2 * final) {
      end = std::max<std::size_t>(k + 1, 2);
      break;
    }
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  int m = 0;
  for (std::size_t k = 0; k < end; ++k) {
    if (!(p[k].max_error > 0)) continue;
    double x = (k + 0.5) * period, y = std::log(p[k].max_error);
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
    ++m;
  }
  if (m < 2) return 0;
  double slope = (m * sxy - sx * sy) / (m * sxx - sx * sx);
  return -slope;
}

void PeriodAccumulator::add(const double* e, const double* u, const std::vector<double>& torque_limits) {
  const long p = recorded_ / per_;
  if (static_cast<long>(acc_.size()) <= p) {
    acc_.emplace_back();
    acc_.back().max_per_joint.assign(n_, 0.0);
    acc_.back().rms_per_joint.assign(n_, 0.0);
  }
  PeriodMetrics& m = acc_[p];
  double e2 = 0;
  for (int i = 0; i < n_; ++i) {
    e2 += e[i] * e[i];
    m.max_per_joint[i] = std::max(m.max_per_joint[i], std::fabs(e[i]));
    m.rms_per_joint[i] += e[i] * e[i];
    if (std::fabs(u[i]) >= torque_limits[i]) ++at_limit_[i];
  }
  m.max_error = std::max(m.max_error, std::sqrt(e2));
  m.rms_error += e2;
  ++recorded_;
}

void PeriodAccumulator::finish(SimulationResult& r, double period) {
  const long full = recorded_ > 0 ? (recorded_ - 1) / per_ : 0;
  for (long p = 0; p < full; ++p) {
    PeriodMetrics& m = acc_[p];
    m.rms_error = std::sqrt(m.rms_error / per_);
    for (double& v : m.rms_per_joint) v = std::sqrt(v / per_);
    r.periods.push_back(std::move(m));
  }
  if (!r.periods.empty()) {
    r.final_period_max_error = r.periods.back().max_error;
    r.final_period_max_error_per_joint = r.periods.back().max_per_joint;
  }
  r.saturation_fraction.resize(n_);
  for (int i = 0; i < n_; ++i) r.saturation_fraction[i] = recorded_ == 0 ? 0.0 : double(at_limit_[i]) / recorded_;
  r.convergence_rate = fit_convergence_rate(r.periods, period);
}

std::vector<TorqueViolation> torque_violations(const SimulationResult& r, const std::vector<double>& limits, double margin) {
  std::vector<TorqueViolation> v;
  for (std::size_t i = 0; i < r.peak_torque.size(); ++i) {
    const double lim = (1 - margin) * limits[i];
    if (r.peak_torque[i] > lim) v.push_back({static_cast<int>(i), r.peak_torque_time[i], r.peak_torque[i], lim});
  }
  return v;
}

double max_position_difference(const SimulationResult& a, const SimulationResult& b) {
  if (a.q.size() != b.q.size()) return std::numeric_limits<double>::infinity();
  double d = 0;
  for (std::size_t s = 0; s < a.q.size(); ++s)
    for (std::size_t i = 0; i < a.q[s].size(); ++i) d = std::max(d, std::fabs(a.q[s][i] - b.q[s][i]));
  return d;
}

SimulationResult simulate(const ClosedLoop& loop, const Scenario& sc, const SimulationOptions& o) {
  const auto wall0 = std::chrono::steady_clock::now();
  SimulationResult r;
  if (o.controller == ControllerKind::CT && !loop.ct_gains)
    throw InputError("", "/ct_gains", "computed torque needs \"ct_gains\" in the case");
  ClosedLoopRhs f(loop, o);
  const int n = f.n(), dim = f.dim();
  const double t_end = sc.t_end > 0 ? sc.t_end : o.t_end;
  const double period = loop.reference.period();
  {
    auto g = [](double v) {
      std::ostringstream s;
      s << v;
      return s.str();
    };
    if (!(t_end > 0) || !std::isfinite(t_end)) throw InputError("", "t_end", "must be positive and finite");
    if (!(o.samples_per_period >= 1) || o.samples_per_period > kMaxSamples)
      throw InputError("", "samples_per_period", "must be between 1 and " + g(double(kMaxSamples)));
    const double samples = metric_samples(t_end, period, o.samples_per_period);
    if (samples > kMaxSamples)
      throw InputError("", "t_end", "t_end = " + g(t_end) + " s keeps " + g(samples) + " samples at " +
                                        std::to_string(o.samples_per_period) + " per period; at most " +
                                        g(double(kMaxSamples)) + ": shorten t_end or lower samples_per_period");
    const StepSchedule& sch = o.rk4_schedule;
    bool schedule_ok = sch.t.size() == sch.dt.size() && (sch.t.empty() || sch.t.front() == 0);
    for (std::size_t k = 0; schedule_ok && k < sch.t.size(); ++k)
      schedule_ok = sch.dt[k] > 0 && std::isfinite(sch.t[k]) && (k == 0 || sch.t[k] > sch.t[k - 1]);
    if (!schedule_ok)
      throw InputError("", "rk4_schedule", "needs as many steps as times, times increasing from 0 and positive steps");
    if (o.integrator == Integrator::RK4 && (!(o.dt > 0) || o.rk4_schedule.steps(t_end, o.dt) > double(o.max_steps)))
      throw InputError("", "dt", "RK4 with dt = " + g(o.dt) + " s needs " + g(o.rk4_schedule.steps(t_end, o.dt)) + " steps for t_end = " +
                                     g(t_end) + " s; at most " + g(double(o.max_steps)));
    if (o.control_rate > 0 && t_end * o.control_rate > double(o.max_steps))
      throw InputError("", "rate", "a controller at " + g(o.control_rate) + " Hz over " + g(t_end) + " s takes " +
                                       g(t_end * o.control_rate) + " samples; at most " + g(double(o.max_steps)));
  }
  std::vector<double> x(dim, 0.0), dx(dim), x1(dim), f1(dim), tmp(dim);
  for (int i = 0; i < n; ++i) {
    x[i] = sc.q0[i];
    x[n + i] = sc.qd0[i];
  }
  const bool bank = o.controller == ControllerKind::RC || o.controller == ControllerKind::PID;
  const int Nb = o.controller == ControllerKind::RC ? loop.gains.N : 0;
  const bool given_bank = !sc.z0.empty();
  if (given_bank && (static_cast<int>(sc.z0.size()) != n || sc.z.size() != sc.zd.size() ||
                     static_cast<int>(sc.z.size()) < Nb * n))
    throw InputError("", "/simulation/scenarios", "the oscillator states of scenario \"" + sc.name + "\" have the wrong size");
  if (given_bank && bank && !f.sampled()) {
    std::copy(sc.z0.begin(), sc.z0.end(), x.begin() + 2 * n);
    std::copy(sc.z.begin(), sc.z.begin() + Nb * n, x.begin() + 3 * n);
    std::copy(sc.zd.begin(), sc.zd.begin() + Nb * n, x.begin() + 3 * n + Nb * n);
  }
  // sampled-data: the controller at its rate, the torque held between samples
  const double T = f.sampled() ? 1 / o.control_rate : 0;
  std::optional<RepetitiveController> sampler;
  if (f.sampled() && bank) {
    ControllerOptions co;
    co.sample_time = T;
    co.law = o.controller == ControllerKind::RC ? Law::Repetitive : Law::PID;
    sampler.emplace(loop.gains, loop.reference, co);
    if (given_bank) sampler->reset(0.0, sc.z0.data(), sc.z.data(), sc.zd.data());
  }
  long sample_index = 0;
  auto take_sample = [&](double ts, const double* state) {
    if (sampler) {
      const double* u = sampler->update(state, state + n);
      f.set_held(u, sampler->memory().data());
    } else if (o.controller == ControllerKind::CT) {
      f.set_held(f.law(ts, state).data(), nullptr);
    } else {
      std::vector<double> zero(n, 0.0);
      f.set_held(zero.data(), nullptr);
    }
    ++sample_index;
  };
  if (f.sampled()) take_sample(0.0, x.data());
  // initial friction modes: the sign of q̇, or stuck when at rest and friction can hold it
  std::vector<int>& mode = f.modes();
  // At q̇_i = 0: stuck if the friction torque that holds the joint (q̈_i = 0) is within ±Fc;
  // otherwise it slips the way the rest of the torque pushes it, against the holding torque.
  // a joint released from rest slips against the torque that held it
  auto slip_against = [](double holding) { return holding > 0 ? -1 : 1; };
  auto settle_mode = [&](int i, double t, const std::vector<double>& state) {
    mode[i] = 0;
    f(t, state.data(), tmp.data());
    const double req = f.required(i);
    if (std::fabs(req) > f.Fc()[i]) mode[i] = slip_against(req);
  };
  for (int i = 0; i < n; ++i) {
    if (!f.exact_coulomb() || f.Fc()[i] == 0) {
      mode[i] = x[n + i] >= 0 ? 1 : -1;
      continue;
    }
    if (x[n + i] > 0) mode[i] = 1;
    else if (x[n + i] < 0) mode[i] = -1;
    else settle_mode(i, 0.0, x);
  }

  // metric grid
  const double ds = period / o.samples_per_period;
  long next_sample = 0;
  const long total_samples = static_cast<long>(std::floor(t_end / ds + 1e-9)) + 1;
  if (o.keep_samples) {
    for (auto* v : {&r.q, &r.q_ref, &r.error, &r.u, &r.error_rate, &r.u_memory, &r.disturbance}) {
      v->set_columns(n);
      v->reserve(total_samples);
    }
    r.t.reserve(total_samples);
  }
  r.peak_torque.assign(n, 0.0);
  r.peak_torque_time.assign(n, 0.0);
  r.peak_error.assign(n, std::vector<double>(n, 0.0));
  r.peak_error_rate = r.peak_error;
  r.peak_memory = r.peak_error;
  // Peak torques over a step [t, t + h] (the interpolant spans h_interp ≥ h): |u_i| at the ends
  // and three interior points; around the largest of them, successive parabolic interpolation on
  // the interpolant (within its two neighbouring cells) finds the maximum wherever the parabola
  // could beat the running peak (u is smooth within a step: friction modes are held, the
  // reference and the controller are smooth).
  // Peaks between print samples are found; the samples alone missed 0.9 N m on the paper case.
  std::vector<double> peak_state(dim);
  auto note_peak = [&](int i, double tp, double up, const double* state) {
    r.peak_torque[i] = up;
    r.peak_torque_time[i] = tp;
    const std::vector<double>& qref = f.q_ref();
    const std::vector<double>& vref = f.qd_ref();
    for (int k = 0; k < n; ++k) {
      r.peak_error[i][k] = state[k] - qref[k];
      r.peak_error_rate[i][k] = state[n + k] - vref[k];
    }
    r.peak_memory[i] = f.memory();
  };
  // per-period metrics accumulated sample by sample (period p holds samples p·per .. (p+1)·per − 1;
  // only complete periods are kept at the end)
  PeriodAccumulator periods(n, o.samples_per_period);
  std::vector<double> record_error(n), record_row(n);
  auto record = [&](double t, const double* state) {
    const std::vector<double>& u = f.control(t, state);  // also evaluates the reference at t
    const std::vector<double>& qref = f.q_ref();
    const std::vector<double>& vref = f.qd_ref();
    std::vector<double>& e = record_error;
    for (int i = 0; i < n; ++i) {
      e[i] = state[i] - qref[i];
      if (std::fabs(u[i]) > r.peak_torque[i]) note_peak(i, t, std::fabs(u[i]), state);
    }
    periods.add(e.data(), u.data(), loop.torque_limits);
    if (!o.keep_samples) return;
    r.t.push_back(t);
    r.q.push_back(state);
    r.q_ref.push_back(qref.data());
    r.error.push_back(e.data());
    r.u.push_back(u.data());
    for (int i = 0; i < n; ++i) record_row[i] = state[n + i] - vref[i];
    r.error_rate.push_back(record_row.data());
    r.u_memory.push_back(f.memory().data());
    if (f.exact_coulomb() && std::count(mode.begin(), mode.end(), 0) > 0) f(t, state, peak_state.data());  // stuck joints' friction
    for (int i = 0; i < n; ++i) record_row[i] = f.disturbance(i, t, state);
    r.disturbance.push_back(record_row.data());
  };

  Stepper stepper(f, o);
  std::vector<double> required_end(n), probe(dim), probe_dx(dim);
  constexpr int kScan = 4;
  std::array<std::vector<double>, kScan + 1> scan_u;
  // The grid's interior values are exact evaluations of u on the interpolant, or (`modelled`, on
  // a step without a friction event under the continuous RC/PID law) read off the cubic through
  // u and u̇ at the step's ends, which agrees with them to O(h⁴); either way a candidate maximum
  // is confirmed by exact evaluations, so a reported peak is always u at an interpolated state.
  std::vector<double> u_end(n), udot_start(n), udot_end(n);
  bool have_end_rate = false;  // u, u̇ at (end_rate_t, end_rate_x, end_rate_dx) are in scan_u[kScan], udot_end
  double end_rate_t = 0;
  std::vector<double> end_rate_x, end_rate_dx;
  auto scan_step = [&](double t0, double h, double h_interp, const double* x_start, const double* x_end,
                       const double* dx_start, const double* dx_end, bool modelled) {
    const double span = h / h_interp;
    if (modelled) {
      // u and u̇ at the start: the previous step's end values when it ended at this very state
      // and derivative (no event or sample changed them in between)
      const std::size_t bytes = sizeof(double) * dim;
      const bool reuse = have_end_rate && t0 == end_rate_t && std::memcmp(x_start, end_rate_x.data(), bytes) == 0 &&
                         std::memcmp(dx_start, end_rate_dx.data(), bytes) == 0;
      if (reuse) {
        scan_u[0] = scan_u[kScan];
        udot_start = udot_end;
      } else {
        f.control_and_rate(t0, x_start, dx_start, u_end.data(), udot_start.data());
        scan_u[0] = u_end;
      }
      f.control_and_rate(t0 + h, x_end, dx_end, u_end.data(), udot_end.data(), f.law_calls() == stepper.end_law_calls());
      scan_u[kScan] = u_end;
      have_end_rate = true;
      end_rate_t = t0 + h;
      end_rate_x.assign(x_end, x_end + dim);
      end_rate_dx.assign(dx_end, dx_end + dim);
      for (int k : {0, kScan})
        for (int i = 0; i < n; ++i)
          if (std::fabs(scan_u[k][i]) > r.peak_torque[i]) {
            f.control(t0 + (k == 0 ? 0 : h), k == 0 ? x_start : x_end);  // the reference and memory at the peak
            note_peak(i, t0 + (k == 0 ? 0 : h), std::fabs(scan_u[k][i]), k == 0 ? x_start : x_end);
          }
      for (int k = 1; k < kScan; ++k) {
        const double th = double(k) / kScan;  // cubic Hermite basis at θ
        const double h00 = (1 + 2 * th) * (1 - th) * (1 - th), h10 = th * (1 - th) * (1 - th);
        const double h01 = th * th * (3 - 2 * th), h11 = th * th * (th - 1);
        scan_u[k].resize(n);
        for (int i = 0; i < n; ++i)
          scan_u[k][i] = h00 * scan_u[0][i] + h01 * scan_u[kScan][i] + h * (h10 * udot_start[i] + h11 * udot_end[i]);
      }
    } else {
      have_end_rate = false;
      for (int k = 0; k <= kScan; ++k) {
        const double th = span * k / kScan;
        const double* st = k == 0 ? x_start : (k == kScan ? x_end : nullptr);
        if (!st) {
          stepper.at(th, peak_state.data());
          st = peak_state.data();
        }
        scan_u[k] = f.control(t0 + th * h_interp, st);
        for (int i = 0; i < n; ++i)
          if (std::fabs(scan_u[k][i]) > r.peak_torque[i]) note_peak(i, t0 + th * h_interp, std::fabs(scan_u[k][i]), st);
      }
    }
    // a modelled value may fall short of the exact one by O(h⁴): confirm candidates within a margin
    const double slack = modelled ? 1e-7 : 1e-12;
    for (int i = 0; i < n; ++i) {
      int kb = 0;  // the grid's largest |u_i|; the maximum lies within a grid cell of it
      for (int k = 1; k <= kScan; ++k)
        if (std::fabs(scan_u[k][i]) > std::fabs(scan_u[kb][i])) kb = k;
      if (modelled && kb > 0 && kb < kScan && std::fabs(scan_u[kb][i]) > r.peak_torque[i] * (1 - slack)) {
        stepper.at(span * kb / kScan, peak_state.data());  // the modelled grid maximum, evaluated exactly
        const double tk = t0 + span * kb / kScan * h_interp;
        const double val = f.control(tk, peak_state.data())[i];
        if (std::fabs(val) > r.peak_torque[i]) note_peak(i, tk, std::fabs(val), peak_state.data());
        scan_u[kb][i] = val;
      }
      // successive parabolic interpolation through three points around it, kept inside the
      // bracket [θ_{kb−1}, θ_{kb+1}]; an evaluation only where the parabola could beat the peak
      const int c = std::min(std::max(kb, 1), kScan - 1);
      std::array<double, 3> th{span * (c - 1) / kScan, span * c / kScan, span * (c + 1) / kScan};
      std::array<double, 3> v{std::fabs(scan_u[c - 1][i]), std::fabs(scan_u[c][i]), std::fabs(scan_u[c + 1][i])};
      const double lo = span * std::max(kb - 1, 0) / kScan, hi = span * std::min(kb + 1, kScan) / kScan;
      for (int it = 0; it < 4; ++it) {
        const double d1 = (v[1] - v[0]) / (th[1] - th[0]), d2 = (v[2] - v[1]) / (th[2] - th[1]);
        const double curv = (d2 - d1) / (th[2] - th[0]);
        if (!(curv < 0)) break;  // no interior maximum of the parabola
        const double tv = std::min(hi, std::max(lo, 0.5 * (th[0] + th[1]) - d1 / (2 * curv)));
        const double pred = v[0] + d1 * (tv - th[0]) + curv * (tv - th[0]) * (tv - th[1]);  // Newton form
        if (!(pred > r.peak_torque[i] * (1 - slack))) break;
        stepper.at(tv, peak_state.data());
        const double val = std::fabs(f.control(t0 + tv * h_interp, peak_state.data())[i]);
        if (val > r.peak_torque[i]) note_peak(i, t0 + tv * h_interp, val, peak_state.data());
        // keep the three points nearest the new one
        int far = 0;
        for (int q = 1; q < 3; ++q)
          if (std::fabs(th[q] - tv) > std::fabs(th[far] - tv)) far = q;
        if (std::fabs(th[far] - tv) < 1e-12 * span) break;
        th[far] = tv;
        v[far] = val;
        for (int a = 0; a < 2; ++a)  // sort by θ
          for (int q = 0; q < 2 - a; ++q)
            if (th[q] > th[q + 1]) {
              std::swap(th[q], th[q + 1]);
              std::swap(v[q], v[q + 1]);
            }
        if (th[2] - th[0] < 1e-9 * span) break;
      }
    }
  };
  double t = 0;
  f(t, x.data(), dx.data());
  record(0.0, x.data());
  next_sample = 1;
  double h = std::min(stepper.initial_step(t, x, dx, period / 20), t_end);
  const double h_min = 1e-13 * std::max(1.0, t_end);
  // a diverged sampled loop: the velocity loop q̃̇⁺ ≈ (1 − Kd T/μ) q̃̇ is stable only for Kd T/μ < 2
  auto explain_sampled = [&](std::ostringstream& m) {
    if (!(f.sampled() && bank)) return;
    const double mu = min_inertia_along(loop.plant_model, loop.reference, 64);
    const double kd = *std::max_element(loop.gains.Kd.begin(), loop.gains.Kd.end());
    m << " under the controller sampled at " << o.control_rate << " Hz: max Kd T / min lambda_min(M) on the path = "
      << kd * T / mu << (kd * T / mu >= 2 ? " >= 2, the sampled velocity loop is unstable at this rate"
                                            : " (< 2; another mode or the torque limits)");
  };
  long tiny_steps = 0;  // consecutive accepted steps shorter than h_min · 1e3
  // The first step after a friction event. The step the controller proposes then is the one from
  // before the event, made for smooth motion; the torque's jump of 2Fc starts a fast transient
  // (the velocity loop's Kd/M mode, about 1 ms on the paper arm) that it does not know of. On the
  // paper case 232 of 255 such first attempts were rejected, then 2.6 more on average while the
  // step shrank (in the stiff range the estimate falls much slower than h³). Each joint
  // remembers the first step accepted after its last event, and the next start after one of its
  // events is at most 1.25 times that: the same jump on the same arm starts a like transient, and
  // the factor lets the memory grow back where it was too short. Paper case: 664 → 146 rejected,
  // 10410 → 10535 accepted (11074 → 10681 attempts), the same error against the reference
  // (5.34e-7 rad); PID 7315 → 7020 attempts. Acceptance stays the error test's alone.
  constexpr double kRestartGrowth = 1.25;
  std::vector<double> restart_h(n, 0.0);  // per joint: the first accepted step after its last event
  int restart_joint = -1;                 // the joint whose event the next accepted step follows
  while (t < t_end) {
    if (r.steps + r.rejected >= o.max_steps) {
      r.status = "max_steps";
      r.message = "step limit of " + std::to_string(o.max_steps) + " reached at t = " + std::to_string(t) + " s";
      break;
    }
    if (o.max_wall_seconds > 0 && ((r.steps + r.rejected) & 1023) == 0 &&
        std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count() > o.max_wall_seconds) {
      std::ostringstream m;
      m << "the wall-clock budget of " << o.max_wall_seconds << " s ran out at t = " << t << " s of " << t_end << " s";
      r.status = "time_limit";
      r.message = m.str();
      break;
    }
    h = std::min(h, t_end - t);
    if (o.integrator == Integrator::RK4) h = std::min(o.rk4_schedule.at(t, o.dt), t_end - t);
    // no step across a sample instant
    const double t_next_sample = f.sampled() ? sample_index * T : std::numeric_limits<double>::infinity();
    bool to_sample = false;
    if (t + h >= t_next_sample - 1e-12 * T) {
      h = t_next_sample - t;
      to_sample = true;
    }
    double h_next = h;
    if (!stepper.step(t, x, dx, h, x1, f1, &h_next)) {
      ++r.rejected;
      h = h_next;
      if (h < h_min) {
        bool finite = true;
        for (double v : x1) finite = finite && std::isfinite(v);
        r.status = finite ? "step_size_underflow" : "diverged";
        r.message = finite ? "step size fell below " + std::to_string(h_min) + " s" : "the state became non-finite";
        break;
      }
      if (o.integrator == Integrator::RK4) {
        r.status = "diverged";
        r.message = "the state became non-finite";
        break;
      }
      continue;
    }
    {
      // a trial state beyond the divergence limit has diverged: no event search inside it
      if (!within_limit(x1, o.divergence_limit)) {
        std::ostringstream m;
        m << "the state left |x| <= " << o.divergence_limit << " within the step from t = " << t << " s (h = " << h << " s)";
        if (o.integrator == Integrator::RK4) m << "; RK4 at this dt may be unstable for the loop (a smaller --dt, or rosw)";
        explain_sampled(m);
        r.status = "diverged";
        r.message = m.str();
        break;
      }
    }
    if (restart_joint >= 0) {
      // a step cut short at a controller sample or at t_end says nothing of the transient
      if (!to_sample && t + h < t_end) restart_h[restart_joint] = h;
      restart_joint = -1;
    }
    double h_interp = h;  // the span of the step's interpolant
    int event_joint = -1;  // the joint of a friction event that ended this step, else −1
    // friction events within the step: a velocity reversal of a slipping joint, or a stuck joint
    // whose holding torque leaves [−Fc, Fc] (break-away); cut the step at the first one
    if (f.exact_coulomb()) {
      double theta_cut = 2;
      int joint = -1;
      bool breakaway = false;
      double required_start = 0;  // the holding torque at the step's start, when it is already beyond Fc
      std::copy(f.required_all().begin(), f.required_all().end(), required_end.begin());  // at (t + h, x1)
      for (int i = 0; i < n; ++i) {
        if (mode[i] != 0 || !(std::fabs(required_end[i]) > f.Fc()[i])) continue;
        // the holding torque along the step's interpolant: excess(θ) = |f_i(θ)| − Fc_i, a root by
        // the Illinois variant of regula falsi (excess < 0 at the start: joints beyond it broke away
        // at the end of the previous step)
        auto excess = [&](double th) {
          stepper.at(th, probe.data());
          f(t + th * h, probe.data(), probe_dx.data());
          return std::fabs(f.required(i)) - f.Fc()[i];
        };
        double lo = 0, hi = 1, glo = excess(0), ghi = std::fabs(required_end[i]) - f.Fc()[i];
        const double held_at_start = f.required(i);
        if (!(glo < 0)) {
          hi = 0;
        } else {
          int side = 0;
          for (int it = 0; it < 60 && hi - lo > 1e-12; ++it) {
            const double mid = std::min(hi, std::max(lo, lo - glo * (hi - lo) / (ghi - glo)));
            const double gm = excess(mid);
            if (gm < 0) {
              lo = mid;
              glo = gm;
              if (side == -1) ghi *= 0.5;
              side = -1;
            } else {
              hi = mid;
              ghi = gm;
              if (side == 1) glo *= 0.5;
              side = 1;
            }
            if (gm == 0) break;
          }
        }
        if (hi < theta_cut) {
          theta_cut = hi;
          joint = i;
          breakaway = true;
          required_start = held_at_start;
        }
      }
      for (int i = 0; i < n; ++i) {
        if (mode[i] == 0 || f.Fc()[i] == 0) continue;
        if (x1[n + i] * mode[i] >= 0) continue;
        double lo = 0, hi = 1;  // q̇_i·s_i > 0 at lo, < 0 at hi
        for (int it = 0; it < 60; ++it) {
          double mid = 0.5 * (lo + hi);
          if (stepper.at(mid, n + i) * mode[i] > 0) lo = mid;
          else hi = mid;
        }
        if (hi < theta_cut) {
          theta_cut = hi;
          joint = i;
          breakaway = false;
        }
      }
      if (joint >= 0 && breakaway && theta_cut * h < h_min) {
        // the holding torque already exceeds Fc at the step's start: break away there, redo the step
        mode[joint] = slip_against(required_start);
        f(t, x.data(), dx.data());
        ++r.events;
        continue;
      }
      if (joint >= 0) {
        // redo the step up to the crossing; if that shorter step is rejected, take the state
        // from the accepted step's interpolant instead
        const double hc = std::max(theta_cut * h, 1e-14);
        std::vector<double> xc(dim), fc(dim);
        double unused;
        if (stepper.step(t, x, dx, hc, xc, fc, &unused)) {
          x1 = xc;
          h_interp = hc;
        } else {
          stepper.at(theta_cut, x1.data());
        }
        h = hc;
        to_sample = false;
        event_joint = joint;
        ++r.events;
        if (breakaway) {
          // slips the way the holding torque was pushing against: the friction now opposes it
          f(t + h, x1.data(), f1.data());
          mode[joint] = slip_against(f.required(joint));
        } else {
          x1[n + joint] = 0.0;
          settle_mode(joint, t + h, x1);
        }
        f(t + h, x1.data(), f1.data());
        std::copy(f.required_all().begin(), f.required_all().end(), required_end.begin());
      }
    }
    if (!f.sampled() && o.peak_search)
      scan_step(t, h, h_interp, x.data(), x1.data(), dx.data(), f1.data(), f.has_rate() && event_joint < 0);
    // samples in (t, t + h]
    while (next_sample < total_samples && next_sample * ds <= t + h * (1 + 1e-12)) {
      double ts = next_sample * ds;
      double theta = std::min(1.0, std::max(0.0, (ts - t) / h_interp));
      stepper.at(theta, tmp.data());
      if (ts >= t + h) tmp = x1;
      record(ts, tmp.data());
      ++next_sample;
    }
    tiny_steps = h < 1e3 * h_min ? tiny_steps + 1 : 0;
    if (tiny_steps > 10000) {
      std::ostringstream m;
      m << "10000 consecutive steps shorter than " << 1e3 * h_min << " s at t = " << t << " s (" << r.events
        << " friction events): the run no longer advances";
      r.status = "stalled";
      r.message = m.str();
      break;
    }
    t = to_sample ? t_next_sample : t + h;
    x.swap(x1);
    dx.swap(f1);
    ++r.steps;
    if (to_sample && t < t_end) {
      // the controller samples the state; the integrator restarts with the new torque
      take_sample(t, x.data());
      const std::vector<double>& u = f.control(t, x.data());
      for (int i = 0; i < n; ++i)
        if (std::fabs(u[i]) > r.peak_torque[i]) note_peak(i, t, std::fabs(u[i]), x.data());
      f(t, x.data(), dx.data());
      std::copy(f.required_all().begin(), f.required_all().end(), required_end.begin());
    }
    // stuck joints break away when holding them needs more than Fc at the step's end (a crossing
    // inside a step was cut above; this catches the torque's jump at a controller sample)
    if (f.exact_coulomb())
      for (int i = 0; i < n; ++i)
        if (mode[i] == 0 && std::fabs(required_end[i]) > f.Fc()[i]) {
          mode[i] = slip_against(required_end[i]);
          f(t, x.data(), dx.data());
          std::copy(f.required_all().begin(), f.required_all().end(), required_end.begin());
        }
    // (the accepted step's end was checked above; an event may have replaced it)
    if (event_joint >= 0 && !within_limit(x, o.divergence_limit)) {
      r.status = "diverged";
      std::ostringstream m;
      m << "the state left |x| <= " << o.divergence_limit << " at t = " << t << " s";
      explain_sampled(m);
      r.message = m.str();
      break;
    }
    h = h_next;
    if (event_joint >= 0) {
      if (restart_h[event_joint] > 0) h = std::min(h, kRestartGrowth * restart_h[event_joint]);
      restart_joint = event_joint;
    }
  }
  r.t_final = t;
  r.control_rate = o.control_rate;
  r.control_samples = sample_index;
  r.final_state.assign(x.begin(), x.begin() + 2 * n);

  periods.finish(r, period);
  r.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return r;
}

}  // namespace rcgain
