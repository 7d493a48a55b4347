// Rational Bernstein enclosure of a trigonometric polynomial over a box (trig_bernstein.hpp).
#include "rcgain/trig_bernstein.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>

#include "rcgain/interval.hpp"

namespace rcgain {

namespace {

constexpr int kMaxP = 5;  // 2K + 1 for K ≤ 2

/// U[i][j]: Bernstein coefficient j (degree D = 2K on [−1, 1]) of t^i, as exact rationals in
/// interval arithmetic. D = 4: t⁰ (1,1,1,1,1), t (−1,−½,0,½,1), t² (1,0,−⅓,0,1), t³ (−1,½,0,−½,1),
/// t⁴ (1,−1,1,−1,1); D = 2: t⁰ (1,1,1), t (−1,0,1), t² (1,−1,1).
using Table = std::array<std::array<Interval, kMaxP>, kMaxP>;

Table monomial_bernstein(int K) {
  Table U{};
  for (auto& row : U) row.fill(Interval(0.0));
  const Interval third = Interval(1.0) / Interval(3.0);
  if (K == 1) {
    const double u[3][3] = {{1, 1, 1}, {-1, 0, 1}, {1, -1, 1}};
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) U[i][j] = Interval(u[i][j]);
    return U;
  }
  const double u[5][5] = {{1, 1, 1, 1, 1}, {-1, -0.5, 0, 0.5, 1}, {1, 0, 0, 0, 1}, {-1, 0.5, 0, -0.5, 1}, {1, -1, 1, -1, 1}};
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 5; ++j) U[i][j] = Interval(u[i][j]);
  U[2][2] = -third;
  return U;
}

/// Power coefficients in t of (1 + t²)^K ψ(x) for ψ = 1, cos x, sin x, cos 2x, sin 2x (rows).
void basis_polys(int K, double e[kMaxP][kMaxP]) {
  for (int m = 0; m < kMaxP; ++m)
    for (int i = 0; i < kMaxP; ++i) e[m][i] = 0;
  if (K == 1) {
    const double k1[3][3] = {{1, 0, 1}, {1, 0, -1}, {0, 2, 0}};
    for (int m = 0; m < 3; ++m)
      for (int i = 0; i < 3; ++i) e[m][i] = k1[m][i];
    return;
  }
  const double k2[5][5] = {{1, 0, 2, 0, 1}, {1, 0, 0, 0, -1}, {0, 2, 0, 2, 0}, {1, 0, -6, 0, 1}, {0, 4, 0, -4, 0}};
  for (int m = 0; m < 5; ++m)
    for (int i = 0; i < 5; ++i) e[m][i] = k2[m][i];
}

double up(double x) { return detail::next_up(x); }

}  // namespace

BernsteinForm::BernsteinForm(const TrigPoly& p) {
  d_ = static_cast<int>(p.vars.size());
  K_ = p.K;
  if (K_ < 0 || K_ > 2) throw std::invalid_argument("Bernstein form: degree per variable above 2");
  P_ = p.basis();
  a_.resize(p.c.size());
  Interval rad(0.0), a1(0.0);
  for (std::size_t i = 0; i < p.c.size(); ++i) {
    const Interval& c = p.c[i];
    // a coefficient whose interval holds 0 is taken as 0, its magnitude moved into the radius: the
    // interpolation of M(q) leaves rounding noise of about 1e-16 in every coefficient it does not
    // have (on the Panda 14754 of the 15625 of M_11, each interval around 0), and zeros let the
    // contraction skip them
    a_[i] = c.lower() <= 0 && c.upper() >= 0 ? 0.0 : c.mid();
    rad += Interval(std::max(up(c.upper() - a_[i]), up(a_[i] - c.lower())));
    a1 += Interval(std::fabs(a_[i]));
  }
  radius_ = rad.upper();
  a1_ = a1.upper();
  if (a_.empty()) a_.push_back(0.0);  // the zero polynomial
}

