// Trigonometric polynomials with interval coefficients (trig_poly.hpp).
#include "rcgain/trig_poly.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>

namespace rcgain {

namespace {

long ipow(int b, int e) {
  long r = 1;
  for (int i = 0; i < e; ++i) r *= b;
  return r;
}

/// The basis index of variable l in the flat index.
int digit(long index, long stride, int P) { return static_cast<int>((index / stride) % P); }

bool is_zero(const Interval& x) { return x.lower() == 0 && x.upper() == 0; }

}  // namespace

Interval TrigPoly::operator()(const std::vector<Interval>& q) const {
  const int P = basis(), d = static_cast<int>(vars.size());
  std::vector<std::vector<Interval>> phi(d, std::vector<Interval>(P));
  for (int l = 0; l < d; ++l) {
    phi[l][0] = Interval(1.0);
    for (int k = 1; k <= K; ++k) {
      const Interval a = Interval(static_cast<double>(k)) * q[vars[l]];
      phi[l][2 * k - 1] = cos(a);
      phi[l][2 * k] = sin(a);
    }
  }
  Interval s(0.0);
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (is_zero(c[i])) continue;
    Interval t = c[i];
    long stride = 1;
    for (int l = 0; l < d; ++l, stride *= P) t *= phi[l][digit(static_cast<long>(i), stride, P)];
    s += t;
  }
  return s;
}

std::vector<TrigPoly> interpolate_trig(const std::vector<int>& vars, int K, int E,
                                       const std::function<void(const std::vector<Interval>&, std::vector<Interval>&)>& values) {
  const int P = 2 * K + 1, d = static_cast<int>(vars.size());
  const long G = ipow(P, d);
  // interval nodes 2πt/P and the DFT weights w[k][t]: 1/P, (2/P) cos(kθ_t), (2/P) sin(kθ_t)
  const Interval two_pi = Interval(2.0) * pi_enclosure();
  std::vector<Interval> node(P);
  for (int t = 0; t < P; ++t) node[t] = two_pi * Interval(static_cast<double>(t)) / Interval(static_cast<double>(P));
  std::vector<std::vector<Interval>> w(P, std::vector<Interval>(P));
  for (int t = 0; t < P; ++t) {
    w[0][t] = Interval(1.0) / Interval(static_cast<double>(P));
    for (int k = 1; k <= K; ++k) {
      const Interval a = Interval(static_cast<double>(k)) * node[t];
      w[2 * k - 1][t] = Interval(2.0) * cos(a) / Interval(static_cast<double>(P));
      w[2 * k][t] = Interval(2.0) * sin(a) / Interval(static_cast<double>(P));
    }
  }
  // values on the grid, [g][e]
  std::vector<Interval> data(static_cast<std::size_t>(G) * E), out(E);
  std::vector<Interval> theta(d);
  for (long g = 0; g < G; ++g) {
    long stride = 1;
    for (int l = 0; l < d; ++l, stride *= P) theta[l] = node[digit(g, stride, P)];
    values(theta, out);
    if (static_cast<int>(out.size()) != E) throw std::logic_error("interpolate_trig: wrong number of values");
    std::copy(out.begin(), out.end(), data.begin() + g * E);
  }
  // separable transform, one variable at a time
  std::vector<Interval> next(data.size());
  long stride = 1;
  for (int l = 0; l < d; ++l, stride *= P) {
    for (long g = 0; g < G; ++g) {
      const int m = digit(g, stride, P);
      const long base = g - m * stride;
      for (int e = 0; e < E; ++e) {
        Interval s(0.0);
        for (int t = 0; t < P; ++t) s += w[m][t] * data[(base + t * stride) * E + e];
        next[g * E + e] = s;
      }
    }
    data.swap(next);
  }
  std::vector<TrigPoly> polys(E);
  for (int e = 0; e < E; ++e) {
    polys[e].vars = vars;
    polys[e].K = K;
    polys[e].c.resize(G);
    for (long g = 0; g < G; ++g) polys[e].c[g] = data[g * E + e];
  }
  return polys;
}

