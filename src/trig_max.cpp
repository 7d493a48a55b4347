// Certified max |f| over the torus for trigonometric polynomials (trig_max.hpp).
#include "rcgain/trig_max.hpp"
#include "rcgain/branch_and_bound.hpp"
#include "rcgain/trig_bernstein.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <queue>
#include <stdexcept>
#include <thread>

#include <Eigen/Eigenvalues>


namespace rcgain {

namespace {

double up(double x) { return detail::next_up(x); }

/// max over |x| ≤ r of g x + h x².
double max_quadratic(double g, double h, double r) {
  if (h < 0 && std::fabs(g) <= -2 * h * r) return g * g / (-4 * h);
  return std::fabs(g) * r + h * r * r;
}

}  // namespace

TaylorForm::TaylorForm(const TrigPoly& p) {
  vars_ = p.vars;
  d_ = static_cast<int>(p.vars.size());
  if (d_ > kMaxTaylorVars) throw std::invalid_argument("trigonometric polynomial in too many variables");
  K_ = p.K;
  if (K_ > kMaxTaylorK) throw std::invalid_argument("trigonometric polynomial of too high a degree");
  P_ = p.basis();
  a_.resize(p.c.size());
  Interval rad(0.0), a1(0.0);
  // frequency vector k(m) of each coefficient, as a base-(K+1) number: its weight A_k = Σ |a_m|,
  // and its Σ a_m² for the torus-wide bound
  std::vector<Interval> weight, square;
  std::vector<long> code_of;
  for (std::size_t i = 0; i < p.c.size(); ++i) {
    const Interval& c = p.c[i];
    a_[i] = c.mid();
    rad += Interval(std::max(up(c.upper() - a_[i]), up(a_[i] - c.lower())));
    const Interval m(std::fabs(a_[i]));
    a1 += m;
    if (a_[i] == 0) continue;
    std::array<unsigned char, kMaxTaylorVars> k{};
    long s = static_cast<long>(i), code = 0, w = 1;
    for (int l = 0; l < d_; ++l, s /= P_, w *= K_ + 1) {
      k[l] = static_cast<unsigned char>(((s % P_) + 1) / 2);
      code += k[l] * w;
    }
    const auto it = std::find(code_of.begin(), code_of.end(), code);
    if (it == code_of.end()) {
      code_of.push_back(code);
      weight.push_back(m);
      square.push_back(m * m);
      freq_.push_back(k);
    } else {
      weight[it - code_of.begin()] += m;
      square[it - code_of.begin()] += m * m;
    }
  }
  radius_ = rad.upper();
  a1_ = a1.upper();
  // Over the torus: the terms of one frequency vector k are ⟨C_k, u_1 ⊗ … ⊗ u_d⟩ with the unit
  // vectors u_l = (cos k_l θ_l, sin k_l θ_l) (u_l = 1 where k_l = 0), so by Cauchy–Schwarz at most
  // ‖C_k‖_F = (Σ a_m²)^½ in modulus; Σ_k ‖C_k‖_F ≤ Σ |a_m|, smaller by up to 2^(d/2) per group.
  Interval frobenius(0.0);
  for (const Interval& q : square) frobenius += sqrt(q);
  global_ = std::min((a1 + rad).upper(), (frobenius + rad).upper());
  for (const Interval& w : weight) freq_weight_.push_back(w.upper());
  gamma_ = (static_cast<double>(p.c.size()) + 4.0 * d_ + 16.0) * std::ldexp(1.0, -52);
  // monomial layout, step by step (step q contracts variable d−1−q)
  std::vector<std::array<unsigned char, kMaxTaylorVars>> prev(1);  // the constant
  for (int q = 0; q < d_; ++q) {
    const int l = d_ - 1 - q;
    std::vector<std::array<unsigned char, kMaxTaylorVars>> cur;
    std::vector<int> map(4 * prev.size(), -1);
    for (std::size_t i = 0; i < prev.size(); ++i) {
      int deg = 0;
      for (int v = 0; v < d_; ++v) deg += prev[i][v];
      for (int e = 0; e + deg <= 3; ++e) {
        std::array<unsigned char, kMaxTaylorVars> m = prev[i];
        m[l] = static_cast<unsigned char>(e);
        map[4 * i + e] = static_cast<int>(cur.size());
        cur.push_back(m);
      }
    }
    next_.push_back(std::move(map));
    count_.push_back(static_cast<int>(cur.size()));
    prev = std::move(cur);
  }
  mono_ = std::move(prev);
}

void TaylorForm::expand(const double* c, const double* r, TaylorExpansion& t) {
  const int d = d_, P = P_;
  t = TaylorExpansion{};
  t.d = d;
  if (d == 0) {
    t.f0 = a_.empty() ? 0.0 : a_[0];
    t.remainder = up(radius_ + 4 * gamma_ * a1_);
    return;
  }
  // one pair of buffers per thread, shared by every form it expands (a few MB at 7 joints)
  thread_local std::vector<double> buf_[2];
  const std::size_t need = (a_.size() / P) * static_cast<std::size_t>(count_.back());
  for (auto& b : buf_)
    if (b.size() < need) b.resize(need);
  long count = static_cast<long>(a_.size());
  const double* in = a_.data();
  int in_jn = 1;
  double* out = buf_[0].data();
  for (int q = 0; q < d; ++q) {
    const int l = d - 1 - q;  // the tensor dimension contracted now (the slowest)
    const long stride = count / P;
    const int out_jn = count_[q];
    // univariate Taylor coefficients u_e = φ^(e)(c)/e! of the basis functions at c_l
    std::array<std::array<double, 4>, 2 * kMaxTaylorK + 1> u{};
    u[0] = {1, 0, 0, 0};
    for (int m = 1; m < P; ++m) {
      const int k = (m + 1) / 2;
      const double sn = std::sin(k * c[l]), co = std::cos(k * c[l]), k2 = double(k * k), k3 = double(k * k * k);
      if (m % 2 == 1) u[m] = {co, -k * sn, -0.5 * k2 * co, k3 * sn / 6.0};  // cos kθ
      else u[m] = {sn, k * co, -0.5 * k2 * sn, -k3 * co / 6.0};              // sin kθ
    }
    const std::vector<int>& map = next_[q];
    for (long i = 0; i < stride; ++i) {
      double* o = out + i * out_jn;
      std::fill(o, o + out_jn, 0.0);
      for (int m = 0; m < P; ++m) {
        const double* x = in + (i + m * stride) * in_jn;
        const std::array<double, 4>& um = u[m];
        for (int j = 0; j < in_jn; ++j) {
          const double xj = x[j];
          if (xj == 0) continue;
          const int* to = &map[4 * j];
          for (int e = 0; e < 4 && to[e] >= 0; ++e) o[to[e]] += um[e] * xj;
        }
      }
    }
    count = stride;
    in = out;
    in_jn = out_jn;
    out = (out == buf_[0].data()) ? buf_[1].data() : buf_[0].data();
  }
  const double* J = in;
  // read the jet: f0, g, h; the cubic monomials bounded by |t| Π r^e
  double cubic = 0;
  for (int i = 0; i < count_.back(); ++i) {
    const auto& m = mono_[i];
    int deg = 0, a = -1, b = -1;
    for (int v = 0; v < d; ++v)
      for (int e = 0; e < m[v]; ++e) {
        ++deg;
        (a < 0 ? a : b) = v;
      }
    if (deg == 0) t.f0 = J[i];
    else if (deg == 1) t.g[a] = J[i];
    else if (deg == 2) t.h[std::min(a, b)][std::max(a, b)] = J[i];
    else {
      double v = std::fabs(J[i]);
      for (int w = 0; w < d; ++w)
        for (int e = 0; e < m[w]; ++e) v *= r[w];
      cubic += v;
      for (int w = 0; w < d; ++w) t.share[w] += v * m[w] / 3.0;
    }
  }
  // fourth order: (1/24) Σ_k A_k (k·r)⁴; and the third-order remainder (1/6) Σ_k A_k (k·r)³ of the
  // quadratic alone, which is smaller on wide boxes (k·r > 4): both bound |f − quadratic|
  double r4 = 0, r3 = 0, kr = 0;
  for (std::size_t f = 0; f < freq_.size(); ++f) {
    double s = 0;
    for (int v = 0; v < d; ++v) s += freq_[f][v] * r[v];
    r3 += freq_weight_[f] * s * s * s;
    r4 += freq_weight_[f] * s * s * s * s;
  }
  for (int v = 0; v < d; ++v) kr += K_ * r[v];
  r4 /= 24.0;
  r3 /= 6.0;
  const double beyond = std::min(cubic + r4, r3);
  if (r3 < cubic + r4)
    for (int v = 0; v < d; ++v) t.share[v] = kr > 0 ? r3 * K_ * r[v] / kr : 0.0;
  else
    for (int v = 0; v < d; ++v) t.share[v] += kr > 0 ? r4 * K_ * r[v] / kr : 0.0;
  t.remainder = up(beyond * (1 + 1e-12) + radius_ + 4 * gamma_ * a1_ * (1 + kr) * (1 + kr) * (1 + kr));
}

double TaylorForm::split_weight(const TaylorExpansion& t, const double* r, int l) const {
  double s = std::fabs(t.g[l]) + 2 * std::fabs(t.h[l][l]) * r[l];
  for (int m = 0; m < d_; ++m)
    if (m != l) s += std::fabs(m > l ? t.h[l][m] : t.h[m][l]) * r[m];
  return s * r[l] + t.share[l];
}

double taylor_upper(const TaylorExpansion& t, const double* r, double sign) {
  // (a) the quadratic's diagonal part maximised variable by variable, plus Σ_{l<m} |h_lm| r_l r_m;
  // (b) each cross term split by AM–GM, |h_lm x_l x_m| ≤ |h_lm| (x_l² r_m/r_l + x_m² r_l/r_m)/2,
  //     into the diagonal: separable again, and near a maximum (diagonal negative) the cross terms
  //     no longer cost their corner values. Both are sound; the smaller is used.
  double sep = 0, cross = 0, amgm = 0;
  for (int l = 0; l < t.d; ++l) {
    sep += max_quadratic(sign * t.g[l], sign * t.h[l][l], r[l]);
    double diag = sign * t.h[l][l];
    for (int m = 0; m < t.d; ++m) {
      if (m == l) continue;
      const double h = std::fabs(m > l ? t.h[l][m] : t.h[m][l]);
      if (m > l) cross += h * r[l] * r[m];
      if (r[l] > 0) diag += h * r[m] / (2 * r[l]);
    }
    amgm += max_quadratic(sign * t.g[l], diag, r[l]);
  }
  // both are sums of non-negative terms of a few products each: a relative margin covers rounding
  const double quad = std::min(sep + cross, amgm) * (1 + 1e-12);
  return up(up(sign * t.f0 + quad) + t.remainder);
}

namespace {

constexpr int kMaxVars = kMaxTaylorVars;

struct Box {
  std::array<double, kMaxVars> lo{}, hi{};
  double upper = 0, attained = 0;
  int split = 0;
};

struct ByUpper {
  bool operator()(const Box& a, const Box& b) const { return a.upper < b.upper; }
};

/// A polynomial of the family with its Taylor form and position in the caller's list.
struct Prepared {
  TaylorForm form;
  BernsteinForm bernstein;
  int index;
  std::vector<int> vars;
  int d;
  double global;
  Prepared(const TrigPoly& p, int e)
      : form(p), bernstein(p), index(e), vars(p.vars), d(static_cast<int>(p.vars.size())), global(form.global_bound()), K(p.K) {}
  int K;  ///< degree per variable
};

/// Bounds |f| over a box by the Bernstein enclosure and the Taylor form (trig_max.hpp: which on
/// which boxes); splits where the bound's terms differ or contribute most.
class BoxBounder {
 public:
  explicit BoxBounder(Prepared& f) : f_(f) {}
  /// The centre and half-widths of a box, rounded so that [c − r, c + r] covers it.
  static void centre(const Box& b, int d, std::array<double, kMaxVars>& c, std::array<double, kMaxVars>& r) {
    for (int l = 0; l < d; ++l) {
      c[l] = 0.5 * (b.lo[l] + b.hi[l]);
      r[l] = up(std::max(up(b.hi[l] - c[l]), up(c[l] - b.lo[l])));
    }
  }
  /// `partial`, when given: the Bernstein contraction over every variable but one of the box this
  /// one was cut from along it (BernsteinForm::contract_except).
  void operator()(Box& b, const BernsteinForm::Partial* partial = nullptr) {
    const int d = f_.d;
    std::array<double, kMaxVars> c{}, r{}, w{};
    centre(b, d, c, r);
    double reach = 0;
    for (int l = 0; l < d; ++l) reach += f_.K * r[l];
    // The rational Bernstein enclosure on every box narrow enough for it (it beat the Taylor
    // form on every box of the 7-joint searches); the Taylor form on the wide boxes, and on the
    // narrowest too, where its cubic convergence can win at tight tolerances.
    double lo = 0, hi = 0;
    const bool bern = partial ? f_.bernstein.enclose_piece(*partial, c.data(), r.data(), lo, hi, w.data())
                              : f_.bernstein.enclose(c.data(), r.data(), lo, hi, w.data());
    b.upper = f_.global;
    if (bern) {
      b.upper = std::min(b.upper, std::max(std::fabs(lo), std::fabs(hi)));
      b.attained = std::fabs(f_.bernstein.value(c.data()));
      b.split = static_cast<int>(std::max_element(w.begin(), w.begin() + std::max(d, 1)) - w.begin());
    }
    if (!bern && reach > kTaylorWideReach) {
      // too wide for both forms (the Taylor remainder grows with (Σ K r)⁴): the torus-wide bound,
      // a point value, and the widest variable split
      b.attained = std::fabs(f_.bernstein.value(c.data()));
      b.split = static_cast<int>(std::max_element(r.begin(), r.begin() + std::max(d, 1)) - r.begin());
      return;
    }
    if (!bern || reach <= kTaylorReach) {
      f_.form.expand(c.data(), r.data(), t_);
      b.upper = std::min(b.upper, std::max(taylor_upper(t_, r.data(), 1.0), taylor_upper(t_, r.data(), -1.0)));
      b.attained = std::fabs(t_.f0);
      if (!bern) {
        double worst = -1;
        for (int l = 0; l < d; ++l) {
          const double s = f_.form.split_weight(t_, r.data(), l);
          if (s > worst) {
            worst = s;
            b.split = l;
          }
        }
      }
    }
    b.split = BernsteinForm::split_variable(r.data(), d, b.split);
  }

