// Certified bound constants (bounds.hpp): evaluators for the branch and bound.
#include "rcgain/bounds.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <exception>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <thread>

#include <Eigen/Eigenvalues>

#include "rcgain/branch_and_bound.hpp"
#include "rcgain/congruence.hpp"
#include "rcgain/derivatives.hpp"
#include "rcgain/eigen_ascent.hpp"
#include "rcgain/error.hpp"
#include "rcgain/grad_dual.hpp"
#include "rcgain/hull_eigen.hpp"
#include "rcgain/interval.hpp"
#include "rcgain/model.hpp"
#include "rcgain/sum_of_squares.hpp"
#include "rcgain/trig_bernstein.hpp"
#include "rcgain/trig_max.hpp"
#include "rcgain/trig_poly.hpp"

namespace rcgain {

namespace {

using I = Interval;

/// The end of the set-up time: the interpolations and polynomial algebra check it and throw
/// SetupTimeout past it (the caller then falls back to a search that needs no set-up).
struct SetupTimeout {};
struct SetupDeadline {
  std::chrono::steady_clock::time_point at = std::chrono::steady_clock::time_point::max();
  void check() const {
    if (std::chrono::steady_clock::now() > at) throw SetupTimeout{};
  }
};

enum class Kind { kg, kM, kc1, kc2, lambda_max, lambda_min };

bool is_eigen(Kind k) { return k == Kind::lambda_max || k == Kind::lambda_min; }

/// What one search of kg, kM, kc1 or kc2 maximises over its family of entries: the largest
/// |entry| (the paper's form) or Σ w·entry² (a squared Frobenius norm, sum_of_squares.hpp).
enum class Aggregate { MaxAbs, SumOfSquares };

Kind kind_of(const std::string& name) {
  if (name == "kg") return Kind::kg;
  if (name == "kM") return Kind::kM;
  if (name == "kc1") return Kind::kc1;
  if (name == "kc2") return Kind::kc2;
  if (name == "lambda_max_M") return Kind::lambda_max;
  if (name == "lambda_min_M") return Kind::lambda_min;
  throw std::invalid_argument("unknown bound constant " + name);
}

/// The factor n^p in front of the maximum (the paper's (8)–(9)); 1 for the eigenvalues.
int scale_power(Kind k) {
  switch (k) {
    case Kind::kg: return 1;
    case Kind::kM:
    case Kind::kc1: return 2;
    case Kind::kc2: return 3;
    default: return 0;
  }
}

/// The constant's factor on its search's maximum: n^p in the paper's form, 1 in the norm form
/// (a norm is searched as itself).
double form_scale(Kind kind, BoundForm form, int n) {
  return form == BoundForm::Paper ? std::pow(static_cast<double>(n), scale_power(kind)) : 1.0;
}

/// The entries whose largest magnitude the constant is, evaluated in scalar B at q:
/// ∂g_i/∂q_j (kg), ∂M_ij/∂q_k (kM), c_ijk (kc1), ∂c_ijk/∂q_l (kc2), M_ij (eigenvalues).
/// The rank of the tensor whose entries the constant bounds (kg: ∂g_i/∂q_j, 2; kM, kc1: 3; kc2: 4;
/// the eigenvalues: M_ij, 2): each entry's chain-rule weight in x = S⁻¹q is the product of s over
/// that many indices (coordinates.hpp).
int tensor_rank(Kind k) {
  switch (k) {
    case Kind::kM:
    case Kind::kc1: return 3;
    case Kind::kc2: return 4;
    default: return 2;
  }
}

template <class B>
class Entries {
 public:
  /// With a scale (S ≠ I or given as ones), every entry is multiplied by its weight
  /// (tensor_weights), so the entries are those of the scaled model.
  Entries(Kind kind, const ModelTpl<I>& model, const Coordinates& coords)
      : kind_(kind), n_(model.n), model_(model.template cast<B>()), der_(model_), data_(model.n) {
    if (!coords.scale.empty()) weights_ = tensor_weights(coords, model.n, tensor_rank(kind));
  }

  std::vector<B>& operator()(const B* q) {
    switch (kind_) {
      case Kind::kg: der_.gravity_jacobian(q, g_, out_); break;
      case Kind::kM: der_.mass_matrix_jacobian(q, M_, out_); break;
      case Kind::kc1:
        der_.mass_matrix_jacobian(q, M_, dM_);
        out_ = christoffel(n_, dM_);
        break;
      case Kind::kc2:
        der_.mass_matrix_hessian(q, dM_, d2M_);
        out_ = christoffel_derivatives(n_, d2M_);
        break;
      case Kind::lambda_max:
      case Kind::lambda_min: out_ = mass_matrix(model_, data_, q); break;
    }
    for (std::size_t e = 0; e < weights_.size(); ++e) out_[e] = out_[e] * B(weights_[e]);
    return out_;
  }

 private:
  Kind kind_;
  int n_;
  ModelTpl<B> model_;
  DynamicsDerivatives<B> der_;
  DataTpl<B> data_;
  std::vector<B> M_, dM_, d2M_, g_, out_;
  std::vector<I> weights_;
};

/// Scaled Gershgorin bound on the top (upper = true) or bottom eigenvalue of a symmetric
/// interval matrix B (n×n, row-major) whose t-th diagonal entry is nearest that eigenvalue. With
/// D = diag(s, …, 1, …, s) (1 at t), D⁻¹BD is similar to B, so every eigenvalue lies in one of
/// its discs; the bound is the extreme disc end, minimised over a grid of s (any s > 0 is sound).
struct GershgorinBound {
  double value;  ///< the bound
  int disc;      ///< the disc attaining it
  double s;      ///< the scaling used
};

/// The factor d_j/d_i of entry (i, j) of D⁻¹BD for D = diag(d), d_t = 1 and d_j = s otherwise.
inline double disc_factor(int i, int j, int t, double s) { return i == t ? s : (j == t ? 1.0 / s : 1.0); }

GershgorinBound scaled_gershgorin(const std::vector<I>& Bm, int n, int t, bool upper) {
  GershgorinBound best{upper ? std::numeric_limits<double>::infinity() : -std::numeric_limits<double>::infinity(), t, 1.0};
  for (int e = -30; e <= 0; ++e) {
    const double s = std::ldexp(1.0, e);
    GershgorinBound worst{upper ? -std::numeric_limits<double>::infinity() : std::numeric_limits<double>::infinity(), t, s};
    for (int i = 0; i < n; ++i) {
      I radius(0.0);
      for (int j = 0; j < n; ++j)
        if (j != i) radius += I(Bm[i * n + j].mag()) * I(disc_factor(i, j, t, s));
      double end = upper ? (I(Bm[i * n + i].upper()) + radius).upper() : (I(Bm[i * n + i].lower()) - radius).lower();
      if (upper ? end > worst.value : end < worst.value) worst = {end, i, s};
    }
    if (upper ? worst.value < best.value : worst.value > best.value) best = worst;
  }
  return best;
}

/// A lower bound of λmin(B) for a symmetric interval matrix B whose diagonal is ordered by the
/// centre's eigenvalues (index 0 smallest), splitting off the cluster A = B[0..k) (k = 1 or 2) from
/// D = B[k..n) with coupling C. If μ < λmin(D), then λmin(B) ≥ μ as soon as the Schur complement
/// A − μI − C(D − μI)⁻¹Cᵀ ⪰ 0, which holds when (a − μ)(d − μ) ≥ c² for a ≤ λmin(A), d ≤ λmin(D),
/// c ≥ ‖C‖₂: so μ = the smaller eigenvalue of [[a, c], [c, d]]. a: the entry (k = 1) or the exact
/// smallest eigenvalue of the 2 × 2 matrix with the diagonal's lower ends and the off-diagonal's
/// magnitude (λmin is increasing in the diagonal and decreasing in |b|); d: Gershgorin on D;
/// c ≤ √(‖C‖₁‖C‖∞). Second order in the coupling where Gershgorin is first order, and blind to
/// near-crossings inside the cluster.
double cluster_lower_bound(const std::function<I(int, int)>& B, int n, int k) {
  I a;
  if (k == 1) a = I(B(0, 0).lower());
  else {
    const I x(B(0, 0).lower()), y(B(1, 1).lower()), m(B(0, 1).mag());
    a = I(((x + y) / I(2.0) - sqrt(square((x - y) / I(2.0)) + square(m))).lower());
  }
  if (k >= n) return a.lower();
  double d = std::numeric_limits<double>::infinity();
  for (int i = k; i < n; ++i) {
    I r(0.0);
    for (int j = k; j < n; ++j)
      if (j != i) r += I(B(i, j).mag());
    d = std::min(d, (I(B(i, i).lower()) - r).lower());
  }
  // D's own smallest eigenvalue by the same split, one index deeper (sound either way: take the best)
  if (n - k >= 2) {
    const std::function<I(int, int)> sub = [&](int i, int j) { return B(i + k, j + k); };
    d = std::max(d, cluster_lower_bound(sub, n - k, 1));
  }
  I rows(0.0), cols(0.0);
  for (int i = 0; i < k; ++i) {
    I s(0.0);
    for (int j = k; j < n; ++j) s += I(B(i, j).mag());
    if (s.upper() > rows.upper()) rows = s;
  }
  for (int j = k; j < n; ++j) {
    I s(0.0);
    for (int i = 0; i < k; ++i) s += I(B(i, j).mag());
    if (s.upper() > cols.upper()) cols = s;
  }
  const I c2(I(rows.upper()) * I(cols.upper()));  // ≥ ‖C‖₁‖C‖∞ ≥ ‖C‖₂²
  const I dd(d);
  return ((a + dd - sqrt(square(a - dd) + I(4.0) * c2)) / I(2.0)).lower();
}

/// Intersects entry (k, l) and (l, k) of the symmetric interval matrix Bm with [lo, hi] (kept as it
/// was if they do not meet: both are sound, so that is only rounding at a touching end).
void narrow(std::vector<I>& Bm, int n, int k, int l, double lo, double hi) {
  lo = std::max(Bm[k * n + l].lower(), lo);
  hi = std::min(Bm[k * n + l].upper(), hi);
  if (lo <= hi) Bm[k * n + l] = Bm[l * n + k] = I(lo, hi);
}

/// λmax (top) or λmin of A from an enclosure Bm of B = V̂ᵀ A V̂ (V̂ the eigenvectors of A at the
/// box centre, `evals` its eigenvalues there): scaled Gershgorin on B, then Ostrowski's theorem
/// for the non-orthogonality of V̂: λ_k(V̂ᵀAV̂) = θ_k λ_k(A), θ_k ∈ [1 − ε, 1 + ε],
/// ε ≥ ‖V̂ᵀV̂ − 1‖₂. `known`: an upper bound of λmax(B) (top) or of −λmin(B) found otherwise
/// (hull_eigen.hpp), used where tighter. Sets b.upper (of λmax, or of −λmin) and b.attained;
/// returns the bounding disc.
GershgorinBound eigen_from_congruence(const std::vector<I>& Bm, const Eigen::MatrixXd& V, const Eigen::VectorXd& evals,
                                      bool top, BoxBound& b,
                                      double known = std::numeric_limits<double>::infinity()) {
  const int n = static_cast<int>(V.rows());
  double eps = 0;  // ‖V̂ᵀV̂ − 1‖∞ ≥ ‖·‖₂ (symmetric)
  for (int k = 0; k < n; ++k) {
    I row(0.0);
    for (int l = 0; l < n; ++l) {
      I s(0.0);
      for (int i = 0; i < n; ++i) s += I(V(i, k)) * I(V(i, l));
      if (k == l) s -= I(1.0);
      row += I(s.mag());
    }
    eps = std::max(eps, row.upper());
  }
  if (!(eps < 0.5)) throw std::runtime_error("eigenvector basis too far from orthogonal");
  const int t = top ? n - 1 : 0;
  GershgorinBound gb = scaled_gershgorin(Bm, n, t, top);
  // the cluster bounds on B (λmin) or on −B in reverse order (λmax = −λmin(−B)); the best is sound
  const std::function<I(int, int)> entry = [&](int i, int j) {
    return top ? -Bm[(n - 1 - i) * n + (n - 1 - j)] : Bm[i * n + j];
  };
  double g = gb.value;
  for (int k = 1; k <= std::min(2, n); ++k) {
    const double low = cluster_lower_bound(entry, n, k);
    g = top ? std::min(g, -low) : std::max(g, low);
  }
  g = top ? std::min(g, known) : std::max(g, -known);
  if (top) {
    // λmax(A) = λmax(B)/θ ≤ g/(1 − ε) for g > 0
    b.upper = g > 0 ? (I(g) / (I(1.0) - I(eps))).upper() : (I(g) / (I(1.0) + I(eps))).upper();
    b.attained = evals(n - 1);
  } else {
    double lo = g >= 0 ? (I(g) / (I(1.0) + I(eps))).lower() : (I(g) / (I(1.0) - I(eps))).lower();
    b.upper = -lo;  // maximise −λmin
    b.attained = -evals(0);
  }
  return gb;
}

/// Entries of M-derived quantities do not depend on the joints up to their smallest index:
/// M_ij = S_iᵀ Ic_max(i,j) S_j (common frame) is invariant when joint l ≤ min(i, j) turns, since
/// that turns S_i, S_j and the composite inertia together. So ∂M_ij/∂q_k, ∂²M_ij/∂q_k∂q_l depend
/// only on q_l for l > min(i, j), and c_ijk, ∂c_ijk/∂q_l only on q_l for l > min(i, j, k).
/// Their gradient components in those joints are exactly 0; the mean-value form uses that.
/// Returns, per entry, the largest joint the entry provably does not depend on (−1: none).
std::vector<int> invariant_up_to(Kind kind, int n) {
  std::vector<int> r;
  switch (kind) {
    case Kind::kg: r.assign(static_cast<std::size_t>(n) * n, -1); break;
    case Kind::kM:  // dM[(k n + i) n + j]
      for (int k = 0; k < n; ++k)
        for (int i = 0; i < n; ++i)
          for (int j = 0; j < n; ++j) r.push_back(std::min(i, j));
      break;
    case Kind::kc1:  // c[(i n + j) n + k]
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j)
          for (int k = 0; k < n; ++k) r.push_back(std::min({i, j, k}));
      break;
    case Kind::kc2:  // dc[((i n + j) n + k) n + l]
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j)
          for (int k = 0; k < n; ++k)
            for (int l = 0; l < n; ++l) r.push_back(std::min({i, j, k}));
      break;
    case Kind::lambda_max:
    case Kind::lambda_min:  // M[i n + j]
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) r.push_back(std::min(i, j));
      break;
  }
  return r;
}

