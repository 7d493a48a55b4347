// Certified max of Σ w_e f_e(q)² over the torus (sum_of_squares.hpp: the Taylor model and its proof).
#include "rcgain/sum_of_squares.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

#include <Eigen/Eigenvalues>

#include "rcgain/trig_bernstein.hpp"
#include "rcgain/trig_max.hpp"

namespace rcgain {

namespace {

double up(double x) { return detail::next_up(x); }

/// One expanded entry: its forms and where its variables stand among the box's.
struct Entry {
  TaylorForm taylor;
  BernsteinForm bernstein;
  std::vector<int> pos;  ///< box position of each of the entry's variables
  double weight;
  double global;  ///< ≥ max |f_e| over the torus
  int K;
};

/// The shared, read-only part of the search: the entries and the constant tail.
struct Family {
  std::vector<TrigPoly> polys;  ///< the expanded entries, each on its own variables
  std::vector<std::vector<int>> pos;
  std::vector<double> weights, globals;
  double tail = 0;  ///< Σ w_e G_e² of the entries not expanded, rounded up
  int d = 0, n = 0;
  std::vector<int> free;
};

/// Boxes with Σ_l K r_l at most this get F's Taylor model besides the Bernstein hull bound (the
/// model converges faster on the narrowest boxes; on wider ones it only costs time).
constexpr double kModelReach = 0.5;

class SumOfSquaresEvaluator {
 public:
  explicit SumOfSquaresEvaluator(const Family& f) : f_(f) {
    const int d = f.d;
    P_ = 2 * (f.polys.empty() ? 1 : f.polys.front().K) + 1;
    G_ = 1;
    for (int l = 0; l < d; ++l) G_ *= P_;
    for (std::size_t e = 0; e < f.polys.size(); ++e) {
      entries_.push_back(Entry{TaylorForm(f.polys[e]), BernsteinForm(f.polys[e]), f.pos[e], f.weights[e], f.globals[e], f.polys[e].K});
      if (f.polys[e].K != f.polys.front().K) throw std::invalid_argument("max_sum_of_squares: one degree for the whole family");
      if (f.pos[e].empty()) {
        constant_ += f.weights[e] * f.globals[e] * f.globals[e];
        continue;
      }
      // entries on the same variables share one accumulator of squared ratios
      std::size_t g = 0;
      while (g < groups_.size() && groups_[g].pos != f.pos[e]) ++g;
      if (g == groups_.size()) {
        Group gr;
        gr.pos = f.pos[e];
        long own = 1;
        for (std::size_t a = 0; a < gr.pos.size(); ++a) own *= P_;
        gr.sum.assign(static_cast<std::size_t>(own), 0.0);
        gr.index.resize(static_cast<std::size_t>(G_));
        for (long J = 0; J < G_; ++J) {
          long o = 0, w = 1;
          for (int p : gr.pos) {
            long digit = J;
            for (int k = 0; k < p; ++k) digit /= P_;
            o += (digit % P_) * w;
            w *= P_;
          }
          gr.index[static_cast<std::size_t>(J)] = static_cast<int>(o);
        }
        groups_.push_back(std::move(gr));
      }
      groups_[g].members.push_back(e);
    }
    constant_ = up(constant_ * (1 + 1e-12));
    for (const Entry& e : entries_) global_ += e.weight * e.global * e.global;
    t_.resize(entries_.size());
    gamma_ = (static_cast<double>(entries_.size()) + 16) * std::ldexp(1.0, -52);
    total_.resize(static_cast<std::size_t>(G_));
  }

  BoxBound operator()(const std::vector<Interval>& box) {
    const int d = f_.d;
    std::array<double, kMaxTaylorVars> c{}, r{};
    double reach = 0;
    bool bern = d > 0;
    for (int l = 0; l < d; ++l) {
      c[l] = box[l].mid();
      r[l] = up(std::max(up(box[l].upper() - c[l]), up(c[l] - box[l].lower())));
      reach += P_ / 2 * r[l];
      bern = bern && r[l] <= BernsteinForm::kMaxHalfWidth;
    }
    BoxBound b;
    b.split = 0;
    std::array<double, kMaxTaylorVars> split{};
    double upper = up(up(global_ + f_.tail) * (1 + 1e-12));
    if (bern) upper = std::min(upper, hull_bound(c, r, split));
    if (reach <= kModelReach || d == 0) {
      const BoxModel m = model(c, r);
      upper = std::min(upper, m.upper);
      b.attained = m.F.f0;
      if (!bern) split = m.split;
    } else if (upper > best_seen_) {
      b.attained = value(c);
    } else {
      b.attained = 0;  // the box cannot hold a better value than one already found (F ≥ 0 holds anywhere)
    }
    b.upper = std::max(upper, 0.0);
    b.at = joints(c);
    if (b.attained > best_seen_) {
      std::array<double, kMaxTaylorVars> x = c;
      const double v = ascend(x, b.attained);
      if (v > b.attained) {
        b.attained = v;
        b.at = joints(x);  // (maybe outside the box: the attained value is global, the bound the box's own)
      }
    }
    best_seen_ = std::max(best_seen_, b.attained);
    if (!bern) {
      // too wide for the enclosures: split the widest variable, in thirds while it spans the torus
      for (int l = 0; l < d; ++l) split[l] = r[l];
    }
    double worst = -1;
    for (int l = 0; l < d; ++l)
      if (split[l] > worst) {
        worst = split[l];
        b.split = l;
      }
    if (d > 0) {
      b.split = BernsteinForm::split_variable(r.data(), d, b.split);
      b.parts = BernsteinForm::split_parts(r[b.split]);
    }
    return b;
  }

