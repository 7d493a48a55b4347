// Rational Bernstein enclosure of a trigonometric polynomial over a box (trig_bernstein.hpp).
#include "rcgain/trig_bernstein.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "rcgain/interval.hpp"
#include "simd4.hpp"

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

/// The table of (c, r, K) into `out`, from a per-thread cache of the last few: every entry of a
/// matrix bounded on one box asks for the same variables' tables (on the Panda's λmax{M}, 28
/// entries of up to 6 variables each), and the interval arithmetic of a table costs more than its
/// use. Copied out, not pointed into: a later miss overwrites the oldest slot, which may hold a
/// table the same box fetched a moment before (a pointer to it then read another variable's
/// table, and the enclosure was of another box).
bool cached_table(double c, double r, int K, VariableTable& out) {
  constexpr int kSlots = 16;
  thread_local std::array<VariableTable, kSlots> cache;
  thread_local int next = 0;
  for (const VariableTable& v : cache)
    if (v.c == c && v.r == r && v.K == K) {
      out = v;
      return v.ok;
    }
  VariableTable& v = cache[next];
  next = (next + 1) % kSlots;
  variable_table(c, r, K, v);
  out = v;
  return v.ok;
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

/// The tables T_l of the d variables on the box (c, r) and the bound on the rounding error of a
/// contraction with them (the header's γ = 2d(P + 1)·2⁻⁵³, and Σρ_m of the interval
/// coefficients); false when some half-width exceeds the form's reach.
bool box_tables(const double* c, const double* r, int d, int K, double a1, double radius,
                std::array<VariableTable, 8>& T, double& error) {
  for (int l = 0; l < d; ++l)
    if (!(r[l] <= BernsteinForm::kMaxHalfWidth)) return false;
  if (d > 8) throw std::invalid_argument("Bernstein form: more than 8 variables");
  Interval prod_beta(1.0), prod_beta_delta(1.0);
  for (int l = 0; l < d; ++l) {
    if (!cached_table(c[l], r[l], K, T[l])) return false;
    prod_beta *= Interval(T[l].beta);
    prod_beta_delta *= Interval(up(T[l].beta + T[l].delta));
  }
  const int P = 2 * K + 1;
  const double gamma = 2.0 * d * (P + 1) * std::ldexp(1.0, -53) * 1.01;
  const Interval err = Interval(a1) * (prod_beta_delta * (Interval(1.0) + Interval(gamma)) - prod_beta) + Interval(radius);
  error = up(std::max(0.0, err.upper()));
  return true;
}

/// The step of contract_step for a variable left in the trigonometric basis: the same cyclic move
/// of the layout (slowest dimension to fastest), values copied exactly.
template <int P>
void rotate_step(const double* in, long S, double* out) {
  for (int m = 0; m < P; ++m)
    for (long i = 0; i < S; ++i) out[i * P + m] = in[m * S + i];
}

/// One variable contracted in place in the layout (variable l at stride A = P^l, B blocks of P·A
/// above it): out[(b P + j) A + a] = Σ_m T[m][j] in[(b P + m) A + a]; the inner loop runs over a
/// contiguous run of A entries, so it vectorises once l ≥ 1.
template <int P>
void contract_axis(const double* in, long A, long B, const std::array<std::array<double, kMaxP>, kMaxP>& Tl, double* out) {
  for (long b = 0; b < B; ++b) {
    const double* x = in + b * P * A;
    double* o = out + b * P * A;
    for (int j = 0; j < P; ++j) {
      double t[P];
      for (int m = 0; m < P; ++m) t[m] = Tl[m][j];
      double* oj = o + j * A;
      for (long a = 0; a < A; ++a) {
        double s = t[0] * x[a];
        for (int m = 1; m < P; ++m) s += t[m] * x[m * A + a];
        oj[a] = s;
      }
    }
  }
}

/// The per-thread pair of buffers of the contractions, each at least `size` long.
std::array<std::vector<double>, 2>& contraction_buffers(std::size_t size) {
  thread_local std::array<std::vector<double>, 2> buf;
  for (auto& b : buf)
    if (b.size() < size) b.resize(size);
  return buf;
}

/// The d contraction steps over the coefficients a: step q takes the slowest tensor dimension
/// (variable d−1−q) and appends its Bernstein index as the fastest, so after d steps every
/// variable is in the Bernstein basis — but variable `skip` (−1: none), whose step only moves the
/// layout on (it stays in the trigonometric basis). The result is in a per-thread buffer.
const double* contract_steps(const std::vector<double>& a, int d, int P, const std::array<VariableTable, 8>& T, int skip) {
  auto& buf = contraction_buffers(a.size());
  const double* in = a.data();
  double* out = buf[0].data();
  const long S = static_cast<long>(a.size()) / P;
  for (int q = 0; q < d; ++q) {
    const int v = d - 1 - q;
    if (v == skip) {
      if (P == 5) rotate_step<5>(in, S, out);
      else rotate_step<3>(in, S, out);
    } else if (P == 5) contract_step<5>(in, S, T[v].T, out);
    else contract_step<3>(in, S, T[v].T, out);
    in = out;
    out = (out == buf[0].data()) ? buf[1].data() : buf[0].data();
  }
  return in;
}

}  // namespace