 private:
  Prepared& f_;
  TaylorExpansion t_;
};

/// Local ascent of |f| from x: Levenberg–Newton steps on the jet at the current point, halved until
/// |f| grows. Lifts an attained value read at a box centre to the nearby local maximum, so the
/// search's threshold attained·(1 + tol) starts near the true maximum instead of trailing it (at
/// 1e-3 a threshold 0.1 % low made the search refine to a zero gap). Double evaluation, as for any
/// attained value; the certified bound does not depend on it.
double local_max(TaylorForm& form, int d, std::array<double, kMaxVars>& x) {
  const std::array<double, kMaxVars> zero{};
  TaylorExpansion t;
  form.expand(x.data(), zero.data(), t);
  double fx = std::fabs(t.f0);
  if (d == 0) return fx;
  const double sg = t.f0 >= 0 ? 1.0 : -1.0;
  Eigen::MatrixXd H(d, d);
  Eigen::VectorXd g(d);
  for (int it = 0; it < 40; ++it) {
    for (int l = 0; l < d; ++l) {
      g(l) = sg * t.g[l];
      for (int m = l; m < d; ++m) H(l, m) = H(m, l) = sg * (l == m ? 2 * t.h[l][l] : t.h[l][m]);
    }
    if (g.norm() <= 1e-14 * (1 + fx)) break;
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(H);
    const double mu = std::max(0.0, es.eigenvalues()(d - 1)) + 1e-6 * (1 + H.norm());
    // step = −(H − μI)⁻¹ g, an ascent direction since H − μI ≺ 0
    Eigen::VectorXd lam = es.eigenvalues().array() - mu;
    Eigen::VectorXd step = -(es.eigenvectors() * ((es.eigenvectors().transpose() * g).array() / lam.array()).matrix());
    bool improved = false;
    for (int half = 0; half < 30 && !improved; ++half, step *= 0.5) {
      std::array<double, kMaxVars> y = x;
      for (int l = 0; l < d; ++l) y[l] += step(l);
      TaylorExpansion ty;
      form.expand(y.data(), zero.data(), ty);
      if (std::fabs(ty.f0) > fx) {
        x = y;
        fx = std::fabs(ty.f0);
        t = ty;
        improved = true;
      }
    }
    if (!improved) break;
  }
  for (int l = 0; l < d; ++l) x[l] = std::remainder(x[l], 2 * M_PI);  // back into [−π, π]
  return fx;
}

}  // namespace

TrigMaxSummary max_abs_over_torus(const std::vector<TrigPoly>& functions, int n_joints, const TrigMaxOptions& o) {
  using clock = std::chrono::steady_clock;
  const auto start = clock::now();
  std::vector<Prepared> fs;
  // Taylor forms are built within the time limit too; a polynomial left over when it runs out is
  // bounded by Σ|c_m| (every basis product has modulus ≤ 1), rounded up
  double unprepared = 0;
  bool setup_cut = false;
  // members equal up to sign and rounding are searched once, as the hull of their coefficients
  // (kc2 of a random 7-joint robot: 497 distinct of 798 non-zero; the widening, 1e-12 of the
  // largest coefficient, is far below any tolerance the searches take)
  std::vector<int> origin;
  const std::vector<TrigPoly> family = merge_equal_up_to_sign(functions, 1e-12, &origin);
  for (std::size_t e = 0; e < family.size(); ++e) {
    if (o.budget ? o.budget->expired() : std::chrono::duration<double>(clock::now() - start).count() > o.max_seconds) {
      setup_cut = true;
      Interval sum(0.0);
      for (const Interval& c : family[e].c) sum += Interval(c.mag());
      unprepared = std::max(unprepared, sum.upper());
      continue;
    }
    fs.emplace_back(compact(family[e]), origin[e]);
  }
  std::sort(fs.begin(), fs.end(), [](const Prepared& a, const Prepared& b) { return a.global > b.global; });

  TrigMaxSummary s;
  s.at.assign(n_joints, 0.0);
  std::mutex mu;  // guards the queue, `closed`, the attained point and the progress clock
  std::atomic<double> best{0.0};
  std::atomic<long> boxes{0};
  bool timed_out = setup_cut;
  double scale = 0;
  for (const Prepared& f : fs) scale = std::max(scale, f.global);
  const double floor = std::isfinite(scale) ? o.tolerance * std::ldexp(1.0, -40) * scale : 0.0;
  s.absolute_floor = floor;
  auto threshold = [&](double att) { return att + std::max({o.tolerance * att, floor, 1e-300}); };
  auto offer = [&](Prepared& f, const Box& b) {
    if (b.attained <= best.load()) return;
    // a new best centre: climb to its local maximum first (outside the lock; expand is
    // thread-safe, its buffers are per thread)
    std::array<double, kMaxVars> x{};
    for (int l = 0; l < f.d; ++l) x[l] = 0.5 * (b.lo[l] + b.hi[l]);
    const double value = std::max(b.attained, local_max(f.form, f.d, x));
    std::lock_guard<std::mutex> lock(mu);
    if (value <= best.load()) return;
    best.store(value);
    s.attained = value;
    s.function = f.index;
    std::fill(s.at.begin(), s.at.end(), 0.0);
    for (int l = 0; l < f.d; ++l) s.at[f.vars[l]] = x[l];
  };
  // One queue for the whole family: the box with the largest bound of any polynomial is
  // refined next, so the certified maximum falls as fast as it can and a search stopped by the
  // time limit is as tight as it can be everywhere, instead of finishing one polynomial after
  // another while the rest keep their first bound. Boxes of a polynomial whose bound falls below
  // the best value of another are dropped without further work.
  struct Entry {
    Box box;
    int f;
  };
  auto by_upper = [](const Entry& a, const Entry& b) { return a.box.upper < b.box.upper; };
  std::priority_queue<Entry, std::vector<Entry>, decltype(by_upper)> open(by_upper);
  double closed = 0.0;  // the largest bound of a box dropped as settled
  for (std::size_t k = 0; k < fs.size(); ++k) {
    Prepared& f = fs[k];
    if (!std::isfinite(f.global)) {  // a non-finite coefficient: nothing to refine (the caller refuses it)
      closed = std::numeric_limits<double>::infinity();
      continue;
    }
    if (f.global <= threshold(best.load())) {
      closed = std::max(closed, f.global);
      continue;
    }
    Box root;
    for (int l = 0; l < f.d; ++l) {
      root.hi[l] = torus_interval().upper();  // > π: the box covers the torus (M_PI is below π)
      root.lo[l] = torus_interval().lower();
    }
    BoxBounder root_bound(f);
    root_bound(root);
    offer(f, root);
    ++boxes;
    // a constant (no variables) is settled by its root bound, whatever the tolerance
    if (f.d == 0 || root.upper <= threshold(best.load())) closed = std::max(closed, root.upper);
    else open.push({root, static_cast<int>(k)});
  }
  const std::size_t max_open = 4'000'000;  // ~0.6 GB of boxes: beyond it the search stops (sound, incomplete)
  auto last_progress = start;
  auto worker = [&] {
    long since_check = 0;
    BernsteinForm::Partial partial;  // the shared contraction of the pieces of the box being cut
    for (;;) {
      Entry e;
      {
        std::lock_guard<std::mutex> lock(mu);
        if (timed_out || open.empty() || open.top().box.upper <= threshold(best.load())) return;
        if (since_check++ % 64 == 0) {  // the first time too: a spent budget stops at once
          const bool out_of_time =
              o.budget ? o.budget->expired() : std::chrono::duration<double>(clock::now() - start).count() > o.max_seconds;
          if (out_of_time || open.size() > max_open) {
            timed_out = true;
            return;
          }
          if (o.progress && clock::now() - last_progress > std::chrono::milliseconds(250)) {
            last_progress = clock::now();
            o.progress(open.top().box.upper, best.load(), open.size());
          }
        }
        e = open.top();
        open.pop();
      }
      Prepared& f = fs[e.f];
      const Box& b = e.box;
      const int l = b.split;
      if (!(b.hi[l] - b.lo[l] > 1e-12)) {
        std::lock_guard<std::mutex> lock(mu);
        closed = std::max(closed, b.upper);
        continue;
      }
      BoxBounder bound(f);
      // in halves, or in thirds while the variable spans the torus (BernsteinForm::split_parts)
      const int parts = BernsteinForm::split_parts(0.5 * (b.hi[l] - b.lo[l]));
      // the pieces share every variable but l: their Bernstein contraction over those is done once
      // (a 6-variable piece of a kc2 search then costs 1 + 5/2 contraction steps instead of 6)
      std::array<double, kMaxVars> bc{}, br{};
      BoxBounder::centre(b, f.d, bc, br);
      const bool shared = f.bernstein.contract_except(bc.data(), br.data(), l, partial);
      Entry kids[3] = {e, e, e};
      for (int part = 0; part < parts; ++part) {
        Box& c = kids[part].box;
        c.lo[l] = cut_point(b.lo[l], b.hi[l], parts, part);
        c.hi[l] = cut_point(b.lo[l], b.hi[l], parts, part + 1);
        if (shared) bound(c, &partial);
        else bound(c);
        offer(f, c);
      }
      boxes += parts;
      std::lock_guard<std::mutex> lock(mu);
      for (int part = 0; part < parts; ++part) {
        const Entry& k = kids[part];
        if (k.box.upper <= threshold(best.load())) closed = std::max(closed, k.box.upper);
        else open.push(k);
      }
    }
  };
  const int threads = std::max(1, std::min<int>(o.threads, 64));
  if (threads == 1) worker();
  else {
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t) pool.emplace_back(worker);
    for (auto& t : pool) t.join();
  }
  s.upper = std::max({best.load(), unprepared, closed, open.empty() ? 0.0 : open.top().box.upper});
  s.boxes = boxes.load();
  s.complete = !timed_out && s.upper - s.attained <= o.tolerance * s.attained + floor;
  s.gap = s.attained > 0 ? (s.upper - s.attained) / s.attained : s.upper;
  s.seconds = std::chrono::duration<double>(clock::now() - start).count();
  return s;
}

}  // namespace rcgain