template <int N>
class QuantityEvaluator {
  using G = GradDual<Interval, N>;

 public:
  /// `squares`: bound Σ entry² (the squared Frobenius norm of the whole tensor: Entries gives every
  /// entry once) instead of max |entry|.
  QuantityEvaluator(Kind kind, const ModelTpl<I>& model, std::vector<int> free, const Coordinates& coords,
                    bool squares = false)
      : kind_(kind), n_(model.n), squares_(squares), free_(std::move(free)), invariant_(invariant_up_to(kind, model.n)),
        point_(kind, model, coords), box_(kind, model, coords) {}

  BoxBound operator()(const std::vector<I>& box) {
    const int nf = static_cast<int>(free_.size());
    std::vector<I> qm(n_, I(0.0));
    std::vector<G> qx(n_, G(0.0));
    std::vector<double> at(n_, 0.0), mid(nf);
    for (int f = 0; f < nf; ++f) {
      mid[f] = box[f].mid();
      at[free_[f]] = mid[f];
      qm[free_[f]] = I(mid[f]);
      qx[free_[f]] = G::variable(box[f], f);
    }
    const std::vector<I> fm = point_(qm.data());
    std::vector<G>& fx = box_(qx.data());
    for (std::size_t e = 0; e < fx.size(); ++e)
      if (fx[e].live)
        for (int f = 0; f < nf; ++f)
          if (free_[f] <= invariant_[e]) fx[e].g[f] = I(0.0);
    std::vector<I> offset(nf);
    for (int f = 0; f < nf; ++f) offset[f] = box[f] - I(mid[f]);
    BoxBound b;
    b.at = at;
    if (kind_ == Kind::lambda_max || kind_ == Kind::lambda_min) return eigen_bound(fm, fx, offset, box, b);

    // Mean-value form, intersected with the natural enclosure, entry by entry.
    int best_e = -1;
    if (squares_) {
      // Σ mag(enclosure)² ≥ Σ entry² on the box (interval sums: rounded outward); split where the
      // sum's enclosure is widest
      I sum(0.0), centre(0.0);
      std::vector<double> contrib(nf, 0.0);
      for (std::size_t e = 0; e < fx.size(); ++e) {
        I mvf = fm[e];
        if (fx[e].live)
          for (int f = 0; f < nf; ++f) mvf += fx[e].g[f] * offset[f];
        const double m = intersect(fx[e].v, mvf).mag();
        sum += square(I(m));
        centre += square(I(fm[e].mid()));
        if (fx[e].live)
          for (int f = 0; f < nf; ++f) contrib[f] += m * fx[e].g[f].mag() * box[f].width();
      }
      b.upper = sum.upper();
      b.attained = centre.mid();
      b.split = 0;
      for (int f = 1; f < nf; ++f)
        if (contrib[f] > contrib[b.split]) b.split = f;
      if (nf > 0 && contrib[b.split] == 0)
        for (int f = 1; f < nf; ++f)
          if (box[f].width() > box[b.split].width()) b.split = f;
      return b;
    }
    for (std::size_t e = 0; e < fx.size(); ++e) {
      I mvf = fm[e];
      if (fx[e].live)
        for (int f = 0; f < nf; ++f) mvf += fx[e].g[f] * offset[f];
      I enc = intersect(fx[e].v, mvf);
      double up = enc.mag();
      if (up > b.upper) {
        b.upper = up;
        best_e = static_cast<int>(e);
      }
      b.attained = std::max(b.attained, fm[e].mig());
    }
    b.split = 0;
    double worst = -1;
    for (int f = 0; f < nf; ++f) {
      double contrib = (best_e >= 0 && fx[best_e].live ? fx[best_e].g[f].mag() : 0.0) * box[f].width();
      if (contrib == 0) contrib = 1e-300 * box[f].width();
      if (contrib > worst) {
        worst = contrib;
        b.split = f;
      }
    }
    return b;
  }

 private:
  /// Eigenvalue bounds of M over the box: B = V̂ᵀ M V̂ with V̂ the eigenvectors of M at the
  /// midpoint, entrywise mean-value form, scaled Gershgorin, and Ostrowski's theorem for the
  /// non-orthogonality of V̂: λ_k(V̂ᵀAV̂) = θ_k λ_k(A), θ_k ∈ [1 − ε, 1 + ε], ε ≥ ‖V̂ᵀV̂ − 1‖₂.
  BoxBound& eigen_bound(const std::vector<I>& fm, const std::vector<G>& fx, const std::vector<I>& offset,
                        const std::vector<I>& box, BoxBound& b) const {
    const int n = n_, nf = static_cast<int>(offset.size());
    Eigen::MatrixXd Mm(n, n);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) Mm(i, j) = fm[i * n + j].mid();
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Mm);
    const Eigen::MatrixXd& V = es.eigenvectors();
    const bool top = kind_ == Kind::lambda_max;
    const int t = top ? n - 1 : 0;
    auto congruence = [&](auto entry) {  // V̂ᵀ X V̂ for X_ij = entry(i, j)
      std::vector<I> tmp(n * n), out(n * n);
      for (int i = 0; i < n; ++i)
        for (int k = 0; k < n; ++k) {
          I s(0.0);
          for (int j = 0; j < n; ++j) s += entry(i, j) * I(V(j, k));
          tmp[i * n + k] = s;  // (X V̂)_ik
        }
      for (int k = 0; k < n; ++k)
        for (int l = 0; l < n; ++l) {
          I s(0.0);
          for (int i = 0; i < n; ++i) s += I(V(i, k)) * tmp[i * n + l];
          out[k * n + l] = s;
        }
      return out;
    };
    std::vector<I> Bm = congruence([&](int i, int j) { return fm[i * n + j]; });
    std::vector<I> Bx = congruence([&](int i, int j) { return fx[i * n + j].v; });
    std::vector<std::vector<I>> dB(nf);
    for (int f = 0; f < nf; ++f) {
      dB[f] = congruence([&](int i, int j) { return fx[i * n + j].live ? fx[i * n + j].g[f] : I(0.0); });
      for (int e = 0; e < n * n; ++e) Bm[e] += dB[f][e] * offset[f];
    }
    for (int e = 0; e < n * n; ++e) Bm[e] = intersect(Bm[e], Bx[e]);
    GershgorinBound gb = eigen_from_congruence(Bm, V, es.eigenvalues(), top, b);
    // Split where the bounding disc's row varies most over the box.
    std::vector<double> contrib(nf, 0.0);
    for (int f = 0; f < nf; ++f)
      for (int j = 0; j < n; ++j)
        contrib[f] += dB[f][gb.disc * n + j].mag() * (j == gb.disc ? 1.0 : disc_factor(gb.disc, j, t, gb.s)) * box[f].width();
    b.split = 0;
    for (int f = 1; f < nf; ++f)
      if (contrib[f] > contrib[b.split]) b.split = f;
    if (nf > 0 && contrib[b.split] == 0) {
      for (int f = 1; f < nf; ++f)
        if (box[f].width() > box[b.split].width()) b.split = f;
    }
    return b;
  }

  Kind kind_;
  int n_;
  bool squares_ = false;
  std::vector<int> free_;
  std::vector<int> invariant_;
  Entries<I> point_;
  Entries<G> box_;
};

