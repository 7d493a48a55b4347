// Certified max |f| over the torus for trigonometric polynomials (trig_max.hpp).
#include "rcgain/trig_max.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <queue>
#include <stdexcept>
#include <thread>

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
  P_ = p.basis();
  a_.resize(p.c.size());
  Interval rad(0.0), a1(0.0);
  std::vector<Interval> w3(d_ * d_ * d_, Interval(0.0));
  for (std::size_t i = 0; i < p.c.size(); ++i) {
    const Interval& c = p.c[i];
    a_[i] = c.mid();
    rad += Interval(std::max(up(c.upper() - a_[i]), up(a_[i] - c.lower())));
    const Interval m(std::fabs(a_[i]));
    a1 += m;
    if (a_[i] == 0) continue;
    std::array<int, kMaxTaylorVars> k{};
    long s = static_cast<long>(i);
    for (int l = 0; l < d_; ++l, s /= P_) k[l] = static_cast<int>(((s % P_) + 1) / 2);
    for (int l = 0; l < d_; ++l)
      for (int mm = 0; mm < d_; ++mm)
        for (int n = 0; n < d_; ++n)
          if (k[l] && k[mm] && k[n]) w3[(l * d_ + mm) * d_ + n] += m * Interval(double(k[l] * k[mm] * k[n]));
  }
  radius_ = rad.upper();
  a1_ = a1.upper();
  global_ = (a1 + rad).upper();
  w3_.resize(w3.size());
  for (std::size_t i = 0; i < w3.size(); ++i) w3_[i] = w3[i].upper();
  gamma_ = (static_cast<double>(p.c.size()) + 3.0 * d_ + 16.0) * std::ldexp(1.0, -52);
  // jet layout by contraction order p = d − 1 − l: [1 | x0, x0x0 | x1, x0x1, x1x1 | …]
  jn_ = (d_ + 1) * (d_ + 2) / 2;
  int pos = 1;
  for (int q = 0; q < d_; ++q) {
    lin_[q] = pos++;
    for (int a = 0; a <= q; ++a) quad_[a][q] = quad_[q][a] = pos++;
  }
  buf_[0].resize(a_.size() * jn_);
  buf_[1].resize(a_.size() * jn_);
}

void TaylorForm::expand(const double* c, const double* r, TaylorExpansion& t) {
  const int d = d_, P = P_;
  t.d = d;
  long count = static_cast<long>(a_.size());
  std::vector<double>* in = &buf_[0];
  std::vector<double>* out = &buf_[1];
  for (long i = 0; i < count; ++i) (*in)[i * jn_] = a_[i];
  for (int q = 0; q < d; ++q) {
    const int l = d - 1 - q;  // the tensor dimension contracted now (the slowest)
    const long stride = count / P;
    std::array<double, 2 * kMaxTaylorK + 1> u0{}, u1{}, u2{};
    u0[0] = 1;
    for (int m = 1; m < P; ++m) {
      const int k = (m + 1) / 2;
      const double sn = std::sin(k * c[l]), co = std::cos(k * c[l]);
      if (m % 2 == 1) {  // cos kθ
        u0[m] = co;
        u1[m] = -k * sn;
        u2[m] = -0.5 * k * k * co;
      } else {  // sin kθ
        u0[m] = sn;
        u1[m] = k * co;
        u2[m] = -0.5 * k * k * sn;
      }
    }
    const int nz = lin_[q], lq = lin_[q], qqq = quad_[q][q];  // in use before variable q: all before its block
    for (long i = 0; i < stride; ++i) {
      double* o = &(*out)[i * jn_];
      std::fill(o, o + qqq + 1, 0.0);
      for (int m = 0; m < P; ++m) {
        const double* x = &(*in)[(i + m * stride) * jn_];
        const double b0 = u0[m], b1 = u1[m];
        for (int j = 0; j < nz; ++j) o[j] += b0 * x[j];
        o[lq] += b1 * x[0];
        for (int a = 0; a < q; ++a) o[quad_[a][q]] += b1 * x[lin_[a]];
        o[qqq] += u2[m] * x[0];
      }
    }
    count = stride;
    std::swap(in, out);
  }
  const double* J = in->data();
  t.f0 = J[0];
  double kr = 0, r3 = 0;
  for (int l = 0; l < d; ++l) {
    const int q = d - 1 - l;
    t.g[l] = J[lin_[q]];
    for (int m = l; m < d; ++m) t.h[l][m] = J[quad_[q][d - 1 - m]];
    kr += K_ * r[l];
    for (int m = 0; m < d; ++m)
      for (int n = 0; n < d; ++n) r3 += w3_[(l * d + m) * d + n] * r[l] * r[m] * r[n];
  }
  t.remainder = up(r3 / 6.0 * (1 + 1e-12) + radius_ + 4 * gamma_ * a1_ * (1 + kr) * (1 + kr));
}