namespace {

/// One variable's contraction matrix T_l (midpoints; row m the basis function φ_m(c_l + x),
/// column j the Bernstein index), its largest entry β_l and its radius δ_l, on [c_l − r_l, c_l + r_l].
struct VariableTable {
  double c = 0, r = -1;
  int K = -1;
  bool ok = false;
  std::array<std::array<double, kMaxP>, kMaxP> T{};
  double beta = 0, delta = 0;
};

bool variable_table(double c, double r, int K, VariableTable& v) {
  static const Table U1 = monomial_bernstein(1), U2 = monomial_bernstein(2);
  const Table& U = K == 1 ? U1 : U2;
  const int P = 2 * K + 1;
  double e[kMaxP][kMaxP];
  basis_polys(K, e);
  v.c = c;
  v.r = r;
  v.K = K;
  v.ok = false;
  double tau = std::tan(0.5 * r);
  for (int u = 0; u < 4; ++u) tau = up(tau);
  const Interval ti(tau);
  std::array<Interval, kMaxP> pw;
  pw[0] = Interval(1.0);
  for (int i = 1; i < P; ++i) pw[i] = pw[i - 1] * ti;
  // Bernstein coefficients of the rows of e on [−τ, τ]: Σ_i e[m][i] τ^i U[i][j]
  std::array<std::array<Interval, kMaxP>, kMaxP> B;
  for (int m = 0; m < P; ++m)
    for (int j = 0; j < P; ++j) {
      Interval s(0.0);
      for (int i = 0; i < P; ++i)
        if (e[m][i] != 0) s += Interval(e[m][i]) * pw[i] * U[i][j];
      B[m][j] = s;
    }
  // W = B[0] (the weights, (1 + t²)^K); θ's basis φ_m(c + x) in terms of ψ(x): rotation by kc
  for (int j = 0; j < P; ++j)
    if (!(B[0][j].lower() > 0)) return false;
  double beta = 0, delta = 0;
  for (int m = 0; m < P; ++m) {
    const int k = (m + 1) / 2;
    Interval ck(1.0), sk(0.0);
    if (k > 0) {
      const Interval arg = Interval(static_cast<double>(k)) * Interval(c);
      ck = cos(arg);
      sk = sin(arg);
    }
    for (int j = 0; j < P; ++j) {
      Interval w;
      if (m == 0) w = B[0][j];
      else if (m % 2 == 1) w = ck * B[2 * k - 1][j] - sk * B[2 * k][j];  // cos kθ
      else w = sk * B[2 * k - 1][j] + ck * B[2 * k][j];                  // sin kθ
      w = w / B[0][j];
      v.T[m][j] = w.mid();
      beta = std::max(beta, std::fabs(v.T[m][j]));
      delta = std::max({delta, up(w.upper() - v.T[m][j]), up(v.T[m][j] - w.lower())});
    }
  }
  v.beta = beta;
  v.delta = delta;
  v.ok = true;
  return true;
}

/// The table of (c, r, K), from a per-thread cache of the last few: every entry of a matrix
/// bounded on one box asks for the same variables' tables (on the Panda's λmax{M}, 28 entries of
/// up to 6 variables each), and the interval arithmetic of a table costs more than its use.
const VariableTable* cached_table(double c, double r, int K) {
  constexpr int kSlots = 16;
  thread_local std::array<VariableTable, kSlots> cache;
  thread_local int next = 0;
  for (const VariableTable& v : cache)
    if (v.c == c && v.r == r && v.K == K) return v.ok ? &v : nullptr;
  VariableTable& v = cache[next];
  next = (next + 1) % kSlots;
  variable_table(c, r, K, v);
  return v.ok ? &v : nullptr;
}

/// One contraction step with the basis size a compile-time constant (the j loop unrolls and T's
/// rows stay in registers): out[i·P + j] = Σ_m in[m·S + i] T[m][j], skipping the zeros of `in`
/// (most of the coefficient tensor of a mass-matrix entry, and of its first contractions).
template <int P>
void contract_step(const double* in, long S, const std::array<std::array<double, kMaxP>, kMaxP>& Tl, double* out) {
  std::fill(out, out + S * P, 0.0);
  for (int m = 0; m < P; ++m) {
    const double* x = in + m * S;
    double t[P];
    for (int j = 0; j < P; ++j) t[j] = Tl[m][j];
    for (long i = 0; i < S; ++i) {
      const double xi = x[i];
      if (xi == 0) continue;
      double* o = out + i * P;
      for (int j = 0; j < P; ++j) o[j] += xi * t[j];
    }
  }
}

}  // namespace