/// Joints the quantity can depend on. M(q) never depends on q_0 (the CRBA does not read the first
/// joint's rotation: turning the whole chain about a fixed axis leaves joint-space inertia
/// unchanged); g(q) does not either when gravity is parallel to the first joint axis, checked
/// exactly in interval arithmetic.
/// The evaluator for nf free variables, with gradients of exactly that length.
BoxEvaluator make_evaluator(Kind kind, const ModelTpl<I>& model, const std::vector<int>& free, const Coordinates& coords,
                            bool squares = false) {
  switch (free.size()) {
    case 0:
    case 1: return QuantityEvaluator<1>(kind, model, free, coords, squares);
    case 2: return QuantityEvaluator<2>(kind, model, free, coords, squares);
    case 3: return QuantityEvaluator<3>(kind, model, free, coords, squares);
    case 4: return QuantityEvaluator<4>(kind, model, free, coords, squares);
    case 5: return QuantityEvaluator<5>(kind, model, free, coords, squares);
    case 6: return QuantityEvaluator<6>(kind, model, free, coords, squares);
    case 7: return QuantityEvaluator<7>(kind, model, free, coords, squares);
    case 8: return QuantityEvaluator<8>(kind, model, free, coords, squares);
    default: throw std::invalid_argument("too many free joints for the bound search");
  }
}

std::vector<int> free_joints(Kind kind, const ModelTpl<I>& model) {
  std::vector<int> free;
  bool q0 = false;
  if (kind == Kind::kg) {
    Vec3<I> axis = model.R[0].col(2);
    Vec3<I> c = cross(axis, model.gravity);
    auto zero = [](const I& x) { return x.lower() == 0 && x.upper() == 0; };
    q0 = !(zero(c.x) && zero(c.y) && zero(c.z));
  }
  for (int j = q0 ? 0 : 1; j < model.n; ++j) free.push_back(j);
  return free;
}

/// The interpolation rests on M(q) (g(q)) being a trigonometric polynomial of degree ≤ 2 (≤ 1) per
/// joint (trig_poly.hpp); checked at points off the grid against the direct interval evaluation
/// there: the two enclosures must overlap for every entry, else the model is outside what the
/// argument covers.
void check_trig_premise(const std::vector<TrigPoly>& polys, int n,
                        const std::function<std::vector<I>(const std::vector<I>&)>& direct, const char* what) {
  for (int trial = 0; trial < 2; ++trial) {
    std::vector<I> q(n, I(0.0));
    for (int j = 0; j < n; ++j) q[j] = I(0.7 + 1.3 * j + 2.1 * trial - 3.0 * (j % 3));
    const std::vector<I> d = direct(q);
    for (std::size_t e = 0; e < polys.size(); ++e) {
      const I viaPoly = polys[e](q);
      const double tol = 1e-9 * (1 + d[e].mag());
      if (viaPoly.upper() + tol < d[e].lower() || d[e].upper() + tol < viaPoly.lower())
        throw std::runtime_error(std::string(what) + " is not the trigonometric polynomial the bound search assumes");
    }
  }
}

/// M(q)'s entries as trigonometric polynomials of degree ≤ 2 in joints 1..n−1 (row-major),
/// from the interval CRBA on the 5^(n−1) grid; M_ij's coefficients that vary with a joint
/// ≤ min(i, j) are exactly 0 (invariant_up_to).
/// p times the enclosure w, coefficient by coefficient (interval products: sound).
void scale_poly(TrigPoly& p, const I& w) {
  for (I& c : p.c) c = c * w;
}

/// M's entries as trigonometric polynomials, each times s_i s_j when `coords` has a scale (the
/// entries of S M S), after the premise check (which compares with M itself).
std::vector<TrigPoly> mass_matrix_polys(const ModelTpl<I>& model, const SetupDeadline& dl = {},
                                        const Coordinates& coords = {}) {
  const int n = model.n;
  DataTpl<I> data(n);
  std::vector<I> q(n, I(0.0));
  std::vector<int> vars;
  for (int j = 1; j < n; ++j) vars.push_back(j);
  std::vector<TrigPoly> M = interpolate_trig(vars, 2, n * n, [&](const std::vector<I>& th, std::vector<I>& v) {
    dl.check();
    for (std::size_t l = 0; l < vars.size(); ++l) q[vars[l]] = th[l];
    v = mass_matrix(model, data, q.data());
  });
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      std::vector<int> fixed;
      for (int l = 0; l <= std::min(i, j); ++l) fixed.push_back(l);
      drop_dependence(M[i * n + j], fixed);
    }
  check_trig_premise(M, n, [&](const std::vector<I>& qq) { return mass_matrix(model, data, qq.data()); },
                     "M(q) (degree <= 2 per joint)");
  if (!coords.scale.empty()) {
    const std::vector<I> w = tensor_weights(coords, n, 2);
    for (std::size_t e = 0; e < M.size(); ++e) scale_poly(M[e], w[e]);
  }
  return M;
}

/// Eigenvalue bounds of M over a box from the Taylor forms of its entries: B(x) = V̂ᵀ M(c + x) V̂
/// has entries that are fixed linear combinations of M's, so their Taylor expansions are the same
/// combinations of M's expansions (remainders weighted by |V̂_ik V̂_jl|, plus the rounding of the
/// combination); each entry of B is enclosed by its two-sided Taylor bound, then
/// eigen_from_congruence.
class TrigEigenEvaluator {
 public:
  /// Each entry's Taylor form is built on the joints it depends on (M_ij on joints > min(i, j)):
  /// row 0 holds 5^(n−1) coefficients, row i only 5^(n−1−i), so the expansions cost a fraction of
  /// the full tensor's.
  /// `point`: the robot's model in double precision, for the climb of the attained value
  /// (eigen_ascent.hpp); without it the attained value is the best box centre's.
  /// `scale`: the S of the polynomials' S M S (for the climb on the point model).
  TrigEigenEvaluator(const std::vector<TrigPoly>& M, int n, bool top, const Model* point = nullptr,
                     std::vector<double> scale = {})
      : n_(n), top_(top), point_(point ? *point : Model{}), has_point_(point != nullptr), point_data_(point ? n : 1),
        scale_(std::move(scale)) {
    for (int i = 0; i < n; ++i)
      for (int j = i; j < n; ++j) {
        const TrigPoly& full = M[i * n + j];
        const TrigPoly own = compact(full);
        std::vector<int> pos;
        for (int v : own.vars) pos.push_back(static_cast<int>(std::find(full.vars.begin(), full.vars.end(), v) - full.vars.begin()));
        forms_.emplace_back(own);
        bforms_.emplace_back(own);
        positions_.push_back(std::move(pos));
      }
    E_.resize(forms_.size());
    // each entry's ratio index at every Bernstein index J of the box's n − 1 variables
    const int d = n - 1, P = 5;
    long G = 1;
    for (int l = 0; l < d; ++l) G *= P;
    ratio_index_.resize(forms_.size());
    for (std::size_t e = 0; e < forms_.size(); ++e) {
      ratio_index_[e].resize(G);
      for (long J = 0; J < G; ++J) {
        long own = 0, w = 1;
        for (int pos : positions_[e]) {
          long digit = J;
          for (int s = 0; s < pos; ++s) digit /= P;
          own += (digit % P) * w;
          w *= P;
        }
        ratio_index_[e][J] = static_cast<int>(own);
      }
    }
    ratios_.resize(forms_.size());
    ratio_error_.resize(forms_.size());
    ratio_range_.resize(forms_.size());
    family_.n = n;
    family_.count = G;
    family_.ratio.assign(forms_.size(), nullptr);
    family_.error.assign(forms_.size(), 0.0);
    family_.magnitude.assign(forms_.size(), 0.0);
    family_.base = P;
    family_.index.clear();
    for (const auto& ix : ratio_index_) family_.index.push_back(ix.data());
    if (!follows_digits(family_)) throw std::logic_error("mass-matrix ratios do not follow the joints' digits");
    family_.index.assign(forms_.size(), nullptr);
    // Gershgorin over the whole torus with |M_ij| ≤ Σ|a_m| + Σρ_m: λmax ≤ max_i Σ_j that, and
    // λmin ≥ min_i (lower bound of M_ii − Σ_{j≠i} that), M_ii's lower bound by its mean minus the rest
    double hi = -std::numeric_limits<double>::infinity(), lo = std::numeric_limits<double>::infinity();
    for (int i = 0; i < n; ++i) {
      I row(0.0), off(0.0);
      for (int j = 0; j < n; ++j) {
        const I g(forms_[index(std::min(i, j), std::max(i, j))].global_bound());
        row += g;
        if (j != i) off += g;
      }
      hi = std::max(hi, row.upper());
      const TrigPoly& mii = M[i * n + i];
      I mean = mii.c.empty() ? I(0.0) : mii.c[0], rest(0.0);
      for (std::size_t m = 1; m < mii.c.size(); ++m) rest += I(mii.c[m].mag());
      lo = std::min(lo, (mean - rest - off).lower());
    }
    torus_upper_ = hi;
    torus_lower_ = lo;
  }

  /// The box's bound; the attained value climbs from any centre better than the best seen so far.
  BoxBound operator()(const std::vector<I>& box) {
    BoxBound b = evaluate(box);
    if (has_point_ && b.attained > best_seen_ && static_cast<int>(b.at.size()) == n_) {
      std::vector<double> q = b.at;
      const double v = climb_extreme_eigenvalue(point_, point_data_, q, top_, scale_);
      if (v > b.attained) {
        b.attained = v;
        b.at = q;  // (maybe outside the box: the search's attained value is global, the box's bound stays its own)
      }
    }
    best_seen_ = std::max(best_seen_, b.attained);
    return b;
  }