TrigPoly derivative(const TrigPoly& p, int joint) {
  TrigPoly r = p;
  std::fill(r.c.begin(), r.c.end(), Interval(0.0));
  const auto it = std::find(p.vars.begin(), p.vars.end(), joint);
  if (it == p.vars.end()) return r;
  const int P = p.basis();
  const long stride = ipow(P, static_cast<int>(it - p.vars.begin()));
  for (long i = 0; i < static_cast<long>(p.c.size()); ++i) {
    const int m = digit(i, stride, P);
    if (m == 0) continue;
    const int k = (m + 1) / 2;
    const long base = i - m * stride;
    if (m % 2 == 1) r.c[base + (m + 1) * stride] = -Interval(static_cast<double>(k)) * p.c[i];  // cos → −k sin
    else r.c[base + (m - 1) * stride] = Interval(static_cast<double>(k)) * p.c[i];             // sin → k cos
  }
  return r;
}

TrigPoly combine(const std::vector<std::pair<double, const TrigPoly*>>& terms) {
  TrigPoly r = *terms.front().second;
  std::fill(r.c.begin(), r.c.end(), Interval(0.0));
  for (const auto& [w, p] : terms) {
    if (p->vars != r.vars || p->K != r.K) throw std::logic_error("combine: polynomials on different variables");
    const Interval wi(w);
    for (std::size_t i = 0; i < r.c.size(); ++i)
      if (!is_zero(p->c[i])) r.c[i] += wi * p->c[i];
  }
  return r;
}

void drop_dependence(TrigPoly& p, const std::vector<int>& joints) {
  const int P = p.basis();
  long stride = 1;
  for (std::size_t l = 0; l < p.vars.size(); ++l, stride *= P) {
    if (std::find(joints.begin(), joints.end(), p.vars[l]) == joints.end()) continue;
    for (long i = 0; i < static_cast<long>(p.c.size()); ++i)
      if (digit(i, stride, P) != 0) p.c[i] = Interval(0.0);
  }
}

TrigPoly compact(const TrigPoly& p) {
  const int P = p.basis(), d = static_cast<int>(p.vars.size());
  std::vector<int> keep;
  long stride = 1;
  for (int l = 0; l < d; ++l, stride *= P) {
    bool used = false;
    for (long i = 0; i < static_cast<long>(p.c.size()) && !used; ++i)
      used = digit(i, stride, P) != 0 && !is_zero(p.c[i]);
    if (used) keep.push_back(l);
  }
  TrigPoly r;
  r.K = p.K;
  for (int l : keep) r.vars.push_back(p.vars[l]);
  const long G = ipow(P, static_cast<int>(keep.size()));
  r.c.resize(G);
  for (long g = 0; g < G; ++g) {
    long src = 0, s = 1;
    for (std::size_t k = 0; k < keep.size(); ++k, s *= P) src += digit(g, s, P) * ipow(P, keep[k]);
    r.c[g] = p.c[src];
  }
  return r;
}

std::vector<TrigPoly> merge_equal_up_to_sign(const std::vector<TrigPoly>& family, double relative,
                                             std::vector<int>* origin, std::vector<int>* assignment) {
  std::vector<TrigPoly> out;
  if (assignment) assignment->assign(family.size(), -1);
  std::vector<double> scale, sign;  // each output's largest midpoint magnitude and its sign
  if (origin) origin->clear();
  auto keep = [&](std::size_t e, double m, double sg) {
    out.push_back(family[e]);
    scale.push_back(m);
    sign.push_back(sg);
    if (origin) origin->push_back(static_cast<int>(e));
    if (assignment) (*assignment)[e] = static_cast<int>(out.size()) - 1;
  };
  // candidates share a key: variables, degree and the coefficients' midpoints normalised by the
  // largest and its sign (that of the first coefficient above 1e-3 of it), quantised at 2^-20 (a
  // pair straddling a quantisation step is not merged: sound, only less merged); the merge itself
  // checks the tolerance exactly
  std::map<std::vector<long long>, std::vector<std::size_t>> by_key;
  for (std::size_t e = 0; e < family.size(); ++e) {
    const TrigPoly& p = family[e];
    double m = 0;
    for (const Interval& c : p.c) m = std::max(m, std::fabs(c.mid()));
    if (!std::isfinite(m) || !(m > 0)) {  // zero and non-finite members stay as they are
      keep(e, m, 1);
      continue;
    }
    double sg = 1;
    for (const Interval& c : p.c)
      if (std::fabs(c.mid()) > 1e-3 * m) {
        sg = c.mid() > 0 ? 1 : -1;
        break;
      }
    std::vector<long long> key(p.vars.begin(), p.vars.end());
    key.push_back(-1 - p.K);
    for (const Interval& c : p.c) key.push_back(std::llround(sg * c.mid() / m * 1048576.0));
    std::vector<std::size_t>& bucket = by_key[key];
    bool merged = false;
    for (std::size_t k : bucket) {
      TrigPoly& q = out[k];
      const double s = sg * sign[k];  // p's sign relative to q's
      const double tol = relative * std::max(m, scale[k]);
      bool same = true;
      for (std::size_t i = 0; i < p.c.size() && same; ++i) same = std::fabs(q.c[i].mid() - s * p.c[i].mid()) <= tol;
      if (!same) continue;
      for (std::size_t i = 0; i < p.c.size(); ++i) q.c[i] = hull(q.c[i], s > 0 ? p.c[i] : -p.c[i]);
      scale[k] = std::max(scale[k], m);
      if (assignment) (*assignment)[e] = static_cast<int>(k);
      merged = true;
      break;
    }
    if (merged) continue;
    bucket.push_back(out.size());
    keep(e, m, sg);
  }
  return out;
}

