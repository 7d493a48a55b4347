// The periodic reference (docs/method.md (10)) and its certified sup norms (18), with the coefficient
// estimates (21):
//   q_d(t) = a_0 + Σ_k [a_k cos(kωt) + b_k sin(kωt)],
//   ‖q̇_d‖_M = sup_t ‖q̇_d(t)‖,  ‖q̈_d‖_M = sup_t ‖q̈_d(t)‖   (over one period 2π/ω).
#pragma once

#include <cmath>
#include <string>
#include <type_traits>
#include <vector>


namespace rcgain {

struct Harmonic {
  int k = 1;              ///< multiple of ω
  std::vector<double> a;  ///< cosine coefficients per joint
  std::vector<double> b;  ///< sine coefficients per joint
};

struct Reference {
  double omega = 1;  ///< rad/s
  std::vector<double> a0;
  std::vector<Harmonic> harmonics;

  int dof() const { return static_cast<int>(a0.size()); }
  double period() const { return 2 * M_PI / omega; }

  /// q_d(t), q̇_d(t), q̈_d(t) in any scalar type (double, Interval, GradDual); null outputs skipped.
  template <class T>
  void eval(const T& t, T* q, T* qd, T* qdd) const {
    using std::cos;
    using std::sin;
    const int n = dof();
    for (int i = 0; i < n; ++i) {
      if (q) q[i] = T(a0[i]);
      if (qd) qd[i] = T(0.0);
      if (qdd) qdd[i] = T(0.0);
    }
    // For double, cos kωt and sin kωt come from those of ωt by the angle-addition recurrence while
    // the harmonics are consecutive (one sincos per evaluation instead of one per harmonic; the
    // rounding grows like k·ε, below 1e-14 for k ≤ 40), directly after a gap. Other scalars
    // (intervals) evaluate each harmonic directly.
    [[maybe_unused]] double c1 = 1, s1 = 0, ck = 1, sk = 0;
    [[maybe_unused]] int kc = 0;
    if constexpr (std::is_same_v<T, double>) {
      c1 = std::cos(omega * t);
      s1 = std::sin(omega * t);
    }
    for (const Harmonic& h : harmonics) {
      T w = T(static_cast<double>(h.k)) * T(omega);  // kω
      T c, s;
      if constexpr (std::is_same_v<T, double>) {
        if (h.k >= kc && h.k - kc <= 4 && h.k <= 40) {
          for (; kc < h.k; ++kc) {
            const double cn = ck * c1 - sk * s1;
            sk = sk * c1 + ck * s1;
            ck = cn;
          }
        } else {
          ck = std::cos(w * t);
          sk = std::sin(w * t);
          kc = h.k;
        }
        c = ck;
        s = sk;
      } else {
        T arg = w * t;
        c = cos(arg);
        s = sin(arg);
      }
      for (int i = 0; i < n; ++i) {
        T A(h.a[i]), B(h.b[i]);
        if (q) q[i] = q[i] + A * c + B * s;
        if (qd) qd[i] = qd[i] + w * (B * c - A * s);
        if (qdd) qdd[i] = qdd[i] - w * w * (A * c + B * s);
      }
    }
  }
};

/// A certified sup norm over one period.
struct SupNorm {
  double upper = 0;     ///< ≥ sup_t ‖·‖ (sound, rounding included)
  double attained = 0;  ///< ‖·‖ at at_t
  double at_t = 0;
  double gap = 0;
  bool complete = true;
  double estimate21 = 0;  ///< the coefficient estimate (21)
};

/// ‖q̇_d‖_M (order 1) or ‖q̈_d‖_M (order 2), by interval branch and bound over [0, 2π/ω].
SupNorm reference_sup_norm(const Reference& r, int order, double tolerance = 1e-9);

}  // namespace rcgain