 private:
  BoxBound evaluate(const std::vector<I>& box) {
    const int n = n_, d = static_cast<int>(box.size());
    std::array<double, kMaxTaylorVars> c{}, r{};
    for (int l = 0; l < d; ++l) {
      c[l] = box[l].mid();
      r[l] = detail::next_up(std::max(detail::next_up(box[l].upper() - c[l]), detail::next_up(c[l] - box[l].lower())));
    }
    // Boxes narrow enough for the Bernstein enclosures and not among the narrowest skip the Taylor
    // forms (useless there): the centre matrix comes from point values, the enclosures of B and the
    // split from the ratios alone.
    bool bern = d == n - 1;
    double reach = 0;
    for (int l = 0; l < d; ++l) {
      bern = bern && r[l] <= BernsteinForm::kMaxHalfWidth;
      reach += 2 * r[l];
    }
    // a box still wider than the Bernstein enclosure takes: the Taylor forms are useless there
    // (their remainder grows with (Σ k r)⁴), so it keeps the torus-wide Gershgorin bound and is
    // split in its widest variable at the cost of a point evaluation
    const bool wide = !bern && d == n - 1 && reach > 2 * kTaylorWideReach;  // (as measured: twice trig_max's reach)
    const bool taylor = !wide && (!bern || reach <= kTaylorReach);
    Eigen::MatrixXd Mc(n, n);
    if (taylor) {
      for (std::size_t e = 0; e < forms_.size(); ++e) expand_entry(e, c, r, d);
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) Mc(i, j) = E_[index(std::min(i, j), std::max(i, j))].f0;
    } else {
      for (int i = 0, e = 0; i < n; ++i)
        for (int j = i; j < n; ++j, ++e) {
          Mc(i, j) = Mc(j, i) = bforms_[e].value(own_coords(e, c).data());
        }
    }
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Mc);
    if (wide) {
      BoxBound b;
      b.at.assign(n, 0.0);
      for (int l = 0; l < d; ++l) b.at[l + 1] = c[l];
      b.upper = top_ ? torus_upper_ : -torus_lower_;
      b.attained = top_ ? es.eigenvalues()(n - 1) : -es.eigenvalues()(0);
      b.upper = std::max(b.upper, b.attained);  // (the attained value is a double evaluation)
      b.split = static_cast<int>(std::max_element(r.begin(), r.begin() + d) - r.begin());
      b.parts = BernsteinForm::split_parts(r[b.split]);
      return b;
    }
    const Eigen::MatrixXd& V = es.eigenvectors();
    const double u2 = std::ldexp(1.0, -52) * (2.0 * n * n + 8);
    std::vector<I> Bm(n * n, I(-std::numeric_limits<double>::max(), std::numeric_limits<double>::max()));
    std::vector<TaylorExpansion> Bt(taylor ? n * n : 0);
    if (taylor) {
    // |entry| over the box bound, per entry (shared by every (k, l))
    std::vector<double> xm(forms_.size());
    for (std::size_t e = 0; e < forms_.size(); ++e) {
      const TaylorExpansion& x = E_[e];
      double m = std::fabs(x.f0);
      for (int a = 0; a < d; ++a) {
        m += std::fabs(x.g[a]) * r[a];
        for (int b = a; b < d; ++b) m += std::fabs(x.h[a][b]) * r[a] * r[b];
      }
      xm[e] = m;
    }
    for (int k = 0; k < n; ++k)
      for (int l = k; l < n; ++l) {
        TaylorExpansion t;
        t.d = d;
        double rem = 0, mag = 0;
        // B_kl = Σ_{i≤j} w_ij M_ij, w_ij = V_ik V_jl + V_jk V_il (i < j), V_ik V_il (i = j); M_ij does
        // not depend on positions < i (joints ≤ i), so those components are skipped
        for (int i = 0; i < n; ++i)
          for (int j = i; j < n; ++j) {
            const double wa = V(i, k) * V(j, l), wb = i < j ? V(j, k) * V(i, l) : 0.0;
            const double w = wa + wb, aw = std::fabs(wa) + std::fabs(wb);
            const std::size_t e = static_cast<std::size_t>(index(i, j));
            const TaylorExpansion& x = E_[e];
            t.f0 += w * x.f0;
            for (int a = i; a < d; ++a) {
              t.g[a] += w * x.g[a];
              for (int b = a; b < d; ++b) t.h[a][b] += w * x.h[a][b];
            }
            rem += aw * x.remainder;
            mag += aw * xm[e];
          }
        t.remainder = detail::next_up(detail::next_up(rem * (1 + 1e-12)) + u2 * mag);
        const I enc(-taylor_upper(t, r.data(), -1.0), taylor_upper(t, r.data(), 1.0));
        Bm[k * n + l] = Bm[l * n + k] = enc;
        Bt[k * n + l] = Bt[l * n + k] = t;
      }
    }
    double hull = std::numeric_limits<double>::infinity();
    if (bern && bernstein_entries(c, r, V, Bm)) {  // bern: d = n − 1 and every r_l ≤ kMaxHalfWidth
      // λmax(±V̂ᵀMV̂) at every ratio matrix, peeled from the extreme eigenvector's column
      Eigen::MatrixXd U(n, n);
      for (int k = 0; k < n; ++k) U.col(k) = V.col(top_ ? n - 1 - k : k);
      HullRows rows;
      const double sigma = top_ ? 1.0 : -1.0;
      hull = hull_lambda_max(family_, U, sigma, &rows);
      // rows t and t′ of B over the hull (the disc and the cluster bounds use them, and the split
      // follows the disc: with these rows it took the Panda's λmax{M} to a gap of 0.035 in 40 s,
      // 0.072 without), from the same pass; column m of U is V̂'s column col(m)
      const auto col = [&](int m) { return top_ ? n - 1 - m : m; };
      for (int m = 0; m < rows.lo.rows(); ++m)
        for (int l = 0; l < n; ++l) {
          const double lo = top_ ? rows.lo(m, l) : -rows.hi(m, l), hi = top_ ? rows.hi(m, l) : -rows.lo(m, l);
          narrow(Bm, n, col(m), col(l), lo, hi);
        }
    }
    BoxBound b;
    b.at.assign(n, 0.0);
    for (int l = 0; l < d; ++l) b.at[l + 1] = c[l];
    GershgorinBound gb = eigen_from_congruence(Bm, V, es.eigenvalues(), top_, b, hull);
    // split where the bounding disc's row varies most over the box
    double worst = -1;
    b.split = 0;
    std::array<double, kMaxTaylorVars> sw{};
    if (!taylor) {
      // the entries' ratio steps along each variable, weighted by (|V̂_i,disc| + |V̂_j,disc|)²: every
      // entry in the disc's rows or columns counts (a product weight vanishes for an eigenvector with
      // no component on joint i, and the split then stuck on a variable already split to nothing)
      for (int i = 0, e = 0; i < n; ++i)
        for (int j = i; j < n; ++j, ++e) {
          std::array<double, kMaxTaylorVars> w{};
          BernsteinForm::neighbour_steps(ratios_[e].data(), static_cast<int>(positions_[e].size()), 5, w.data());
          const double v = std::fabs(V(i, gb.disc)) + std::fabs(V(j, gb.disc)), wt = v * v;
          for (std::size_t a = 0; a < positions_[e].size(); ++a) sw[positions_[e][a]] += wt * w[a];
        }
    }
    for (int a = 0; a < d; ++a) {
      double s = 0;
      if (taylor)
        for (int j = 0; j < n; ++j) {
          const TaylorExpansion& t = Bt[gb.disc * n + j];
          s += (std::fabs(t.g[a]) + 2 * std::fabs(t.h[a][a]) * r[a]) * r[a] *
               (j == gb.disc ? 1.0 : disc_factor(gb.disc, j, top_ ? n - 1 : 0, gb.s));
        }
      else
        s = sw[a];
      if (s > worst) {
        worst = s;
        b.split = a;
      }
    }
    b.split = BernsteinForm::split_variable(r.data(), d, b.split);
    b.parts = BernsteinForm::split_parts(r[b.split]);
    return b;
  }

  /// The rational Bernstein ratios of every entry on the box (trig_bernstein.hpp), as the family
  /// of ratio matrices R[J] that hull_lambda_max bounds: on the box every entry of M is the same
  /// convex combination Σ_J λ_J(q) R_ij[J] of its ratios (one weight set per box for all entries),
  /// so M(q) = Σ_J λ_J R[J]. Also narrows the enclosures Bm of B = V̂ᵀ M V̂ by an interval
  /// congruence of the entries' ranges (each between its least and largest ratio ± its error);
  /// the caller narrows rows t and t′ further from the hull. False (nothing set) for a box too
  /// wide for the form.
  bool bernstein_entries(const std::array<double, kMaxTaylorVars>& c, const std::array<double, kMaxTaylorVars>& r,
                         const Eigen::MatrixXd& V, std::vector<I>& Bm) {
    const int n = n_;
    std::vector<double>& rmax = family_.magnitude;
    for (std::size_t e = 0; e < forms_.size(); ++e) {
      if (!bforms_[e].ratios(own_coords(e, c).data(), own_coords(e, r).data(), ratios_[e], ratio_error_[e])) return false;
      double lo = 0, hi = 0;
      BernsteinForm::range(ratios_[e].data(), static_cast<long>(ratios_[e].size()), lo, hi);
      rmax[e] = std::max(std::fabs(lo), std::fabs(hi));
      ratio_range_[e] = {lo, hi};
      family_.ratio[e] = ratios_[e].data();  // (views set per call: the evaluator is copied)
      family_.index[e] = ratio_index_[e].data();
      family_.error[e] = ratio_error_[e];
    }
    // the entries' ranges over the box (each between its least and largest ratio ± its error), as
    // midpoints and radii for the congruence (congruence.hpp: three double products in place of
    // n⁴ interval ones, which had been a third of the Panda's λmax{M} search)
    Eigen::MatrixXd mid(n, n), rad(n, n);
    for (int i = 0, e = 0; i < n; ++i)
      for (int j = i; j < n; ++j, ++e) {
        const auto [a, b] = ratio_range_[e];
        const I range(detail::next_down(a - ratio_error_[e]), detail::next_up(b + ratio_error_[e]));
        const double m = range.mid();
        mid(i, j) = mid(j, i) = m;
        rad(i, j) = rad(j, i) = std::max(detail::next_up(range.upper() - m), detail::next_up(m - range.lower()));
      }
    const CongruenceEnclosure enc = congruence_enclosure(V, mid, rad);
    for (int k = 0; k < n; ++k)
      for (int l = k; l < n; ++l) narrow(Bm, n, k, l, enc.lower(k, l), enc.upper(k, l));
    return true;
  }

  /// x (one per box variable) restricted to entry e's own variables, in their order.
  std::array<double, kMaxTaylorVars> own_coords(std::size_t e, const std::array<double, kMaxTaylorVars>& x) const {
    std::array<double, kMaxTaylorVars> o{};
    for (std::size_t a = 0; a < positions_[e].size(); ++a) o[a] = x[positions_[e][a]];
    return o;
  }

  /// Entry e's expansion on its own variables, scattered into the box's d variables (the others
  /// have zero derivatives: the entry does not depend on them).
  void expand_entry(std::size_t e, const std::array<double, kMaxTaylorVars>& c, const std::array<double, kMaxTaylorVars>& r,
                    int d) {
    const std::vector<int>& pos = positions_[e];
    const int k = static_cast<int>(pos.size());
    forms_[e].expand(own_coords(e, c).data(), own_coords(e, r).data(), own_);
    TaylorExpansion& t = E_[e];
    t = TaylorExpansion{};
    t.d = d;
    t.f0 = own_.f0;
    t.remainder = own_.remainder;
    for (int a = 0; a < k; ++a) {
      t.g[pos[a]] = own_.g[a];
      for (int b = a; b < k; ++b) t.h[std::min(pos[a], pos[b])][std::max(pos[a], pos[b])] = own_.h[a][b];
    }
  }

  int index(int i, int j) const { return i * n_ - i * (i - 1) / 2 + (j - i); }  // (i ≤ j) in the upper triangle, row by row
  int n_;
  bool top_;
  std::vector<TaylorForm> forms_;
  std::vector<BernsteinForm> bforms_;
  double torus_upper_ = 0, torus_lower_ = 0;  ///< Gershgorin bounds of λmax and λmin over the torus
  std::vector<std::vector<int>> ratio_index_;  ///< per entry: its ratio at each Bernstein index J of the box
  std::vector<std::vector<double>> ratios_;
  std::vector<double> ratio_error_;
  std::vector<std::pair<double, double>> ratio_range_;  ///< per entry: its least and largest ratio on the box
  MatrixFamily family_;  ///< the ratio matrices R[J] (views of ratios_ and ratio_index_)
  std::vector<std::vector<int>> positions_;  ///< per entry: its variables' positions among the box's
  std::vector<TaylorExpansion> E_;
  TaylorExpansion own_;
  Model point_;
  bool has_point_;
  DataTpl<double> point_data_;
  std::vector<double> scale_;
  double best_seen_ = -std::numeric_limits<double>::infinity();
};