 private:
  struct BoxModel {
    TaylorExpansion F;  ///< F's second-order model (remainder included)
    double upper = 0;   ///< the box's bound of F
    std::array<double, kMaxTaylorVars> split{};
  };
  struct Group {
    std::vector<int> pos;             ///< the box positions of the members' variables
    std::vector<std::size_t> members;
    std::vector<int> index;           ///< own ratio index at every index J of the box's d variables
    std::vector<double> sum;          ///< Σ_members w R² at each own index
  };

  std::array<double, kMaxTaylorVars> own(const Entry& e, const std::array<double, kMaxTaylorVars>& x) const {
    std::array<double, kMaxTaylorVars> o{};
    for (std::size_t a = 0; a < e.pos.size(); ++a) o[a] = x[e.pos[a]];
    return o;
  }

  /// F(c) in double precision.
  double value(const std::array<double, kMaxTaylorVars>& c) const {
    double F = 0;
    for (const Entry& e : entries_) {
      const double v = e.bernstein.value(own(e, c).data());
      F += e.weight * v * v;
    }
    return F;
  }

  /// The Bernstein hull bound: on the box every entry is the same convex combination Σ_J λ_J R_e[J]
  /// of its ratios (trig_bernstein.hpp), each within ε_e of the exact; so with ‖v‖_W² = Σ w_e v_e²,
  /// ‖f(q)‖_W ≤ ‖Σ_J λ_J R[J]‖_W + ‖ε‖_W ≤ max_J ‖R[J]‖_W + ‖ε‖_W (the norm is convex), and
  /// F ≤ (√(max_J Σ_e w_e R_e[J]²) + ‖ε‖_W)². The split follows the largest neighbouring steps of
  /// Σ_e w_e R_e[J]², F's own control values.
  double hull_bound(const std::array<double, kMaxTaylorVars>& c, const std::array<double, kMaxTaylorVars>& r,
                    std::array<double, kMaxTaylorVars>& split) {
    double err2 = 0;
    std::fill(total_.begin(), total_.end(), constant_);
    for (Group& g : groups_) {
      std::fill(g.sum.begin(), g.sum.end(), 0.0);
      for (std::size_t e : g.members) {
        Entry& en = entries_[e];
        double eps = 0;
        if (!en.bernstein.ratios(own(en, c).data(), own(en, r).data(), ratio_, eps)) return std::numeric_limits<double>::infinity();
        const double w = en.weight;
        for (std::size_t k = 0; k < ratio_.size(); ++k) g.sum[k] += w * ratio_[k] * ratio_[k];
        err2 += w * eps * eps;
      }
      for (long J = 0; J < G_; ++J) total_[static_cast<std::size_t>(J)] += g.sum[static_cast<std::size_t>(g.index[static_cast<std::size_t>(J)])];
    }
    double lo = 0, hi = 0;
    BernsteinForm::range(total_.data(), G_, lo, hi);
    // split where F's own control values Σ w R² step most between neighbours
    BernsteinForm::neighbour_steps(total_.data(), f_.d, P_, split.data());
    if (!std::isfinite(hi)) return std::numeric_limits<double>::infinity();
    // every sum is of non-negative terms: a relative margin covers its rounding
    const double margin = 1 + 1e-10;
    const double root = up(up(std::sqrt(up(hi * margin))) + up(std::sqrt(up(err2 * margin))));
    return up(up(up(root * root) * margin) + f_.tail);
  }