const double* BernsteinForm::contract(const double* c, const double* r, double& error) const {
  const int d = d_, P = P_;
  if (d == 0 || K_ == 0) {
    error = radius_;
    return a_.data();
  }
  // per variable: T_l, its largest entry β_l and its radius δ_l
  std::array<VariableTable, 8> T;
  if (!box_tables(c, r, d, K_, a1_, radius_, T, error)) return nullptr;
  return contract_steps(a_, d, P, T, -1);
}

bool BernsteinForm::contract_except(const double* c, const double* r, int l, Partial& partial) const {
  const int d = d_, P = P_;
  if (l < 0 || l >= std::max(d, 1)) throw std::invalid_argument("Bernstein form: no such variable");
  partial.c.assign(c, c + d);
  partial.r.assign(r, r + d);
  partial.cut = l;
  partial.x.clear();
  if (d == 0 || K_ == 0) return true;  // nothing to contract: enclose_piece encloses the coefficients
  if (d > 8) throw std::invalid_argument("Bernstein form: more than 8 variables");
  std::array<VariableTable, 8> T;
  for (int v = 0; v < d; ++v) {
    if (v == l) continue;
    if (!(r[v] <= kMaxHalfWidth)) return false;
    if (!cached_table(c[v], r[v], K_, T[v])) return false;
  }
  const double* x = contract_steps(a_, d, P, T, l);
  partial.x.assign(x, x + a_.size());
  return true;
}

bool BernsteinForm::ratios(const double* c, const double* r, std::vector<double>& ratio, double& error) const {
  const double* x = contract(c, r, error);
  if (!x) return false;
  ratio.assign(x, x + a_.size());
  return true;
}

namespace {

/// The enclosure read from the n ratios x, each within eps of its exact value (their least and
/// largest, widened by eps and rounded outward), and the split weights when asked for.
void read_enclosure(const double* x, long n, int d, int P, double eps, double& lower, double& upper, double* split_weight) {
  double lo = 0, hi = 0;
  BernsteinForm::range(x, n, lo, hi);
  lower = detail::next_down(lo - eps);
  upper = up(hi + eps);
  if (split_weight) BernsteinForm::neighbour_steps(x, d, P, split_weight);
}

}  // namespace

bool BernsteinForm::enclose(const double* c, const double* r, double& lower, double& upper, double* split_weight) const {
  double eps = 0;
  const double* x = contract(c, r, eps);
  if (!x) return false;
  read_enclosure(x, static_cast<long>(a_.size()), d_, P_, eps, lower, upper, split_weight);
  return true;
}

bool BernsteinForm::enclose_piece(const Partial& partial, const double* c, const double* r, double& lower, double& upper,
                                  double* split_weight) const {
  const int d = d_, P = P_, l = partial.cut;
  if (static_cast<int>(partial.c.size()) != d || l < 0 || l >= std::max(d, 1))
    throw std::logic_error("Bernstein form: a partial contraction of another form");
  for (int v = 0; v < d; ++v)
    if (v != l && (partial.c[v] != c[v] || partial.r[v] != r[v]))
      throw std::logic_error("Bernstein form: a piece that differs from its box in a variable not cut");
  if (d == 0 || K_ == 0) return enclose(c, r, lower, upper, split_weight);
  if (partial.x.size() != a_.size()) throw std::logic_error("Bernstein form: a partial contraction of another form");
  std::array<VariableTable, 8> T;
  double eps = 0;
  if (!box_tables(c, r, d, K_, a1_, radius_, T, eps)) return false;
  long A = 1;
  for (int v = 0; v < l; ++v) A *= P;
  const long B = static_cast<long>(a_.size()) / (A * P);
  auto& buf = contraction_buffers(a_.size());
  double* x = buf[0].data();
  if (P == 5) contract_axis<5>(partial.x.data(), A, B, T[l].T, x);
  else contract_axis<3>(partial.x.data(), A, B, T[l].T, x);
  read_enclosure(x, static_cast<long>(a_.size()), d, P, eps, lower, upper, split_weight);
  return true;
}