const double* BernsteinForm::contract(const double* c, const double* r, double& error) const {
  const int d = d_, P = P_;
  if (d == 0 || K_ == 0) {
    error = radius_;
    return a_.data();
  }
  for (int l = 0; l < d; ++l)
    if (!(r[l] <= kMaxHalfWidth)) return nullptr;
  if (d > 8) throw std::invalid_argument("Bernstein form: more than 8 variables");
  // per variable: T_l, its largest entry β_l and its radius δ_l
  std::array<const VariableTable*, 8> T{};
  Interval prod_beta(1.0), prod_beta_delta(1.0);
  for (int l = 0; l < d; ++l) {
    T[l] = cached_table(c[l], r[l], K_);
    if (!T[l]) return nullptr;
    prod_beta *= Interval(T[l]->beta);
    prod_beta_delta *= Interval(up(T[l]->beta + T[l]->delta));
  }
  // the contraction: step q takes the slowest tensor dimension (variable d−1−q) and appends its
  // Bernstein index as the fastest; after d steps every variable is in the Bernstein basis
  thread_local std::vector<double> buf[2];
  const std::size_t size = a_.size();
  for (auto& b : buf)
    if (b.size() < size) b.resize(size);
  const double* in = a_.data();
  double* out = buf[0].data();
  const long S = static_cast<long>(size) / P;
  for (int q = 0; q < d; ++q) {
    const auto& Tl = T[d - 1 - q]->T;
    if (P == 5) contract_step<5>(in, S, Tl, out);
    else contract_step<3>(in, S, Tl, out);
    in = out;
    out = (out == buf[0].data()) ? buf[1].data() : buf[0].data();
  }
  const double gamma = 2.0 * d * (P + 1) * std::ldexp(1.0, -53) * 1.01;
  const Interval err = Interval(a1_) * (prod_beta_delta * (Interval(1.0) + Interval(gamma)) - prod_beta) + Interval(radius_);
  error = up(std::max(0.0, err.upper()));
  return in;
}

bool BernsteinForm::ratios(const double* c, const double* r, std::vector<double>& ratio, double& error) const {
  const double* x = contract(c, r, error);
  if (!x) return false;
  ratio.assign(x, x + a_.size());
  return true;
}

bool BernsteinForm::enclose(const double* c, const double* r, double& lower, double& upper, double* split_weight) const {
  double eps = 0;
  const double* x = contract(c, r, eps);
  if (!x) return false;
  const auto [lo, hi] = std::minmax_element(x, x + a_.size());
  lower = detail::next_down(*lo - eps);
  upper = up(*hi + eps);
  if (split_weight) neighbour_steps(x, d_, P_, split_weight);
  return true;
}

void BernsteinForm::neighbour_steps(const double* x, int d, int P, double* w) {
  long size = 1;
  for (int l = 0; l < d; ++l) size *= P;
  long stride = 1;
  for (int l = 0; l < d; ++l, stride *= P) {
    // in each block of P slices along variable l, the entries with index j_l < P − 1 are the first
    // (P − 1)·stride, contiguous; four running maxima (in the form maxpd computes, a NaN skipped as std::max does) so that the
    // loop vectorises and its comparisons do not wait on one another
    double m[4] = {0, 0, 0, 0};
    const long run = (P - 1) * stride;
    for (long base = 0; base < size; base += stride * P) {
      const double* a = x + base;
      long i = 0;
      for (; i + 4 <= run; i += 4)
        for (int k = 0; k < 4; ++k) {
          const double v = std::fabs(a[i + k + stride] - a[i + k]);
          m[k] = v > m[k] ? v : m[k];
        }
      for (; i < run; ++i) {
        const double v = std::fabs(a[i + stride] - a[i]);
        m[0] = v > m[0] ? v : m[0];
      }
    }
    w[l] = std::max(std::max(m[0], m[1]), std::max(m[2], m[3]));
  }
}

int BernsteinForm::split_variable(const double* r, int d, int chosen) {
  if (d <= 0) return chosen;
  const int widest = static_cast<int>(std::max_element(r, r + d) - r);
  return r[widest] > kMaxHalfWidth || r[chosen] < 1e-6 * r[widest] ? widest : chosen;
}

double BernsteinForm::value(const double* c) const {
  // contract the slowest variable first with its basis values φ_m(c_l)
  thread_local std::vector<double> buf;
  if (buf.size() < a_.size()) buf.resize(a_.size());
  const double* in = a_.data();
  long count = static_cast<long>(a_.size());
  for (int q = 0; q < d_; ++q) {
    const int l = d_ - 1 - q;
    std::array<double, kMaxP> phi{};
    phi[0] = 1;
    for (int m = 1; m < P_; ++m) {
      const int k = (m + 1) / 2;
      phi[m] = m % 2 == 1 ? std::cos(k * c[l]) : std::sin(k * c[l]);
    }
    const long S = count / P_;
    for (long i = 0; i < S; ++i) {
      double s = 0;
      for (int m = 0; m < P_; ++m) s += in[m * S + i] * phi[m];
      buf[i] = s;  // in place from the second step on: index i is written after its last read (m·S + i ≥ i)
    }
    in = buf.data();
    count = S;
  }
  return in[0];
}

}  // namespace rcgain