  /// F's second-order Taylor model and its bound on the box (c, r); with r = 0, F.f0 is F(c).
  BoxModel model(const std::array<double, kMaxTaylorVars>& c, const std::array<double, kMaxTaylorVars>& r) {
    const int d = f_.d;
    BoxModel out;
    TaylorExpansion& F = out.F;
    F.d = d;
    double rem = 0, mag = 0;
    for (std::size_t e = 0; e < entries_.size(); ++e) {
      Entry& en = entries_[e];
      const int k = static_cast<int>(en.pos.size());
      const std::array<double, kMaxTaylorVars> oc = own(en, c), orr = own(en, r);
      TaylorExpansion& t = t_[e];
      en.taylor.expand(oc.data(), orr.data(), t);
      const double w = en.weight, a0 = t.f0;
      double ell = 0, kappa = 0;
      for (int a = 0; a < k; ++a) {
        ell += std::fabs(t.g[a]) * orr[a];
        for (int bb = a; bb < k; ++bb) kappa += std::fabs(t.h[a][bb]) * orr[a] * orr[bb];
      }
      const double rho = t.remainder, s = std::fabs(a0) + ell + kappa;
      rem += w * (2 * ell * kappa + kappa * kappa + 2 * s * rho + rho * rho);
      mag += w * s * s;
      F.f0 += w * a0 * a0;
      for (int a = 0; a < k; ++a) {
        const int pa = en.pos[a];
        F.g[pa] += w * 2 * a0 * t.g[a];
        for (int bb = a; bb < k; ++bb) {
          const int pb = en.pos[bb];
          F.h[pa][pb] += w * (2 * a0 * t.h[a][bb] + (a == bb ? t.g[a] * t.g[a] : 2 * t.g[a] * t.g[bb]));
        }
        out.split[pa] += w * 2 * (std::fabs(a0) + ell) * t.share[a];
      }
    }
    // rem and mag are sums of non-negative terms: a relative margin covers their rounding; γ·mag
    // covers that of F's coefficients
    const double margin = 1 + 1e-10;
    F.remainder = up(up((rem + gamma_ * mag) * margin) + f_.tail);
    out.upper = taylor_upper(F, r.data(), 1.0);
    for (int l = 0; l < d; ++l) {
      double s = std::fabs(F.g[l]) + 2 * std::fabs(F.h[l][l]) * r[l];
      for (int m2 = 0; m2 < d; ++m2)
        if (m2 != l) s += std::fabs(m2 > l ? F.h[l][m2] : F.h[m2][l]) * r[m2];
      out.split[l] += s * r[l];
    }
    return out;
  }

  /// Levenberg–Newton ascent of F from x (double evaluation, as any attained value): lifts a box
  /// centre's value to the nearby local maximum so the stopping threshold starts near the truth.
  double ascend(std::array<double, kMaxTaylorVars>& x, double fx) {
    const int d = f_.d;
    if (d == 0) return fx;
    const std::array<double, kMaxTaylorVars> zero{};
    BoxModel m = model(x, zero);
    fx = m.F.f0;
    Eigen::MatrixXd H(d, d);
    Eigen::VectorXd g(d);
    for (int it = 0; it < 20; ++it) {
      for (int l = 0; l < d; ++l) {
        g(l) = m.F.g[l];
        for (int k = l; k < d; ++k) H(l, k) = H(k, l) = l == k ? 2 * m.F.h[l][l] : m.F.h[l][k];
      }
      if (g.norm() <= 1e-14 * (1 + fx)) break;
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(H);
      const double mu = std::max(0.0, es.eigenvalues()(d - 1)) + 1e-6 * (1 + H.norm());
      const Eigen::VectorXd lam = es.eigenvalues().array() - mu;
      Eigen::VectorXd step = -(es.eigenvectors() * ((es.eigenvectors().transpose() * g).array() / lam.array()).matrix());
      bool improved = false;
      for (int half = 0; half < 20 && !improved; ++half, step *= 0.5) {
        std::array<double, kMaxTaylorVars> y = x;
        for (int l = 0; l < d; ++l) y[l] += step(l);
        BoxModel my = model(y, zero);
        if (my.F.f0 > fx) {
          x = y;
          fx = my.F.f0;
          m = my;
          improved = true;
        }
      }
      if (!improved) break;
    }
    return fx;
  }

  std::vector<double> joints(const std::array<double, kMaxTaylorVars>& x) const {
    std::vector<double> q(f_.n, 0.0);
    for (int l = 0; l < f_.d; ++l) q[f_.free[l]] = std::remainder(x[l], 2 * M_PI);
    return q;
  }