double TaylorForm::split_weight(const TaylorExpansion& t, const double* r, int l) const {
  double s = std::fabs(t.g[l]) + 2 * std::fabs(t.h[l][l]) * r[l];
  for (int m = 0; m < d_; ++m)
    if (m != l) s += std::fabs(m > l ? t.h[l][m] : t.h[m][l]) * r[m];
  double t3 = 0;
  for (int m = 0; m < d_; ++m)
    for (int n = 0; n < d_; ++n) t3 += w3_[(l * d_ + m) * d_ + n] * r[m] * r[n];
  return (s + 0.5 * t3) * r[l];
}

double taylor_upper(const TaylorExpansion& t, const double* r, double sign) {
  double sep = 0, cross = 0;
  for (int l = 0; l < t.d; ++l) {
    sep += max_quadratic(sign * t.g[l], sign * t.h[l][l], r[l]);
    for (int m = l + 1; m < t.d; ++m) cross += std::fabs(t.h[l][m]) * r[l] * r[m];
  }
  return up(up(sign * t.f0 + sep + cross) + t.remainder);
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
  int index;
  std::vector<int> vars;
  int d;
  double global;
  Prepared(const TrigPoly& p, int e)
      : form(p), index(e), vars(p.vars), d(static_cast<int>(p.vars.size())), global(form.global_bound()) {}
};

/// Bounds |f| over a box by the Taylor form (trig_max.hpp); splits where its terms contribute most.
class BoxBounder {
 public:
  explicit BoxBounder(Prepared& f) : f_(f) {}
  void operator()(Box& b) {
    const int d = f_.d;
    std::array<double, kMaxVars> c{}, r{};
    for (int l = 0; l < d; ++l) {
      c[l] = 0.5 * (b.lo[l] + b.hi[l]);
      r[l] = up(std::max(up(b.hi[l] - c[l]), up(c[l] - b.lo[l])));
    }
    f_.form.expand(c.data(), r.data(), t_);
    b.upper = std::min(std::max(taylor_upper(t_, r.data(), 1.0), taylor_upper(t_, r.data(), -1.0)), f_.global);
    b.attained = std::fabs(t_.f0);
    double worst = -1;
    for (int l = 0; l < d; ++l) {
      const double s = f_.form.split_weight(t_, r.data(), l);
      if (s > worst) {
        worst = s;
        b.split = l;
      }
    }
  }

 private:
  Prepared& f_;
  TaylorExpansion t_;
};

}  // namespace

