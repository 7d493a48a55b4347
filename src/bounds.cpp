// Certified bound constants (bounds.hpp): evaluators for the branch and bound.
#include "rcgain/bounds.hpp"

#include <algorithm>
#include <atomic>
#include <exception>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <thread>

#include <Eigen/Eigenvalues>

#include "rcgain/branch_and_bound.hpp"
#include "rcgain/derivatives.hpp"
#include "rcgain/error.hpp"
#include "rcgain/grad_dual.hpp"
#include "rcgain/interval.hpp"
#include "rcgain/model.hpp"

namespace rcgain {

namespace {

using I = Interval;

enum class Kind { kg, kM, kc1, kc2, lambda_max, lambda_min };

Kind kind_of(const std::string& name) {
  if (name == "kg") return Kind::kg;
  if (name == "kM") return Kind::kM;
  if (name == "kc1") return Kind::kc1;
  if (name == "kc2") return Kind::kc2;
  if (name == "lambda_max_M") return Kind::lambda_max;
  if (name == "lambda_min_M") return Kind::lambda_min;
  throw std::invalid_argument("unknown bound constant " + name);
}

/// The factor n^p in front of the maximum (PAPER.md (8)–(9)); 1 for the eigenvalues.
int scale_power(Kind k) {
  switch (k) {
    case Kind::kg: return 1;
    case Kind::kM:
    case Kind::kc1: return 2;
    case Kind::kc2: return 3;
    default: return 0;
  }
}

/// The entries whose largest magnitude the constant is, evaluated in scalar B at q:
/// ∂g_i/∂q_j (kg), ∂M_ij/∂q_k (kM), c_ijk (kc1), ∂c_ijk/∂q_l (kc2), M_ij (eigenvalues).
template <class B>
class Entries {
 public:
  Entries(Kind kind, const ModelTpl<I>& model)
      : kind_(kind), n_(model.n), model_(model.template cast<B>()), der_(model_), data_(model.n) {}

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
    return out_;
  }