/// g(q)'s entries as trigonometric polynomials of degree ≤ 1 in the joints `free` (the others
/// provably irrelevant, free_joints), from the interval RNEA on the 3^|free| grid.
/// With a scale in `coords`, g_i is multiplied by s_i (g_x = S g) after the premise check.
std::vector<TrigPoly> gravity_polys(const ModelTpl<I>& model, const std::vector<int>& free, const Coordinates& coords = {}) {
  const int n = model.n;
  DataTpl<I> data(n);
  std::vector<I> q(n, I(0.0));
  std::vector<TrigPoly> g = interpolate_trig(free, 1, n, [&](const std::vector<I>& th, std::vector<I>& v) {
    for (std::size_t l = 0; l < free.size(); ++l) q[free[l]] = th[l];
    v = gravity_torque(model, data, q.data());
  });
  // the polynomials ignore the joints outside `free`, so compare with those at 0
  check_trig_premise(g, n, [&](const std::vector<I>& qq) {
    std::vector<I> z(n, I(0.0));
    for (int j : free) z[j] = qq[j];
    return gravity_torque(model, data, z.data());
  }, "g(q) (degree <= 1 per joint)");
  if (!coords.scale.empty())
    for (int i = 0; i < n; ++i) scale_poly(g[i], I(coords.s(i)));
  return g;
}

/// The entries whose largest magnitude kg, kM, kc1 or kc2 is, as trigonometric polynomials in
/// the joints they can depend on (trig_poly.hpp): M's entries interpolated on the 5^(n−1) grid
/// of joints 1..n−1 (interval CRBA at interval nodes), g's on the 3^d grid of its free joints,
/// then differentiated and combined exactly (interval coefficients).
/// c_ijk = ½(∂M_kj/∂q_i + ∂M_ki/∂q_j − ∂M_ij/∂q_k) as in derivatives.hpp; symmetric in i, j, so
/// only i ≤ j; likewise M_ij with i ≤ j.
/// `weights` (if not null): per entry the number of places it stands in the whole tensor (2 for
/// an entry standing for itself and its mirror under the symmetry i ↔ j, 1 otherwise), so that
/// Σ weight·entry² is the squared Frobenius norm of the tensor.
/// With a scale in `coords` the entries are the scaled model's (coordinates.hpp): g and M scaled
/// (gravity_polys, mass_matrix_polys; `mass_polys` must be S M S then) and each derivative in
/// q_k times s_k, so every entry carries the product of s over its indices.
std::vector<TrigPoly> trig_entries(Kind kind, const ModelTpl<I>& model, const std::vector<int>& free,
                                   const SetupDeadline& dl = {}, const std::vector<TrigPoly>* mass_polys = nullptr,
                                   std::vector<double>* weights = nullptr, const Coordinates& coords = {}) {
  std::vector<double> own_weights;
  std::vector<double>& wt = weights ? *weights : own_weights;
  wt.clear();
  std::vector<TrigPoly> out;
  // entry (i, j, …) stands for itself and, for i ≠ j, its mirror (j, i, …)
  auto add = [&](TrigPoly p, int i, int j) {
    out.push_back(std::move(p));
    wt.push_back(i == j ? 1.0 : 2.0);
  };
  const int n = model.n;
  DataTpl<I> data(n);
  std::vector<I> q(n, I(0.0));
  // ∂/∂x_k = s_k ∂/∂q_k
  auto derivative = [&](const TrigPoly& p, int k) {
    TrigPoly d = rcgain::derivative(p, k);
    if (!coords.scale.empty()) scale_poly(d, I(coords.s(k)));
    return d;
  };
  if (kind == Kind::kg) {
    const std::vector<TrigPoly> g = gravity_polys(model, free, coords);
    // ∂g_i/∂q_j = ∂²U/∂q_i∂q_j = ∂g_j/∂q_i: of a pair of free joints only i ≤ j is searched
    auto is_free = [&](int j) { return std::find(free.begin(), free.end(), j) != free.end(); };
    // (an entry with i not free is 0: ∂g_i/∂q_j = ∂g_j/∂q_i, and g does not depend on q_i)
    for (int i = 0; i < n; ++i)
      for (int j : free)
        if (!is_free(i) || i <= j) add(derivative(g[i], j), i, j);
    return out;
  }
  std::vector<int> vars;
  for (int j = 1; j < n; ++j) vars.push_back(j);
  std::vector<TrigPoly> own;
  if (!mass_polys) own = mass_matrix_polys(model, dl, coords);
  const std::vector<TrigPoly>& M = mass_polys ? *mass_polys : own;
  auto m = [&](int i, int j) -> const TrigPoly& { return M[i * n + j]; };
  // dM[k][i n + j] = ∂M_ij/∂q_k
  std::vector<std::vector<TrigPoly>> dM(n);
  for (int k = 0; k < n; ++k) {
    dl.check();
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) dM[k].push_back(derivative(m(i, j), k));
  }
  // Each entry is kept on the joints it depends on (compact): an entry whose smallest index is m
  // varies only with the joints after m, so it holds 5^(n−1−m) coefficients, not 5^(n−1). The
  // search compacts every polynomial anyway (trig_max.cpp), so the values are the same; what
  // changes is the memory held between set-up and search (7 joints with a payload range: 1.1 GB).
  if (kind == Kind::kM) {
    for (int k : vars)
      for (int i = 0; i < n; ++i)
        for (int j = i; j < n; ++j) add(compact(dM[k][i * n + j]), i, j);
    return out;
  }
  for (int i = 0; i < n; ++i)
    for (int j = i; j < n; ++j)
      for (int k = 0; k < n; ++k) {
        dl.check();
        TrigPoly c = compact(combine({{0.5, &dM[i][k * n + j]}, {0.5, &dM[j][k * n + i]}, {-0.5, &dM[k][i * n + j]}}));
        if (kind == Kind::kc1) add(std::move(c), i, j);
        else
          for (int l : vars) add(compact(derivative(c, l)), i, j);
      }
  return out;
}

BranchAndBoundSummary trig_search(const std::vector<TrigPoly>& fs, int n, const BranchAndBoundOptions& bo) {
  TrigMaxOptions to;
  to.tolerance = bo.tolerance;
  to.max_seconds = bo.max_seconds;
  to.budget = bo.budget;
  to.threads = bo.threads;
  to.progress = bo.progress;
  TrigMaxSummary t = max_abs_over_torus(fs, n, to);
  BranchAndBoundSummary s;
  s.upper = t.upper;
  s.attained = t.attained;
  s.at = t.at;
  s.gap = t.gap;
  s.complete = t.complete;
  s.boxes = t.boxes;
  s.seconds = t.seconds;
  s.absolute_floor = t.absolute_floor;
  return s;
}

}  // namespace