std::vector<HalfTurn> half_turn_symmetries(const std::vector<TrigPoly>& M, int n, double tolerance) {
  std::vector<HalfTurn> found;
  double scale = 0;
  for (const TrigPoly& p : M)
    for (const Interval& c : p.c) scale = std::max(scale, c.mag());
  for (int joint = 1; joint < n; ++joint) {
    // per entry, the magnitudes of its odd- and even-frequency parts in the joint
    std::vector<double> odd(n * n, 0.0), even(n * n, 0.0);
    for (int i = 0; i < n; ++i)
      for (int j = i; j < n; ++j) {
        const TrigPoly& p = M[i * n + j];
        const int P = p.basis();
        const auto it = std::find(p.vars.begin(), p.vars.end(), joint);
        long stride = 1;
        for (auto v = p.vars.begin(); v != it && v != p.vars.end(); ++v) stride *= P;
        Interval o(0.0), e(0.0);
        for (long m = 0; m < static_cast<long>(p.c.size()); ++m) {
          const int digit = it == p.vars.end() ? 0 : static_cast<int>((m / stride) % P);
          const int freq = (digit + 1) / 2;
          (freq % 2 == 1 ? o : e) += Interval(p.c[m].mag());
        }
        odd[i * n + j] = odd[j * n + i] = o.upper();
        even[i * n + j] = even[j * n + i] = e.upper();
      }
    const double thr = 1e-7 * scale;  // (an entry's part this small is taken as absent; δ counts it)
    // D by propagation: an entry with one part negligible fixes D_iD_j; a negligible entry none
    std::vector<int> D(n, 0);
    bool ok = true;
    for (int i = 0; i < n && ok; ++i) ok = odd[i * n + i] <= thr;
    for (int root = 0; root < n && ok; ++root) {
      if (D[root] != 0) continue;
      D[root] = 1;
      std::vector<int> stack{root};
      while (!stack.empty() && ok) {
        const int i = stack.back();
        stack.pop_back();
        for (int j = 0; j < n && ok; ++j) {
          if (j == i) continue;
          const bool o0 = odd[i * n + j] <= thr, e0 = even[i * n + j] <= thr;
          if (o0 && e0) continue;
          if (!o0 && !e0) {
            ok = false;
            break;
          }
          const int want = o0 ? D[i] : -D[i];
          if (D[j] == 0) {
            D[j] = want;
            stack.push_back(j);
          } else if (D[j] != want) {
            ok = false;
          }
        }
      }
    }
    if (!ok) continue;
    Interval worst(0.0);
    for (int i = 0; i < n; ++i) {
      Interval row(0.0);
      for (int j = 0; j < n; ++j) row += Interval(2.0) * Interval(D[i] * D[j] > 0 ? odd[i * n + j] : even[i * n + j]);
      if (row.upper() > worst.upper()) worst = row;
    }
    if (worst.upper() <= 1e-3 * tolerance * scale) found.push_back({joint, worst.upper()});
  }
  return found;
}

}  // namespace rcgain