  const Family& f_;
  std::vector<Entry> entries_;
  std::vector<Group> groups_;
  double constant_ = 0;  ///< Σ w G² of the entries on no variable
  double global_ = 0;    ///< Σ w G² of every entry: the bound on a box too wide for the enclosures
  int P_ = 3;
  long G_ = 1;
  std::vector<double> total_, ratio_;
  std::vector<TaylorExpansion> t_;
  double gamma_ = 0;
  double best_seen_ = -std::numeric_limits<double>::infinity();
};

/// F at q (double evaluation), for the tail's threshold.
double value_at(const std::vector<TrigPoly>& fs, const std::vector<double>& w, const std::vector<double>& q) {
  std::vector<Interval> qi(q.begin(), q.end());
  double F = 0;
  for (std::size_t e = 0; e < fs.size(); ++e) {
    const double v = fs[e](qi).mid();
    F += w[e] * v * v;
  }
  return F;
}

}  // namespace

BranchAndBoundSummary max_sum_of_squares(const std::vector<TrigPoly>& functions, const std::vector<double>& weights,
                                         const SumOfSquaresOptions& options, const BranchAndBoundOptions& search) {
  if (functions.size() != weights.size()) throw std::invalid_argument("max_sum_of_squares: one weight per function");
  if (!std::is_sorted(options.free.begin(), options.free.end()))
    throw std::invalid_argument("max_sum_of_squares: the free joints must be ascending");
  if (static_cast<int>(options.free.size()) > kMaxTaylorVars)
    throw std::invalid_argument("max_sum_of_squares: too many free joints");
  if (!(options.tail_fraction >= 0 && options.tail_fraction < 1))
    throw std::invalid_argument("max_sum_of_squares: tail_fraction must be in [0, 1)");
  Family f;
  f.free = options.free;
  f.d = static_cast<int>(options.free.size());
  f.n = options.n_joints;
  // each entry on its own variables, with its torus-wide bound G_e
  std::vector<TrigPoly> own;
  std::vector<double> G, w;
  for (std::size_t e = 0; e < functions.size(); ++e) {
    if (!(weights[e] >= 0 && std::isfinite(weights[e]))) throw std::invalid_argument("max_sum_of_squares: weights must be finite and >= 0");
    if (weights[e] == 0) continue;
    for (int v : functions[e].vars)
      if (v >= f.n) throw std::invalid_argument("max_sum_of_squares: a variable beyond n_joints");
    TrigPoly p = compact(functions[e]);
    for (int v : p.vars)
      if (!std::binary_search(f.free.begin(), f.free.end(), v))
        throw std::invalid_argument("max_sum_of_squares: a function depends on a joint outside `free`");
    Interval g(0.0);
    for (const Interval& cf : p.c) g += Interval(cf.mag());
    G.push_back(g.upper());
    w.push_back(weights[e]);
    own.push_back(std::move(p));
  }
  // the tail: the smallest entries by w G², as long as their sum stays below tail_fraction × F(0)
  // (a value F attains, so a lower bound of its maximum)
  std::vector<std::size_t> order(own.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return w[a] * G[a] * G[a] < w[b] * G[b] * G[b]; });
  const double F0 = value_at(own, w, std::vector<double>(f.n, 0.0));
  double tail = 0;
  std::vector<bool> in_tail(own.size(), false);
  for (std::size_t e : order) {
    const double next = up(tail + up(up(w[e] * up(G[e] * G[e])) * (1 + 1e-15)));
    if (next > options.tail_fraction * F0) break;
    tail = next;
    in_tail[e] = true;
  }
  f.tail = tail;
  std::vector<TrigPoly> tail_polys;  // kept for the final attained value, which takes every entry
  std::vector<double> tail_w;
  for (std::size_t e = 0; e < own.size(); ++e) {
    if (in_tail[e]) {
      tail_polys.push_back(std::move(own[e]));
      tail_w.push_back(w[e]);
      continue;
    }
    std::vector<int> pos;
    for (int v : own[e].vars)
      pos.push_back(static_cast<int>(std::lower_bound(f.free.begin(), f.free.end(), v) - f.free.begin()));
    f.pos.push_back(std::move(pos));
    f.weights.push_back(w[e]);
    f.globals.push_back(G[e]);
    f.polys.push_back(std::move(own[e]));
  }
  const std::vector<Interval> domain(f.d, torus_interval());
  BranchAndBoundSummary s = maximize(domain, [&f] { return BoxEvaluator(SumOfSquaresEvaluator(f)); }, search);
  if (s.at.empty()) s.at.assign(f.n, 0.0);
  // the attained value with every entry (the search's leaves the tail out)
  s.attained = std::max(s.attained, value_at(f.polys, f.weights, s.at) + value_at(tail_polys, tail_w, s.at));
  const double excess = s.upper - s.attained;
  s.gap = s.attained != 0 ? excess / std::fabs(s.attained) : excess;
  return s;
}

}  // namespace rcgain