TrigMaxSummary max_abs_over_torus(const std::vector<TrigPoly>& functions, int n_joints, const TrigMaxOptions& o) {
  using clock = std::chrono::steady_clock;
  const auto start = clock::now();
  std::vector<Prepared> fs;
  // Taylor forms are built within the time limit too; a polynomial left over when it runs out is
  // bounded by Σ|c_m| (every basis product has modulus ≤ 1), rounded up
  double unprepared = 0;
  bool setup_cut = false;
  for (std::size_t e = 0; e < functions.size(); ++e) {
    if (std::chrono::duration<double>(clock::now() - start).count() > o.max_seconds) {
      setup_cut = true;
      Interval sum(0.0);
      for (const Interval& c : functions[e].c) sum += Interval(c.mag());
      unprepared = std::max(unprepared, sum.upper());
      continue;
    }
    fs.emplace_back(compact(functions[e]), static_cast<int>(e));
  }
  std::sort(fs.begin(), fs.end(), [](const Prepared& a, const Prepared& b) { return a.global > b.global; });

  TrigMaxSummary s;
  s.at.assign(n_joints, 0.0);
  std::mutex mu;
  std::atomic<double> best{0.0};
  std::atomic<std::size_t> next{0};
  std::atomic<long> boxes{0};
  std::atomic<bool> timed_out{false};
  std::vector<double> upper(fs.size(), 0.0);
  double scale = 0;
  for (const Prepared& f : fs) scale = std::max(scale, f.global);
  const double floor = std::isfinite(scale) ? o.tolerance * std::ldexp(1.0, -40) * scale : 0.0;
  s.absolute_floor = floor;
  auto threshold = [&](double att) { return att + std::max({o.tolerance * att, floor, 1e-300}); };
  auto offer = [&](const Prepared& f, const Box& b) {
    double cur = best.load();
    if (b.attained <= cur) return;
    std::lock_guard<std::mutex> lock(mu);
    if (b.attained <= best.load()) return;
    best.store(b.attained);
    s.attained = b.attained;
    s.function = f.index;
    std::fill(s.at.begin(), s.at.end(), 0.0);
    for (int l = 0; l < f.d; ++l) s.at[f.vars[l]] = 0.5 * (b.lo[l] + b.hi[l]);
  };
  auto last_progress = start;
  auto search = [&](std::size_t k) {
    Prepared& f = fs[k];
    if (!std::isfinite(f.global)) {  // a non-finite coefficient: nothing to refine (the caller refuses it)
      upper[k] = std::numeric_limits<double>::infinity();
      return;
    }
    if (f.global <= threshold(best.load())) {
      upper[k] = f.global;
      return;
    }
    BoxBounder bound(f);
    std::priority_queue<Box, std::vector<Box>, ByUpper> open;
    Box root;
    for (int l = 0; l < f.d; ++l) {
      root.hi[l] = torus_interval().upper();  // > π: the box covers the torus (M_PI is below π)
      root.lo[l] = torus_interval().lower();
    }
    bound(root);
    offer(f, root);
    ++boxes;
    // a constant (no variables) is settled by its root bound, whatever the tolerance
    double closed = 0.0;
    if (f.d == 0 || root.upper <= threshold(best.load())) closed = root.upper;
    else open.push(root);
    long since_check = 0;
    while (!open.empty()) {
      if (open.top().upper <= threshold(best.load())) break;
      if (since_check++ % 256 == 0) {  // the first time too: a spent budget stops at once
        if (timed_out.load() || std::chrono::duration<double>(clock::now() - start).count() > o.max_seconds) {
          timed_out.store(true);
          break;
        }
        if (o.progress) {
          std::lock_guard<std::mutex> lock(mu);
          if (clock::now() - last_progress > std::chrono::milliseconds(250)) {
            last_progress = clock::now();
            o.progress(open.top().upper, best.load(), open.size());
          }
        }
      }
      Box b = open.top();
      open.pop();
      const int l = b.split;
      const double m = 0.5 * (b.lo[l] + b.hi[l]);
      if (!(b.hi[l] - b.lo[l] > 1e-12)) {
        closed = std::max(closed, b.upper);
        continue;
      }
      for (int half = 0; half < 2; ++half) {
        Box c = b;
        (half == 0 ? c.hi[l] : c.lo[l]) = m;
        bound(c);
        ++boxes;
        offer(f, c);
        if (c.upper <= threshold(best.load())) closed = std::max(closed, c.upper);
        else open.push(c);
      }
    }
    upper[k] = std::max(closed, open.empty() ? 0.0 : open.top().upper);
  };
  const int threads = std::max(1, std::min<int>(o.threads, static_cast<int>(fs.size())));
  auto worker = [&] {
    for (std::size_t k; (k = next++) < fs.size();) {
      if (timed_out.load()) {
        upper[k] = fs[k].global;
        continue;
      }
      search(k);
    }
  };
  if (threads == 1) worker();
  else {
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t) pool.emplace_back(worker);
    for (auto& t : pool) t.join();
  }
  s.upper = std::max(best.load(), unprepared);
  for (double u : upper) s.upper = std::max(s.upper, u);
  if (setup_cut) timed_out.store(true);
  s.boxes = boxes.load();
  s.complete = !timed_out.load() && s.upper - s.attained <= o.tolerance * s.attained + floor;
  s.gap = s.attained > 0 ? (s.upper - s.attained) / s.attained : s.upper;
  s.seconds = std::chrono::duration<double>(clock::now() - start).count();
  return s;
}

}  // namespace rcgain
