// hull_lambda_max (hull_eigen.hpp): the peel bound of λmax at every member of a matrix family.
//
// Rounding, with u = 2⁻⁵³ and P = |U|ᵀ Mag |U| (Mag_ij the entries' magnitudes), Err likewise:
//  - a member's own error E (|E_ij| ≤ error_ij) moves λmax by at most ‖UᵀEU‖₂ ≤ ‖|U|ᵀErr|U|‖∞;
//  - the computed congruence C differs from the exact one entrywise by at most γ P_kl with
//    γ = (4n + 8)u (the rank-two updates of all rows summed: nested sums of at most
//    2n + 3 terms of products of three), so by at most γ‖P‖∞ in λmax (Weyl);
//  - every quantity of the peel is at most S = 2‖P‖∞(1 + γ)(1 + n√n) in size (each level adds at
//    most ‖b‖ ≤ √n‖P‖∞ to the larger of its two diagonal ends), and one level's value, a
//    1-Lipschitz function of the level below, is computed within 2(2n + 8)u·S (a norm of at most
//    2n + 1 terms within γ_{2n+3}, three more roundings); the n levels and the two of the 2 × 2
//    block's split add up (the smaller of two bounds is within the larger error of either).
#include "rcgain/hull_eigen.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "rcgain/congruence.hpp"
#include "rcgain/interval.hpp"
#include "simd4.hpp"

namespace rcgain {

namespace {

/// The peel in V4 (simd4.hpp): the auto-vectoriser had turned its recurrence into scalar adds and
/// shuffles (a quarter of the kernel's instructions).
using simd::V4;
using simd::kWidth;
constexpr int kVectors = 2;
/// Members a group finishes together.
constexpr int kLanes = kWidth * kVectors;

/// x ← √x elementwise (in place: a V4 returned by value outside AVX code changes the ABI).
[[gnu::always_inline]] inline void sqrt4(V4& x) {
  for (int k = 0; k < kWidth; ++k) x[k] = std::sqrt(x[k]);  // one vsqrtpd where the target has it
}

/// The groups' running results, lane by lane: the largest peel value, a sum that is NaN once a
/// value is not finite, and the least and largest C[m][l] (m = 0, 1) for HullRows.
template <int N>
struct LaneResults {
  V4 best, check;
  V4 lo[2][N], hi[2][N];
};

/// Row 0 and the peel (Peel::add_row, Peel::peel) for the members J + t0 … J + t0 + lanes − 1,
/// which differ only in digit 0, at once: lane by lane in the same operations and order as the
/// one-member code, so that the lanes run side by side (one member's peel is a chain of n
/// dependent square roots; the lanes overlap them). Lanes past `lanes` repeat the first member
/// (a real one: the results are unchanged). `above`: C with rows 1.. added.
template <int N>
[[gnu::always_inline]] inline void group_members(const MatrixFamily& f, const double* u, double sigma, long J, int t0,
                                                 int lanes, const double (&above)[N][N], bool rows, LaneResults<N>& out) {
  constexpr int NV = kVectors;
  V4 r[N][NV], w[N][NV], C[N][N][NV];
  for (int j = 0; j < N; ++j) {
    const double* ratio = f.ratio[j];  // row 0's entries are 0 … N−1
    const int* index = f.index[j] + J + t0;
    for (int v = 0; v < NV; ++v)
      for (int k = 0; k < kWidth; ++k) {
        const int t = v * kWidth + k;
        r[j][v][k] = ratio[index[t < lanes ? t : 0]];
      }
  }
  for (int v = 0; v < NV; ++v) r[0][v] *= 0.5;
  for (int l = 0; l < N; ++l)  // w = σ Uᵀ r
    for (int v = 0; v < NV; ++v) {
      V4 s = {0, 0, 0, 0};
      for (int j = 0; j < N; ++j) s += u[l * N + j] * r[j][v];
      w[l][v] = sigma * s;
    }
  for (int a = 0; a < N; ++a)
    for (int b = a; b < N; ++b) {
      const double ua = u[a * N], ub = u[b * N], ab = above[a][b];
      for (int v = 0; v < NV; ++v) C[a][b][v] = ab + (ua * w[b][v] + w[a][v] * ub);
    }
  if (rows)
    for (int m = 0; m < std::min(2, N); ++m)
      for (int l = 0; l < N; ++l) {
        const V4* x = l >= m ? C[m][l] : C[l][m];
        V4 lo = out.lo[m][l], hi = out.hi[m][l];
        for (int v = 0; v < NV; ++v) {
          lo = x[v] < lo ? x[v] : lo;  // std::min(lo, x), std::max(hi, x)
          hi = hi < x[v] ? x[v] : hi;
        }
        out.lo[m][l] = lo;
        out.hi[m][l] = hi;
      }
  for (int v = 0; v < NV; ++v) {
    V4 d = C[N - 1][N - 1][v], d2 = d;
    for (int m = N - 2; m >= 0; --m) {
      if (m == 1) d2 = d;
      const V4 a = C[m][m][v], h = (a - d) / 2;
      V4 q = h * h;
      for (int j = m + 1; j < N; ++j) q += C[m][j][v] * C[m][j][v];
      sqrt4(q);
      d = (a + d) / 2 + q;
    }
    if constexpr (N >= 3) {
      const V4 hA = (C[0][0][v] - C[1][1][v]) / 2;
      V4 sA = hA * hA + C[0][1][v] * C[0][1][v];
      sqrt4(sA);
      const V4 lA = (C[0][0][v] + C[1][1][v]) / 2 + sA;
      const V4 h = (lA - d2) / 2;
      V4 q = h * h;
      for (int j = 2; j < N; ++j) q += C[0][j][v] * C[0][j][v] + C[1][j][v] * C[1][j][v];
      sqrt4(q);
      const V4 e = (lA + d2) / 2 + q;
      d = e < d ? e : d;  // std::min(d, e)
    }
    out.best = out.best < d ? d : out.best;
    out.check += d * 0.0;  // NaN from an infinite or NaN d
  }
}

template <int N>
[[gnu::target("avx2")]] void group_avx2(const MatrixFamily& f, const double* u, double sigma, long J, int t0, int lanes,
                                        const double (&above)[N][N], bool rows, LaneResults<N>& out) {
  group_members<N>(f, u, sigma, J, t0, lanes, above, rows, out);
}
template <int N>
void group_base(const MatrixFamily& f, const double* u, double sigma, long J, int t0, int lanes, const double (&above)[N][N],
                bool rows, LaneResults<N>& out) {
  group_members<N>(f, u, sigma, J, t0, lanes, above, rows, out);
}

/// max_J of the computed peel value of σUᵀR[J]U, for a compile-time size (so that the small
/// products unroll). u: U column-major, u[k*N + i] = U(i, k).
///
/// Row k of the family (entries (k, j), j ≥ k) may depend only on the digits k.. of J in base
/// `base` (the mass matrix: M_kj does not depend on the joints up to k), so C = Σ_k σUᵀΔ_kU with
/// Δ_k = e_k r_kᵀ + r_k e_kᵀ (r_k row k from its diagonal on, the diagonal halved) is built from the
/// last row in: the sum over rows ≥ k is shared by all J with the same digits from k on, and the
/// innermost loop adds only row 0 (2n² products, not the n³ of a full congruence).
template <int N>
class Peel {
 public:
  Peel(const MatrixFamily& f, const double* u, double sigma, int base) : f_(f), u_(u), sigma_(sigma), base_(base) {
    for (int k = 0; k < N; ++k) first_[k] = k == 0 ? 0 : first_[k - 1] + (N - k + 1);
    stride_[0] = 1;
    for (int k = 1; k < N; ++k) stride_[k] = stride_[k - 1] * base;
  }