namespace {

std::string method_description(Kind kind, BoundMethod method, Aggregate agg = Aggregate::MaxAbs) {
  const bool eigen = is_eigen(kind);
  const char* domain = "best-first branch and bound over the joint torus [-pi+, pi+]^n";
  if (method == BoundMethod::IntervalDynamics) {
    const std::string what = agg == Aggregate::SumOfSquares
                                 ? "; the sum of squares of the entries' enclosures (squared Frobenius norm)"
                                 : "";
    return std::string(domain) + "; the dynamics in interval-gradient arithmetic, mean-value forms" + what +
           (eigen ? "; eigenvalues by the eigenvectors at the box centre, Ostrowski, scaled Gershgorin and Schur-complement bounds" : "");
  }
  if (eigen)
    return std::string(domain) + "; M(q) as an exact trigonometric polynomial (interval coefficients), third-order "
           "Taylor forms and rational Bernstein enclosures of V^T M V, Ostrowski, scaled Gershgorin and Schur-complement "
           "cluster bounds";
  const std::string poly = std::string(domain) + "; exact trigonometric-polynomial form of " + (kind == Kind::kg ? "g(q)" : "M(q)") +
                           " (interval coefficients)";
  switch (agg) {
    case Aggregate::SumOfSquares:
      return poly + "; the squared Frobenius norm sum_e w_e f_e(q)^2 of the distinct entries f_e (w_e their multiplicity) "
             "bounded on each box by the largest squared norm of the entries' rational Bernstein ratio vectors (the entries "
             "are one convex combination of them) and, on the narrowest boxes, by the second-order Taylor model of the sum "
             "built from the entries' third-order Taylor forms (sound remainder); the square root rounded up";
    case Aggregate::MaxAbs: break;
  }
  return poly + "; rational Bernstein enclosures and third-order Taylor boxes with a sound fourth-order remainder";
}

/// Every number of the interval model must be finite before a search starts: a NaN or ±inf
/// (a degenerate frame, a NaN that bypassed validation) would make every box bound NaN, and a
/// search whose bounds never fall below its threshold does not end.
void check_model_finite(const Robot& robot, const ModelTpl<I>& m) {
  bool ok = true;
  auto f = [&](const I& x) { ok = ok && std::isfinite(x.lower()) && std::isfinite(x.upper()); };
  auto v = [&](const Vec3<I>& x) { f(x.x), f(x.y), f(x.z); };
  auto M = [&](const Mat3<I>& x) {
    for (const auto& row : x.m)
      for (const auto& e : row) f(e);
  };
  for (int i = 0; i < m.n; ++i) {
    M(m.R[i]);
    v(m.p[i]);
    f(m.mass[i]);
    v(m.h[i]);
    M(m.I[i]);
    f(m.armature[i]);
  }
  v(m.gravity);
  if (!ok)
    throw InputError(robot.source, "/joints",
                     "the model has non-finite numbers (frames, inertials or gravity): no bound can be certified; "
                     "check the joint axes, origins and inertials");
}

/// Sanity of one search result: finite, and the bound on the right side of the value attained.
/// A model that evaluates to NaN or ±inf (e.g. a degenerate frame) must never yield a certificate.
void check_finite(const Robot& robot, const BoundConstant& c) {
  const bool finite = std::isfinite(c.bound) && std::isfinite(c.attained);
  const bool ordered = c.is_lower ? c.bound <= c.attained : c.bound >= c.attained;
  if (!finite || !ordered)
    throw InputError(robot.source, "/joints",
                     "the bound search for " + c.name + " produced a non-finite or inconsistent value (bound " +
                         std::to_string(c.bound) + ", attained " + std::to_string(c.attained) +
                         "): the model's dynamics are not finite numbers; check the joint frames and inertials");
}

/// One constant at one payload mass, set up and ready to search: the interval model and, for the
/// trigonometric method, the polynomials (the entries, or M's entries for the eigenvalues). Set-up
/// is done for every search before any search starts, so the time budget goes to the searches.
struct PreparedSearch {
  Kind kind;
  double mass = 0;
  ModelTpl<I> model;
  std::vector<int> free;
  std::vector<TrigPoly> polys;
  Aggregate agg = Aggregate::MaxAbs;
  std::vector<double> weights;  ///< per polynomial, for Aggregate::SumOfSquares
  Model point_model;  ///< the model in double precision (the eigenvalue searches' attained values)
  BoundMethod method = BoundMethod::Trigonometric;  ///< the method actually prepared
  bool setup_timed_out = false;  ///< the time ran out during the trigonometric set-up
  Coordinates coords;            ///< whose model's entries (S M S, S g: coordinates.hpp)
};

/// M(q)'s entry polynomials per payload mass, interpolated once and shared by the set-ups of kM,
/// kc1, kc2 and the eigenvalue searches: the interpolation (5^(n−1) interval CRBA evaluations and
/// their transform) is most of a large robot's set-up (52 % of a random 8-joint robot's, perf),
/// and it was repeated for every constant. Not thread-safe: one per sequential set-up.
class MassPolyCache {
 public:
  /// The polynomials of S M S for the S of `coords` (one S per cache).
  explicit MassPolyCache(Coordinates coords = {}) : coords_(std::move(coords)) {}
  const std::vector<TrigPoly>& get(const ModelTpl<I>& model, double mass, const SetupDeadline& dl) {
    for (const auto& [m, polys] : entries_)
      if (m == mass) return polys;
    entries_.emplace_back(mass, mass_matrix_polys(model, dl, coords_));  // a SetupTimeout leaves no entry
    return entries_.back().second;
  }