namespace {

using simd::V4;

/// range()'s loop: lane-wise running minima and maxima (in the form minpd/maxpd compute) and a
/// running sum of v − v, 0 for every finite v and NaN from the first NaN or infinity on.
[[gnu::always_inline]] inline void range_kernel(const double* x, long n, double& lo, double& hi, bool& finite) {
  V4 mn = V4{} + x[0], mx = mn, bad = V4{};
  long i = 0;
  for (; i + 4 <= n; i += 4) {
    V4 v;
    simd::load(v, x + i);
    mn = v < mn ? v : mn;
    mx = v > mx ? v : mx;
    bad += v - v;
  }
  double l = std::min(std::min(mn[0], mn[1]), std::min(mn[2], mn[3]));
  double h = std::max(std::max(mx[0], mx[1]), std::max(mx[2], mx[3]));
  double b = bad[0] + bad[1] + bad[2] + bad[3];
  for (; i < n; ++i) {
    l = x[i] < l ? x[i] : l;
    h = x[i] > h ? x[i] : h;
    b += x[i] - x[i];
  }
  lo = l;
  hi = h;
  finite = b == 0;
}
[[gnu::target("avx2")]] void range_avx2(const double* x, long n, double& lo, double& hi, bool& finite) {
  range_kernel(x, n, lo, hi, finite);
}
void range_base(const double* x, long n, double& lo, double& hi, bool& finite) { range_kernel(x, n, lo, hi, finite); }

/// neighbour_steps()'s loops: along variable l (stride P^l) every block of P slices holds
/// (P − 1)·stride contiguous entries with a neighbour one stride on, compared four at a time (with
/// P = 5 each run is a multiple of four, at l = 0 one vector per block). A NaN is skipped, as
/// std::max does.
[[gnu::always_inline]] inline void steps_kernel(const double* x, int d, int P, double* w) {
  long size = 1;
  for (int l = 0; l < d; ++l) size *= P;
  long stride = 1;
  for (int l = 0; l < d; ++l, stride *= P) {
    V4 m = V4{};
    double tail = 0;
    const long run = (P - 1) * stride;
    for (long base = 0; base < size; base += stride * P) {
      const double* a = x + base;
      long i = 0;
      for (; i + 4 <= run; i += 4) {
        V4 next, here;
        simd::load(next, a + i + stride);
        simd::load(here, a + i);
        const V4 diff = next - here;
        const V4 v = diff < 0 ? -diff : diff;
        m = v > m ? v : m;
      }
      for (; i < run; ++i) {
        const double v = std::fabs(a[i + stride] - a[i]);
        tail = v > tail ? v : tail;
      }
    }
    w[l] = std::max(std::max(std::max(m[0], m[1]), std::max(m[2], m[3])), tail);
  }
}
[[gnu::target("avx2")]] void steps_avx2(const double* x, int d, int P, double* w) { steps_kernel(x, d, P, w); }
void steps_base(const double* x, int d, int P, double* w) { steps_kernel(x, d, P, w); }

}  // namespace

void BernsteinForm::range(const double* x, long n, double& lo, double& hi) {
  bool finite = true;
  (simd::has_avx2() ? range_avx2 : range_base)(x, n, lo, hi, finite);
  if (!finite) {
    lo = -std::numeric_limits<double>::infinity();
    hi = std::numeric_limits<double>::infinity();
  }
}

void BernsteinForm::neighbour_steps(const double* x, int d, int P, double* w) {
  (simd::has_avx2() ? steps_avx2 : steps_base)(x, d, P, w);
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