  /// rows: if not null, the least and largest C[m][l] over J for m = 0, 1 (row-major 2×N).
  double run(double* row_lo = nullptr, double* row_hi = nullptr) {
    row_lo_ = row_lo;
    row_hi_ = row_hi;
    if (row_lo_)
      for (int i = 0; i < 2 * N; ++i) {
        row_lo_[i] = std::numeric_limits<double>::infinity();
        row_hi_[i] = -std::numeric_limits<double>::infinity();
      }
    const double inf = std::numeric_limits<double>::infinity();
    lanes_.best = V4{} - inf;
    lanes_.check = V4{};
    for (int m = 0; m < 2; ++m)
      for (int l = 0; l < N; ++l) {
        lanes_.lo[m][l] = V4{} + inf;
        lanes_.hi[m][l] = V4{} - inf;
      }
    double zero[N][N] = {};
    level(N - 1, 0, zero);
    for (int k = 0; k < kWidth; ++k) {  // the lanes' results into the one-member ones
      finite_ = finite_ && lanes_.check[k] == 0;
      best_ = std::max(best_, lanes_.best[k]);
      if (row_lo_)
        for (int m = 0; m < std::min(2, N); ++m)
          for (int l = 0; l < N; ++l) {
            row_lo_[m * N + l] = std::min(row_lo_[m * N + l], lanes_.lo[m][l][k]);
            row_hi_[m * N + l] = std::max(row_hi_[m * N + l], lanes_.hi[m][l][k]);
          }
    }
    return finite_ ? best_ : inf;
  }