 private:
  Coordinates coords_;
  std::vector<std::pair<double, std::vector<TrigPoly>>> entries_;
};

/// How the constant `kind` in `form` is searched: the paper's form maximises |entry| (MaxAbs),
/// the norm form a squared Frobenius norm (SumOfSquares). For kg the Frobenius norm of the
/// symmetric ∂g/∂q bounds the spectral norm Property 2 needs: on the UR5 it is 1.5 % above it
/// (62.95 against 62.00), and it is searched to 1e-3 in 4 s on the Panda, where the eigenvalue
/// search of the spectral norm (∂g/∂q lacks the digit structure that M's hull bound uses) was
/// still at a gap of 0.58 after 60 s.
Aggregate aggregate(Kind kind, BoundForm form) {
  return is_eigen(kind) || form == BoundForm::Paper ? Aggregate::MaxAbs : Aggregate::SumOfSquares;
}

/// Sets up the search of one constant at one payload mass. When the
/// trigonometric set-up would run past `deadline` it is abandoned and the search falls back to the
/// interval dynamics (which needs no set-up), so the command's time limit holds whatever the
/// robot's size. `cache` (may be null) shares M's polynomials.
PreparedSearch prepare_search(const Robot& robot, Kind kind, double mass, BoundMethod method, BoundForm form,
                              const Coordinates& coords, const SetupDeadline& dl, MassPolyCache* cache = nullptr) {
  PreparedSearch p{kind, mass, build_model<I>(robot, I(mass)), {}, {}, Aggregate::MaxAbs, {}, build_model<double>(robot, mass),
                   method, false, coords};
  check_model_finite(robot, p.model);
  p.free = free_joints(kind, p.model);
  p.agg = aggregate(kind, form);
  if (method == BoundMethod::Trigonometric) {
    try {
      const std::vector<TrigPoly>* M = cache && kind != Kind::kg ? &cache->get(p.model, mass, dl) : nullptr;
      if (is_eigen(kind)) p.polys = M ? *M : mass_matrix_polys(p.model, dl, coords);
      else if (p.agg == Aggregate::SumOfSquares) {
        // equal entries (up to sign and rounding) merged, their weights added: Σ w f² is unchanged
        // but for the hull of the merged coefficients, which encloses each member
        std::vector<double> w;
        const std::vector<TrigPoly> all = trig_entries(kind, p.model, p.free, dl, M, &w, coords);
        std::vector<int> into;
        p.polys = merge_equal_up_to_sign(all, 1e-12, nullptr, &into);
        p.weights.assign(p.polys.size(), 0.0);
        for (std::size_t e = 0; e < all.size(); ++e) p.weights[static_cast<std::size_t>(into[e])] += w[e];
      } else p.polys = trig_entries(kind, p.model, p.free, dl, M, nullptr, coords);
    } catch (const SetupTimeout&) {
      p.polys.clear();
      p.weights.clear();
      p.method = BoundMethod::IntervalDynamics;
      p.setup_timed_out = true;
    }
  }
  return p;
}

BranchAndBoundSummary run_search(const PreparedSearch& p, const BranchAndBoundOptions& bo) {
  const BoundMethod method = p.method;
  const std::vector<I> domain(p.free.size(), torus_interval());  // [−π⁺, π⁺] ⊇ [−π, π]
  const bool eigen = is_eigen(p.kind);
  const bool squares = p.agg == Aggregate::SumOfSquares;
  if (method == BoundMethod::IntervalDynamics)
    return maximize(domain, [&] { return make_evaluator(p.kind, p.model, p.free, p.coords, squares); }, bo);
  if (squares) {
    SumOfSquaresOptions so;
    so.free = p.free;
    so.n_joints = p.model.n;
    so.tail_fraction = bo.tolerance / 4;  // at most a quarter of the gap the search is asked to close
    BranchAndBoundSummary s = max_sum_of_squares(p.polys, p.weights, so, bo);
    if (!s.complete) {
      // A search the time limit stopped is capped by F ≤ (Σ w)·max_e f_e², the entries' largest
      // magnitude from their own (fast) search: √(Σ w) ≤ n^{k/2} for a k-index tensor, at most the
      // paper's factor, so the norm form stays below the paper's form of the same search. Its time:
      // a tenth of the call's limit, at most 1 s.
      BranchAndBoundOptions cap = bo;
      cap.budget = nullptr;
      cap.progress = {};
      cap.max_seconds = std::min(1.0, std::isfinite(bo.max_seconds) ? 0.1 * bo.max_seconds : 1.0);
      const BranchAndBoundSummary m = trig_search(p.polys, p.model.n, cap);
      I W(0.0);
      for (double w : p.weights) W += I(w);
      const double capF = (W * square(I(m.upper))).upper();
      if (capF < s.upper) {
        s.upper = std::max(capF, s.attained);
        s.gap = s.attained != 0 ? (s.upper - s.attained) / std::fabs(s.attained) : s.upper - s.attained;
      }
    }
    return s;
  }
  if (!eigen) return trig_search(p.polys, p.model.n, bo);
  // half the circle for each joint whose half turn leaves the spectrum (nearly) unchanged
  std::vector<I> half = domain;
  I slack(0.0);
  for (const HalfTurn& h : half_turn_symmetries(p.polys, p.model.n, bo.tolerance)) {
    const auto at = std::find(p.free.begin(), p.free.end(), h.joint);
    if (at == p.free.end()) continue;
    half[at - p.free.begin()] = torus_interval() / I(2.0);  // [−π⁺/2, π⁺/2]: with its half turn, every angle
    slack += I(h.slack);
  }
  BranchAndBoundSummary s =
      maximize(half, [&] {
        return BoxEvaluator(TrigEigenEvaluator(p.polys, p.model.n, p.kind == Kind::lambda_max, &p.point_model, p.coords.scale));
      }, bo);
  if (slack.upper() > 0) {
    s.upper = (I(s.upper) + slack).upper();
    s.gap = s.attained != 0 ? (s.upper - s.attained) / std::fabs(s.attained) : s.upper - s.attained;
    s.complete = s.complete && s.upper - s.attained <= bo.tolerance * std::fabs(s.attained) + s.absolute_floor;
  }
  return s;
}

/// The payload masses a constant is searched at: all six quantities are affine in the payload mass
/// (dynamics are linear in the inertial parameters); |·| and λmax are convex and λmin concave in it,
/// so the extremes over a mass range are taken at its ends.
std::vector<double> search_masses(const Robot& robot) {
  std::vector<double> masses{robot.payload.present ? robot.payload.mass_min : 0.0};
  if (robot.payload.is_range()) masses.push_back(robot.payload.mass_max);
  return masses;
}

int thread_count(const BoundsOptions& o) {
  return o.threads > 0 ? o.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

using Clock = std::chrono::steady_clock;

double seconds_left(const BoundsOptions& o, Clock::time_point start) {
  return std::max(0.0, o.max_seconds - std::chrono::duration<double>(Clock::now() - start).count());
}

/// The relative tolerance a constant is searched to: λm{M} is searched to its own tolerance when
/// one is asked for, else only until its lower bound is positive (a gap below 1/2 proves it).
double tolerance_for(Kind kind, const BoundsOptions& o) {
  if (kind != Kind::lambda_min) return o.tolerance;
  return o.lambda_min_tolerance ? *o.lambda_min_tolerance : 0.5;
}

/// λm{M} when only M ≻ 0 is asked for and the pivot bound proves it: no search. The certified
/// lower bound is M ⪰ diag(Jm G²) (the links' part is positive semidefinite); the attained value is
/// the smallest λmin(M(q)) over q = 0 and a fixed quasi-random set of 64 points (double precision).
BoundConstant positivity_only(const Robot& robot, const PositivityProof& proof, const Coordinates& coords) {
  const int n = robot.dof();
  BoundConstant c;
  c.name = "lambda_min_M";
  c.is_lower = true;
  c.target = "positivity";
  const Model model = build_model<double>(robot, robot.payload.present ? robot.payload.mass_min : 0.0);
  const ModelTpl<I> im = build_model<I>(robot, I(robot.payload.present ? robot.payload.mass_min : 0.0));
  // S M S ⪰ S diag(Jm G²) S
  double floor = std::numeric_limits<double>::infinity();
  for (int i = 0; i < n; ++i) floor = std::min(floor, (square(I(coords.s(i))) * im.armature[i]).lower());
  c.bound = std::max(0.0, floor);
  DataTpl<double> data(n);
  std::vector<double> q(n, 0.0);
  c.attained = std::numeric_limits<double>::infinity();
  for (int s = 0; s <= 64; ++s) {
    for (int j = 0; j < n; ++j) {
      // additive recurrence with the square roots of the primes: evenly spread, reproducible
      static const double kRoots[] = {1.4142135623730951, 1.7320508075688772, 2.2360679774997898, 2.6457513110645907,
                                      3.3166247903554, 3.605551275463989, 4.123105625617661, 4.358898943540674};
      const double frac = s * kRoots[j % 8] - std::floor(s * kRoots[j % 8]);
      q[j] = s == 0 ? 0.0 : -M_PI + 2 * M_PI * frac;
    }
    const std::vector<double>& M = mass_matrix(model, data, q.data());
    Eigen::MatrixXd A(n, n);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) A(i, j) = coords.s(i) * M[i * n + j] * coords.s(j);
    const double lmin = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(A, Eigen::EigenvaluesOnly).eigenvalues()(0);
    if (lmin < c.attained) {
      c.attained = lmin;
      c.at_q = q;
    }
  }
  c.at_mass = robot.payload.present ? robot.payload.mass_min : 0.0;
  const double excess = std::fabs(c.attained - c.bound);
  c.gap = c.attained != 0 ? excess / std::fabs(c.attained) : excess;
  c.complete = proof.proved;
  c.method = "M(q) positive definite for every q by the pivot bound (innovations factorization): every pivot >= " +
             std::to_string(proof.min_pivot) + " kg m^2 (joint " + std::to_string(proof.joint) +
             "); lambda_min(M) not searched (no tolerance asked: the certificate needs only M > 0); lower bound "
             "min_i Jm_i G_i^2 (M >= diag(Jm G^2)); attained: the smallest over 65 fixed sample points";
  return c;
}

/// The options of the search of preps[m] of a constant, all but its time limit. A sum of squares
/// F is searched to the relative gap 2·tol: √F's gap is then at most tol (√(1 + 2t) ≤ 1 + t).
BranchAndBoundOptions search_options(const std::string& name, const PreparedSearch& p, int n, std::size_t m,
                                     std::size_t count, const BoundsOptions& options) {
  const Kind kind = kind_of(name);
  BranchAndBoundOptions bo;
  const bool squares = p.agg == Aggregate::SumOfSquares;
  bo.tolerance = tolerance_for(kind, options) * (squares ? 2 : 1);
  bo.threads = thread_count(options);
  if (options.progress) {
    // back to the constant's sign and scale
    const double scale = form_scale(kind, options.form, n);
    const std::string shown = count > 1 ? name + " [" + std::to_string(m + 1) + "/" + std::to_string(count) + "]" : name;
    bo.progress = [progress = options.progress, kind, scale, shown, squares](double u, double a, std::size_t open) {
      if (kind == Kind::lambda_min) progress(shown, -u, -a, open);
      else if (squares) progress(shown, std::sqrt(std::max(u, 0.0)), std::sqrt(std::max(a, 0.0)), open);
      else progress(shown, u * scale, a * scale, open);
    };
  }
  return bo;
}

/// The certified constant from its searches, one per prepared mass (`seconds`: their time).
BoundConstant combine_searches(const Robot& robot, const std::string& name, const std::vector<PreparedSearch>& preps,
                               const std::vector<BranchAndBoundSummary>& results, const BoundsOptions& options,
                               double seconds) {
  const Kind kind = kind_of(name);
  const int n = robot.dof();
  BoundConstant out;
  out.name = name;
  out.is_lower = kind == Kind::lambda_min;
  out.form = options.form;
  bool first = true;
  bool searches_complete = true;
  const double scale = form_scale(kind, options.form, n);
  for (std::size_t m = 0; m < preps.size(); ++m) {
    const PreparedSearch& p = preps[m];
    BranchAndBoundSummary s = results[m];
    if (p.agg == Aggregate::SumOfSquares) {
      // √ is correctly rounded: its next double up bounds √(upper); the floor scales by d√F/dF
      const double root = std::sqrt(std::max(s.upper, 0.0));
      s.absolute_floor = root > 0 ? s.absolute_floor / (2 * root) : 0.0;
      s.upper = detail::next_up(root);
      s.attained = std::sqrt(std::max(s.attained, 0.0));
    }
    double bound = kind == Kind::lambda_min ? -s.upper : mul_up(s.upper, scale);
    if (kind == Kind::lambda_min) {
      // M = D + M_links with D = diag(Jm G²) ⪰ 0 and M_links = Σ Jᵀ (spatial inertia) J ⪰ 0 (the
      // inertias are validated physical), so λmin(M) ≥ min_i D_ii: a floor the search may not reach.
      // (in coordinates x: S M S ⪰ S D S)
      double floor = std::numeric_limits<double>::infinity();
      for (int i = 0; i < n; ++i) floor = std::min(floor, (square(I(p.coords.s(i))) * p.model.armature[i]).lower());
      bound = std::max(bound, floor);
    }
    double attained = kind == Kind::lambda_min ? -s.attained : s.attained * scale;
    bool better = first || (kind == Kind::lambda_min ? bound < out.bound : bound > out.bound);
    bool better_att = first || (kind == Kind::lambda_min ? attained < out.attained : attained > out.attained);
    if (better) out.bound = bound;
    if (better_att) {
      out.attained = attained;
      out.at_q = s.at;
      out.at_mass = p.mass;
    }
    searches_complete = searches_complete && s.complete;
    out.absolute_floor = std::max(out.absolute_floor, s.absolute_floor * scale);
    out.boxes += s.boxes;
    out.free_joints = p.free;
    first = false;
  }
  check_finite(robot, out);
  out.method = method_description(kind, options.method, preps.front().agg);
  for (const PreparedSearch& p : preps)
    if (p.setup_timed_out) {
      out.method = method_description(kind, BoundMethod::IntervalDynamics, p.agg) +
                   " (the time limit ran out while setting up the trigonometric form)";
      searches_complete = false;
    }
  const double excess = std::fabs(out.bound - out.attained);
  out.gap = out.attained != 0 ? excess / std::fabs(out.attained) : excess;
  // complete means the asked tolerance is met, not merely that no time limit struck
  out.complete = searches_complete && excess <= tolerance_for(kind, options) * std::fabs(out.attained) + out.absolute_floor;
  if (kind == Kind::lambda_min && !options.lambda_min_tolerance) {
    out.target = "positivity";
    out.complete = out.bound > 0;  // the search was only asked to prove M ≻ 0
  }
  out.seconds = seconds;
  return out;
}

/// Searches the prepared masses of one constant, one after another, each within an even share of
/// the budget left at `start` + max_seconds, and combines them into the certified constant.
BoundConstant search_constant(const Robot& robot, const std::string& name, const std::vector<PreparedSearch>& preps,
                              const BoundsOptions& options, Clock::time_point start) {
  const auto t0 = Clock::now();
  std::vector<BranchAndBoundSummary> results;
  for (std::size_t m = 0; m < preps.size(); ++m) {
    BranchAndBoundOptions bo = search_options(name, preps[m], robot.dof(), m, preps.size(), options);
    bo.max_seconds = seconds_left(options, start) / static_cast<double>(preps.size() - m);
    results.push_back(run_search(preps[m], bo));
  }
  return combine_searches(robot, name, preps, results, options, std::chrono::duration<double>(Clock::now() - t0).count());
}

/// Every constant's searches (preps[k], one per mass) within the budget left at `start` +
/// max_seconds, one search at a time with all threads. A first pass gives each search an even
/// share of the time left; later passes share what is left among the searches still open, which
/// resume where they paused (search_budget.hpp), so that time one search does not need goes to
/// another instead of being lost. (On a random 7-joint robot, seed 3 at 1e-3, kg needed 17 s
/// against a first share of 11 s that the other constants, done in 5–12 s, left unused.)
std::vector<BoundConstant> search_constants(const Robot& robot, const std::vector<std::string>& names,
                                            const std::vector<std::vector<PreparedSearch>>& preps,
                                            const BoundsOptions& options, Clock::time_point start) {
  struct Job {
    std::size_t constant = 0;  ///< its index in `names`; its payload masses in order (results are read in job order)
    SearchBudget budget;
    BranchAndBoundSummary result;
    std::exception_ptr error;
    std::thread thread;
  };
  std::vector<std::unique_ptr<Job>> jobs;
  for (std::size_t k = 0; k < names.size(); ++k)
    for (std::size_t m = 0; m < preps[k].size(); ++m) {
      auto job = std::make_unique<Job>();
      job->constant = k;
      BranchAndBoundOptions bo = search_options(names[k], preps[k][m], robot.dof(), m, preps[k].size(), options);
      bo.budget = &job->budget;
      Job* j = job.get();
      const PreparedSearch* p = &preps[k][m];
      j->thread = std::thread([j, p, bo] {
        j->budget.begin();
        try {
          j->result = run_search(*p, bo);
        } catch (...) {
          j->error = std::current_exception();
        }
        j->budget.done();
      });
      jobs.push_back(std::move(job));
    }
  for (bool first = true;; first = false) {
    std::vector<Job*> open;
    for (const auto& j : jobs)
      if (!j->budget.is_done()) open.push_back(j.get());
    if (open.empty() || (!first && seconds_left(options, start) < 1e-3)) break;
    for (std::size_t i = 0; i < open.size(); ++i)
      open[i]->budget.grant(seconds_left(options, start) / static_cast<double>(open.size() - i));
  }
  for (const auto& j : jobs) {
    j->budget.finish();  // a search still paused stops with its sound bound
    j->thread.join();
  }
  for (const auto& j : jobs)
    if (j->error) std::rethrow_exception(j->error);
  std::vector<BoundConstant> out;
  for (std::size_t k = 0; k < names.size(); ++k) {
    std::vector<BranchAndBoundSummary> results;
    double seconds = 0;
    for (const auto& j : jobs)
      if (j->constant == k) {
        results.push_back(j->result);
        seconds += j->budget.seconds_used();
      }
    out.push_back(combine_searches(robot, names[k], preps[k], results, options, seconds));
  }
  return out;
}

void check_dof(const Robot& robot, const BoundsOptions& o) {
  if (robot.dof() > kMaxGradient)
    throw InputError(robot.source, "/joints", "bounds support at most " + std::to_string(kMaxGradient) + " joints");
  if (!o.coordinates.scale.empty() && static_cast<int>(o.coordinates.scale.size()) != robot.dof())
    throw std::invalid_argument("bounds options: the coordinates' scale has " + std::to_string(o.coordinates.scale.size()) +
                                " entries for a robot of " + std::to_string(robot.dof()) + " joints");
}

std::vector<PreparedSearch> prepare_constant(const Robot& robot, const std::string& name, const BoundsOptions& o,
                                             Clock::time_point start, MassPolyCache* cache = nullptr) {
  SetupDeadline dl;
  if (std::isfinite(o.max_seconds) && o.max_seconds < 1e9)
    dl.at = start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o.max_seconds));
  std::vector<PreparedSearch> preps;
  for (double mass : search_masses(robot))
    preps.push_back(prepare_search(robot, kind_of(name), mass, o.method, o.form, o.coordinates, dl, cache));
  return preps;
}

