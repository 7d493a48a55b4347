// Gradient numbers: a value and its gradient with respect to N variables, v + Σ_k g_k ε_k
// (ε_j ε_k = 0). Over intervals, evaluating at a box gives enclosures of a function and of its
// gradient over the box, for the mean-value form
//     f(X) ⊆ f(m) + Σ_j ∂f/∂q_j(X) · (X_j − m_j).
// Constants carry no gradient (live = false), so products with model parameters cost N + 1
// multiplications instead of 2N + 1.
#pragma once

#include <array>
#include <cmath>
#include <type_traits>

namespace rcgain {

/// Most variables a bound search branches on (joints 2..n of a 7-joint arm, or all of 6).
constexpr int kMaxGradient = 8;

template <class T, int N>
struct GradDual {
  T v{};
  std::array<T, N> g;
  bool live = false;  ///< false: the gradient is zero and g is not read

  GradDual() = default;
  GradDual(double x) : v(x) {}  // NOLINT: constants
  template <class U, class = std::enable_if_t<!std::is_same_v<U, double> && std::is_constructible_v<T, const U&>>>
  GradDual(const U& x) : v(x) {}  // NOLINT: inner scalars
  /// Variable number k with value x: gradient e_k.
  static GradDual variable(const T& x, int k) {
    GradDual r(x);
    r.live = true;
    for (int j = 0; j < N; ++j) r.g[j] = T(j == k ? 1.0 : 0.0);
    return r;
  }
  const T& grad(int k) const { return g[k]; }

  GradDual& operator+=(const GradDual& o) { return *this = *this + o; }
  GradDual& operator-=(const GradDual& o) { return *this = *this - o; }

  friend GradDual operator+(const GradDual& a, const GradDual& b) {
    GradDual r(a.v + b.v);
    if (a.live && b.live) {
      r.live = true;
      for (int k = 0; k < N; ++k) r.g[k] = a.g[k] + b.g[k];
    } else if (a.live || b.live) {
      r.live = true;
      r.g = a.live ? a.g : b.g;
    }
    return r;
  }
  friend GradDual operator-(const GradDual& a) {
    GradDual r(-a.v);
    r.live = a.live;
    if (a.live)
      for (int k = 0; k < N; ++k) r.g[k] = -a.g[k];
    return r;
  }
  friend GradDual operator-(const GradDual& a, const GradDual& b) {
    GradDual r(a.v - b.v);
    if (a.live && b.live) {
      r.live = true;
      for (int k = 0; k < N; ++k) r.g[k] = a.g[k] - b.g[k];
    } else if (a.live) {
      r.live = true;
      r.g = a.g;
    } else if (b.live) {
      r.live = true;
      for (int k = 0; k < N; ++k) r.g[k] = -b.g[k];
    }
    return r;
  }
  friend GradDual operator*(const GradDual& a, const GradDual& b) {
    GradDual r(a.v * b.v);
    if (a.live && b.live) {
      r.live = true;
      for (int k = 0; k < N; ++k) r.g[k] = a.v * b.g[k] + a.g[k] * b.v;
    } else if (a.live) {
      r.live = true;
      for (int k = 0; k < N; ++k) r.g[k] = a.g[k] * b.v;
    } else if (b.live) {
      r.live = true;
      for (int k = 0; k < N; ++k) r.g[k] = a.v * b.g[k];
    }
    return r;
  }
  friend GradDual sin(const GradDual& a) {
    using std::cos;
    using std::sin;
    GradDual r(sin(a.v));
    if (a.live) {
      r.live = true;
      T c = cos(a.v);
      for (int k = 0; k < N; ++k) r.g[k] = a.g[k] * c;
    }
    return r;
  }
  friend GradDual cos(const GradDual& a) {
    using std::cos;
    using std::sin;
    GradDual r(cos(a.v));
    if (a.live) {
      r.live = true;
      T s = -sin(a.v);
      for (int k = 0; k < N; ++k) r.g[k] = a.g[k] * s;
    }
    return r;
  }
};

}  // namespace rcgain