 private:
  /// Adds row k at the digits fixed so far (J holds them), then loops the digit below; at row 1
  /// the members that differ only in digit 0 are finished together (group).
  void level(int k, long J, const double (&above)[N][N]) {
    // digit k − 1 of J is the loop of row k − 1; row N−1 depends on no digit (its entry alone)
    double C[N][N];
    add_row(k, J, above, C);
    if (k == 0) {
      peel(C);
      return;
    }
    if constexpr (N >= 2)
      if (k == 1) {
        for (int t0 = 0; t0 < base_; t0 += kLanes) group(J, t0, std::min(kLanes, base_ - t0), C);
        return;
      }
    for (int digit = 0; digit < base_; ++digit) level(k - 1, J + digit * stride_[k - 1], C);
  }

  /// Row 0 and the peel for the members J + t0 … J + t0 + lanes − 1 (digit 0 varying) at once
  /// (group_members), in AVX2 registers where the processor has them.
  void group(long J, int t0, int lanes, const double (&above)[N][N]) {
    (simd::has_avx2() ? group_avx2<N> : group_base<N>)(f_, u_, sigma_, J, t0, lanes, above, row_lo_ != nullptr, lanes_);
  }

  void add_row(int k, long J, const double (&above)[N][N], double (&C)[N][N]) const {
    double r[N] = {}, w[N];
    for (int j = k; j < N; ++j) {
      const int e = first_[k] + (j - k);
      r[j] = f_.ratio[e][f_.index[e][J]];
    }
    r[k] *= 0.5;
    for (int l = 0; l < N; ++l) {  // w = σ Uᵀ r
      double s = 0;
      for (int j = k; j < N; ++j) s += u_[l * N + j] * r[j];
      w[l] = sigma_ * s;
    }
    for (int a = 0; a < N; ++a)
      for (int b = a; b < N; ++b) C[a][b] = above[a][b] + (u_[a * N + k] * w[b] + w[a] * u_[b * N + k]);
  }

  /// The peel one index at a time, and (N ≥ 3) the 2 × 2 block of the two extreme columns split
  /// off whole: λmax ≤ the larger eigenvalue of [[λmax(A), ‖B‖_F], [‖B‖_F, d₂]] for A = C[0..1],
  /// B its coupling to the rest and d₂ the rest's peel value, which stays tight where the two
  /// extreme eigenvalues cross (the scalar peel is first order there). The smaller counts.
  void peel(const double (&C)[N][N]) {
    if (row_lo_)
      for (int m = 0; m < std::min(2, N); ++m)
        for (int l = 0; l < N; ++l) {
          const double v = l >= m ? C[m][l] : C[l][m];
          row_lo_[m * N + l] = std::min(row_lo_[m * N + l], v);
          row_hi_[m * N + l] = std::max(row_hi_[m * N + l], v);
        }
    double d = C[N - 1][N - 1], d2 = d;
    for (int m = N - 2; m >= 0; --m) {
      if (m == 1) d2 = d;  // the bound on the block {2, …, N−1}
      const double a = C[m][m], h = (a - d) / 2;
      double q = h * h;
      for (int j = m + 1; j < N; ++j) q += C[m][j] * C[m][j];
      d = (a + d) / 2 + std::sqrt(q);
    }
    if constexpr (N >= 3) {
      const double hA = (C[0][0] - C[1][1]) / 2;
      const double lA = (C[0][0] + C[1][1]) / 2 + std::sqrt(hA * hA + C[0][1] * C[0][1]);
      const double h = (lA - d2) / 2;
      double q = h * h;
      for (int j = 2; j < N; ++j) q += C[0][j] * C[0][j] + C[1][j] * C[1][j];
      d = std::min(d, (lA + d2) / 2 + std::sqrt(q));
    }
    finite_ = finite_ && std::isfinite(d);
    if (d > best_) best_ = d;
  }