 private:
  Kind kind_;
  int n_;
  ModelTpl<B> model_;
  DynamicsDerivatives<B> der_;
  DataTpl<B> data_;
  std::vector<B> M_, dM_, d2M_, g_, out_;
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
  QuantityEvaluator(Kind kind, const ModelTpl<I>& model, std::vector<int> free)
      : kind_(kind), n_(model.n), free_(std::move(free)), invariant_(invariant_up_to(kind, model.n)), point_(kind, model),
        box_(kind, model) {}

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
    // ε = ‖V̂ᵀV̂ − 1‖∞ ≥ ‖·‖₂ (symmetric)
    double eps = 0;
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
    GershgorinBound gb = scaled_gershgorin(Bm, n, t, top);
    const double g = gb.value;
    // Split where the bounding disc's row varies most over the box.
    std::vector<double> contrib(nf, 0.0);
    for (int f = 0; f < nf; ++f)
      for (int j = 0; j < n; ++j)
        contrib[f] += dB[f][gb.disc * n + j].mag() * (j == gb.disc ? 1.0 : disc_factor(gb.disc, j, t, gb.s)) * box[f].width();
    if (top) {
      // λmax(A) = λmax(B)/θ ≤ g/(1 − ε) for g > 0
      b.upper = g > 0 ? (I(g) / (I(1.0) - I(eps))).upper() : (I(g) / (I(1.0) + I(eps))).upper();
      b.attained = es.eigenvalues()(n - 1);
    } else {
      double lo = g >= 0 ? (I(g) / (I(1.0) + I(eps))).lower() : (I(g) / (I(1.0) - I(eps))).lower();
      b.upper = -lo;  // maximise −λmin
      b.attained = -es.eigenvalues()(0);
    }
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
BoxEvaluator make_evaluator(Kind kind, const ModelTpl<I>& model, const std::vector<int>& free) {
  switch (free.size()) {
    case 0:
    case 1: return QuantityEvaluator<1>(kind, model, free);
    case 2: return QuantityEvaluator<2>(kind, model, free);
    case 3: return QuantityEvaluator<3>(kind, model, free);
    case 4: return QuantityEvaluator<4>(kind, model, free);
    case 5: return QuantityEvaluator<5>(kind, model, free);
    case 6: return QuantityEvaluator<6>(kind, model, free);
    case 7: return QuantityEvaluator<7>(kind, model, free);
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

}  // namespace

BoundConstant compute_bound(const Robot& robot, const std::string& name, const BoundsOptions& options) {
  const Kind kind = kind_of(name);
  const int n = robot.dof();
  std::vector<double> masses{robot.payload.present ? robot.payload.mass_min : 0.0};
  // All six quantities are affine in the payload mass (dynamics are linear in the inertial
  // parameters); |·| and λmax are convex and λmin concave in it, so the extremes over a mass range
  // are taken at its ends.
  if (robot.payload.is_range()) masses.push_back(robot.payload.mass_max);
  if (static_cast<int>(robot.joints.size()) > kMaxGradient)
    throw InputError(robot.source, "/joints", "bounds support at most " + std::to_string(kMaxGradient) + " joints");

  BoundConstant out;
  out.name = name;
  out.is_lower = kind == Kind::lambda_min;
  const auto start = std::chrono::steady_clock::now();
  bool first = true;
  for (double mass : masses) {
    ModelTpl<I> model = build_model<I>(robot, I(mass));
    std::vector<int> free = free_joints(kind, model);
    std::vector<I> domain(free.size(), I(-M_PI, M_PI));  // contains the torus [−π, π]
    BranchAndBoundOptions bo;
    bo.tolerance = options.tolerance;
    bo.max_seconds = options.max_seconds;
    bo.threads = options.threads > 0 ? options.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    if (options.progress) bo.progress = [&](double u, double a, std::size_t open) { options.progress(name, u, a, open); };
    BranchAndBoundSummary s =
        maximize(domain, [&] { return make_evaluator(kind, model, free); }, bo);
    // back to the constant's sign and scale
    double scale = std::pow(static_cast<double>(n), scale_power(kind));
    double bound = kind == Kind::lambda_min ? -s.upper : mul_up(s.upper, scale);
    if (kind == Kind::lambda_min) {
      // M = D + M_links with D = diag(Jm G²) ⪰ 0 and M_links = Σ Jᵀ (spatial inertia) J ⪰ 0 (the
      // inertias are validated physical), so λmin(M) ≥ min_i D_ii: a floor the search may not reach.
      double floor = std::numeric_limits<double>::infinity();
      for (int i = 0; i < n; ++i) floor = std::min(floor, model.armature[i].lower());
      bound = std::max(bound, floor);
    }
    double attained = kind == Kind::lambda_min ? -s.attained : s.attained * scale;
    bool better = first || (kind == Kind::lambda_min ? bound < out.bound : bound > out.bound);
    bool better_att = first || (kind == Kind::lambda_min ? attained < out.attained : attained > out.attained);
    if (better) out.bound = bound;
    if (better_att) {
      out.attained = attained;
      out.at_q = s.at;
      out.at_mass = mass;
    }
    out.complete = (first ? true : out.complete) && s.complete;
    out.boxes += s.boxes;
    out.free_joints = free;
    first = false;
  }
  out.gap = out.attained != 0 ? std::fabs(out.bound - out.attained) / std::fabs(out.attained) : std::fabs(out.bound);
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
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
  const auto start = std::chrono::steady_clock::now();
  BoundsReport r;
  r.tolerance = options.tolerance;
  const std::vector<std::string> names{"kg", "kM", "kc1", "kc2", "lambda_max_M", "lambda_min_M"};
  r.constants.resize(names.size());
  const int threads =
      options.threads > 0 ? options.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  if (robot.dof() <= 4 && threads > 1) {
    // Small robots: each search is cheap per box, so run the constants side by side, one thread
    // each, costliest (kc2) first.
    BoundsOptions one = options;
    one.threads = 1;
    std::vector<std::size_t> order{3, 1, 2, 5, 4, 0};
    std::atomic<std::size_t> next{0};
    std::vector<std::exception_ptr> errors(threads);
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t)
      pool.emplace_back([&, t] {
        try {
          for (std::size_t k; (k = next++) < order.size();) r.constants[order[k]] = compute_bound(robot, names[order[k]], one);
        } catch (...) {
          errors[t] = std::current_exception();
        }
      });
    for (auto& th : pool) th.join();
    for (auto& e : errors)
      if (e) std::rethrow_exception(e);
  } else {
    // Large robots: one constant at a time, boxes evaluated in parallel.
    for (std::size_t k = 0; k < names.size(); ++k) r.constants[k] = compute_bound(robot, names[k], options);
  }
  const BoundConstant& lmin = r.constants.back();
  if (!(lmin.bound > 0))
    throw InputError(robot.source, "/joints",
                     "the inertia matrix M(q) is not provably positive definite: the certified lower bound of its "
                     "smallest eigenvalue is " + std::to_string(lmin.bound) +
                         (lmin.complete ? " (every joint must move some mass or inertia)"
                                        : " when the time limit stopped the search (raise --max-seconds)"));
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r;
}

}  // namespace rcgain