/// One constant within the budget that started at `start` (set-up included in its seconds).
BoundConstant bound_within(const Robot& robot, const std::string& name, const BoundsOptions& options, Clock::time_point start) {
  const auto t0 = Clock::now();
  const std::vector<PreparedSearch> preps = prepare_constant(robot, name, options, start);
  BoundConstant c = search_constant(robot, name, preps, options, start);
  c.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return c;
}

}  // namespace

const char* to_string(BoundForm form) { return form == BoundForm::Paper ? "paper" : "norm"; }

BoundForm bound_form_from_string(const std::string& name) {
  if (name == "paper") return BoundForm::Paper;
  if (name == "norm") return BoundForm::Norm;
  throw std::invalid_argument("unknown bound form '" + name + "' (paper or norm)");
}

const char* form_summary(BoundForm form) {
  return form == BoundForm::Paper ? "n^k times the largest entry (the paper's (8)-(9))"
                                  : "the largest Frobenius norms of dg/dq, dM/dq, c, dc/dq";
}

std::string constant_definition(const std::string& name, BoundForm form) {
  const Kind kind = kind_of(name);
  const bool paper = form == BoundForm::Paper;
  switch (kind) {
    case Kind::kg: return paper ? "n * max over q, i, j of |dg_i/dq_j| (the paper's (8))" : "max over q of the Frobenius norm of dg/dq (an upper bound of its spectral norm, which Property 2 needs)";
    case Kind::kM: return paper ? "n^2 * max over q, i, j, k of |dM_ij/dq_k| (the paper's (9))" : "max over q of the Frobenius norm of the tensor dM_ij/dq_k";
    case Kind::kc1: return paper ? "n^2 * max over q, i, j, k of |c_ijk| (the paper's (9))" : "max over q of the Frobenius norm of the Christoffel symbols c_ijk";
    case Kind::kc2: return paper ? "n^3 * max over q, i, j, k, l of |dc_ijk/dq_l| (the paper's (9))" : "max over q of the Frobenius norm of the tensor dc_ijk/dq_l";
    case Kind::lambda_max: return "max over q of the largest eigenvalue of M(q)";
    case Kind::lambda_min: return "min over q of the smallest eigenvalue of M(q)";
  }
  return "";
}

bool BoundsOptions::is_valid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (!(tolerance >= 1e-12 && tolerance <= 1)) return fail("tol (tolerance) must be a number in [1e-12, 1]");
  if (!(max_seconds > 0)) return fail("max_seconds must be > 0 (infinity: no limit)");
  if (lambda_min_tolerance && !(*lambda_min_tolerance >= 1e-12 && *lambda_min_tolerance <= 1))
    return fail("lambda_min_tolerance must be a number in [1e-12, 1]");
  if (threads < 0 || threads > kMaxThreads)
    return fail("threads must be in [0, " + std::to_string(kMaxThreads) + "] (0: all cores)");
  return true;
}

namespace {
void check_options(const BoundsOptions& o) {
  std::string why;
  if (!o.is_valid(&why)) throw std::invalid_argument("bounds options: " + why);
}
}  // namespace

BoundConstant compute_bound(const Robot& robot, const std::string& name, const BoundsOptions& options) {
  const auto start = Clock::now();
  check_options(options);
  check_dof(robot, options);
  return bound_within(robot, name, options, start);
}

PositivityProof mass_matrix_pivots(const Robot& robot) {
  const ModelTpl<I> m = build_model<I>(robot, I(robot.payload.present ? robot.payload.mass_min : 0.0));
  PositivityProof p;
  p.min_pivot = std::numeric_limits<double>::infinity();
  for (int i = 0; i < m.n; ++i) {
    // z_iᵀ I_i z_i with I_i about B_i's origin, which lies on joint i's axis z (model.hpp)
    const double d = (m.I[i].m[2][2] + m.armature[i]).lower();
    if (!(d >= p.min_pivot)) {
      p.min_pivot = d;
      p.joint = i;
    }
  }
  p.proved = m.n > 0 && p.min_pivot > 0;
  return p;
}

bool BoundsReport::mass_matrix_positive() const {
  if (positivity.proved) return true;
  for (const auto& c : constants)
    if (c.name == "lambda_min_M") return c.bound > 0;
  return false;
}

std::vector<std::string> BoundsReport::incomplete() const {
  std::vector<std::string> r;
  for (const auto& c : constants)
    if (!c.complete) r.push_back(c.name);
  return r;
}

bool BoundsReport::complete() const {
  for (const auto& c : constants)
    if (!c.complete) return false;
  return true;
}

const BoundConstant& BoundsReport::get(const std::string& name) const {
  for (const auto& c : constants)
    if (c.name == name) return c;
  throw std::out_of_range("no bound constant " + name);
}

BoundsReport compute_bounds(const Robot& robot, const BoundsOptions& options) {
  const auto start = Clock::now();
  check_options(options);
  check_dof(robot, options);
  BoundsReport r;
  r.tolerance = options.tolerance;
  r.method = options.method;
  r.form = options.form;
  r.coordinates = options.coordinates;
  r.lambda_min_tolerance = options.lambda_min_tolerance;
  r.positivity = mass_matrix_pivots(robot);
  std::vector<std::string> names{"kg", "kM", "kc1", "kc2", "lambda_max_M", "lambda_min_M"};
  r.constants.resize(names.size());
  // λm{M} needs no search when only positivity is asked for and the pivots prove it
  const bool skip_lambda_min = !options.lambda_min_tolerance && r.positivity.proved;
  if (skip_lambda_min) {
    r.constants.back() = positivity_only(robot, r.positivity, options.coordinates);
    names.pop_back();
  }
  const int threads = thread_count(options);
  // One budget for the whole call: every search is set up first, then the searches
  // share what is left; a search stopped by it keeps a sound bound (complete = false).
  if (robot.dof() <= 4 && threads > 1) {
    // Small robots: each search is cheap per box, so run the constants side by side, one thread
    // each, costliest (kc2) first.
    BoundsOptions one = options;
    one.threads = 1;
    std::vector<std::size_t> order;
    for (std::size_t k : {3, 1, 2, 5, 4, 0})
      if (k < names.size()) order.push_back(k);
    std::atomic<std::size_t> next{0};
    std::vector<std::exception_ptr> errors(threads);
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t)
      pool.emplace_back([&, t] {
        try {
          for (std::size_t k; (k = next++) < order.size();) r.constants[order[k]] = bound_within(robot, names[order[k]], one, start);
        } catch (...) {
          errors[t] = std::current_exception();
        }
      });
    for (auto& th : pool) th.join();
    for (auto& e : errors)
      if (e) std::rethrow_exception(e);
  } else {
    // Large robots: everything set up first, then one search at a time with the boxes evaluated
    // in parallel, the time shared as search_constants says.
    std::vector<std::vector<PreparedSearch>> preps;
    {
      MassPolyCache cache(options.coordinates);  // released before the searches
      for (const auto& name : names) preps.push_back(prepare_constant(robot, name, options, start, &cache));
    }
    const std::vector<BoundConstant> found = search_constants(robot, names, preps, options, start);
    std::copy(found.begin(), found.end(), r.constants.begin());
  }
  for (BoundConstant& c : r.constants) c.form = options.form;
  const BoundConstant& lmin = r.constants.back();
  // proven singular: some q where λmin(M) is (numerically) zero or negative
  if (!r.mass_matrix_positive() && lmin.attained <= std::max(lmin.absolute_floor, 1e-12 * r.get("lambda_max_M").attained))
    throw InputError(robot.source, "/joints",
                     "the inertia matrix M(q) is singular or indefinite: lambda_min(M) = " + std::to_string(lmin.attained) +
                         " at the sampled configuration (every joint must move some mass or inertia about its axis)");
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r;
}

}  // namespace rcgain