  const MatrixFamily& f_;
  const double* u_;
  double sigma_;
  int base_;
  int first_[N];    ///< entry index of (k, k)
  long stride_[N];  ///< base^k
  double best_ = -std::numeric_limits<double>::infinity();
  bool finite_ = true;
  double* row_lo_ = nullptr;
  double* row_hi_ = nullptr;
  LaneResults<N> lanes_;
};

}  // namespace

bool follows_digits(const MatrixFamily& f) {
  const int n = f.n;
  if (n < 1 || n > 8 || f.base < 1) return false;
  const std::size_t entries = static_cast<std::size_t>(n * (n + 1) / 2);
  if (f.ratio.size() != entries || f.index.size() != entries || f.error.size() != entries || f.magnitude.size() != entries)
    return false;
  long count = 1;
  for (int l = 0; l + 1 < n; ++l) count *= f.base;
  if (count != f.count) return false;
  for (int k = 0, e = 0; k < n; ++k) {
    long low = 1;  // base^k: digits below k are J % low
    for (int l = 0; l < k; ++l) low *= f.base;
    for (int j = k; j < n; ++j, ++e)
      for (long J = 0; J < f.count; ++J)
        if (f.index[e][J] != f.index[e][J - J % low]) return false;
  }
  return true;
}

double hull_lambda_max(const MatrixFamily& f, const Eigen::MatrixXd& U, double sigma, HullRows* rows) {
  // the sizes (cheap) are checked here; the digit structure, a pass over every index, once by the
  // caller (follows_digits)
  const int n = f.n;
  const std::size_t entries = static_cast<std::size_t>(n * (n + 1) / 2);
  long count = 1;
  for (int l = 0; l + 1 < n && f.base >= 1; ++l) count *= f.base;
  if (n < 1 || n > 8 || f.base < 1 || U.rows() != n || U.cols() != n || f.count != count || f.ratio.size() != entries ||
      f.index.size() != entries || f.error.size() != entries || f.magnitude.size() != entries)
    return std::numeric_limits<double>::infinity();
  Eigen::MatrixXd Uc = U;  // column-major already; a contiguous copy
  const double* u = Uc.data();
  double best = 0;
  std::vector<double> lo_store(rows ? 2 * n : 0), hi_store(rows ? 2 * n : 0);
  double* lo = rows ? lo_store.data() : nullptr;
  double* hi = rows ? hi_store.data() : nullptr;
  switch (n) {
    case 1: best = Peel<1>(f, u, sigma, f.base).run(lo, hi); break;
    case 2: best = Peel<2>(f, u, sigma, f.base).run(lo, hi); break;
    case 3: best = Peel<3>(f, u, sigma, f.base).run(lo, hi); break;
    case 4: best = Peel<4>(f, u, sigma, f.base).run(lo, hi); break;
    case 5: best = Peel<5>(f, u, sigma, f.base).run(lo, hi); break;
    case 6: best = Peel<6>(f, u, sigma, f.base).run(lo, hi); break;
    case 7: best = Peel<7>(f, u, sigma, f.base).run(lo, hi); break;
    default: best = Peel<8>(f, u, sigma, f.base).run(lo, hi); break;
  }
  if (!std::isfinite(best)) return std::numeric_limits<double>::infinity();
  // ‖|U|ᵀ Err |U|‖∞ and ‖P‖∞ = ‖|U|ᵀ Mag |U|‖∞, rounded up; the matrices (upper bounds, entrywise)
  // also give the two rows' errors
  Eigen::MatrixXd Err(n, n), Mag(n, n);
  for (int i = 0, e = 0; i < n; ++i)
    for (int j = i; j < n; ++j, ++e) {
      Err(i, j) = Err(j, i) = f.error[e];
      Mag(i, j) = Mag(j, i) = f.magnitude[e];
    }
  const Eigen::MatrixXd pe = abs_congruence_upper(Uc, Err), pm = abs_congruence_upper(Uc, Mag);
  Interval err_norm(0.0), mag_norm(0.0);
  for (int k = 0; k < n; ++k) {
    Interval er(0.0), mr(0.0);
    for (int l = 0; l < n; ++l) {
      er += Interval(pe(k, l));
      mr += Interval(pm(k, l));
    }
    if (er.upper() > err_norm.upper()) err_norm = Interval(er.upper());
    if (mr.upper() > mag_norm.upper()) mag_norm = Interval(mr.upper());
  }
  const double unit = std::ldexp(1.0, -53);
  const Interval gamma(unit * (4.0 * n + 8)), nn(static_cast<double>(n));
  const Interval S = Interval(2.0) * mag_norm * (Interval(1.0) + gamma) * (Interval(1.0) + nn * sqrt(nn));
  const Interval peel = Interval(n + 2.0) * Interval(2.0 * (2 * n + 8) * unit) * S + Interval(1e-290);  // (+ gradual underflow)
  if (rows) {
    // entry (m, l) of σUᵀR[J]U within (|U|ᵀErr|U|)_ml + γ(|U|ᵀMag|U|)_ml of the computed one
    rows->lo.resize(std::min(2, n), n);
    rows->hi.resize(std::min(2, n), n);
    for (int m = 0; m < std::min(2, n); ++m)
      for (int l = 0; l < n; ++l) {
        const Interval eps = Interval(pe(m, l)) + gamma * Interval(pm(m, l)) + Interval(1e-290);
        rows->lo(m, l) = (Interval(lo[m * n + l]) - eps).lower();
        rows->hi(m, l) = (Interval(hi[m * n + l]) + eps).upper();
      }
  }
  return (Interval(best) + err_norm + gamma * mag_norm + peel).upper();
}

}  // namespace rcgain
