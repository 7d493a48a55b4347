#include "rcgain/reference_json.hpp"
#include "rcgain/reference.hpp"

#include <algorithm>
#include <map>

#include "rcgain/branch_and_bound.hpp"
#include "rcgain/grad_dual.hpp"
#include "rcgain/interval.hpp"

namespace rcgain {

namespace {
std::vector<double> joint_vector(const Field& f, int n) {
  std::vector<double> v = f.numbers();
  if (static_cast<int>(v.size()) != n)
    f.fail("must have one value per joint (" + std::to_string(n) + "), got " + std::to_string(v.size()));
  return v;
}
}  // namespace

Reference parse_reference(const Field& f, int n) {
  Reference r;
  const bool sines = f.has("terms");
  if (sines) f.allow_only({"omega", "period", "terms", "description"});
  else f.allow_only({"omega", "period", "a0", "harmonics", "description"});
  if (f.has("omega") == f.has("period")) f.fail("give exactly one of \"omega\" and \"period\"");
  r.omega = f.has("omega") ? f.at("omega").positive() : 2 * M_PI / f.at("period").positive();
  std::map<int, Harmonic> by_k;
  auto harmonic = [&](int k) -> Harmonic& {
    Harmonic& h = by_k[k];
    h.k = k;
    h.a.resize(n, 0.0);
    h.b.resize(n, 0.0);
    return h;
  };
  if (sines) {
    r.a0.assign(n, 0.0);
    Field terms = f.at("terms");
    if (terms.size() == 0) terms.fail("needs at least one term");
    for (std::size_t i = 0; i < terms.size(); ++i) {
      Field t = terms.at(i);
      t.allow_only({"joint", "k", "amplitude", "phase"});
      int joint = t.at("joint").integer();
      if (joint < 1 || joint > n) t.at("joint").fail("joint must be 1.." + std::to_string(n));
      int k = t.at("k").integer();
      if (k < 1) t.at("k").fail("harmonic number must be >= 1");
      double A = t.at("amplitude").number(), phi = t.has("phase") ? t.at("phase").number() : 0.0;
      // A sin(kωt + φ) = A sin φ · cos(kωt) + A cos φ · sin(kωt)
      Harmonic& h = harmonic(k);
      h.a[joint - 1] += A * std::sin(phi);
      h.b[joint - 1] += A * std::cos(phi);
    }
  } else {
    r.a0 = joint_vector(f.at("a0"), n);
    Field hs = f.at("harmonics");
    for (std::size_t i = 0; i < hs.size(); ++i) {
      Field h = hs.at(i);
      h.allow_only({"k", "a", "b"});
      int k = h.at("k").integer();
      if (k < 1) h.at("k").fail("harmonic number must be >= 1");
      if (by_k.count(k)) h.at("k").fail("harmonic " + std::to_string(k) + " given twice");
      Harmonic& H = harmonic(k);
      H.a = h.has("a") ? joint_vector(h.at("a"), n) : std::vector<double>(n, 0.0);
      H.b = h.has("b") ? joint_vector(h.at("b"), n) : std::vector<double>(n, 0.0);
    }
  }
  for (auto& [k, h] : by_k) r.harmonics.push_back(h);
  return r;
}

namespace {

/// ‖q_d^(order)(t)‖² over a box of t, with its derivative in t for the mean-value form.
class NormEvaluator {
 public:
  NormEvaluator(const Reference& r, int order) : r_(r), order_(order) {}
  BoxBound operator()(const std::vector<Interval>& box) {
    using G = GradDual<Interval, 1>;
    const int n = r_.dof();
    const double m = box[0].mid();
    auto value = [&](auto t) {
      using T = decltype(t);
      std::vector<T> v(n);
      if (order_ == 1) r_.eval(t, static_cast<T*>(nullptr), v.data(), static_cast<T*>(nullptr));
      else r_.eval(t, static_cast<T*>(nullptr), static_cast<T*>(nullptr), v.data());
      T s(0.0);
      for (const T& x : v) s = s + x * x;
      return s;
    };
    Interval fm = value(Interval(m));
    G fx = value(G::variable(box[0], 0));
    Interval mvf = fm + (fx.live ? fx.g[0] * (box[0] - Interval(m)) : Interval(0.0));
    Interval enc = intersect(fx.v, mvf);
    BoxBound b;
    b.upper = enc.upper();
    b.attained = fm.lower();
    b.at = {m};
    b.split = 0;
    return b;
  }

 private:
  const Reference& r_;
  int order_;
};

}  // namespace

SupNorm reference_sup_norm(const Reference& r, int order, double tolerance) {
  BranchAndBoundOptions o;
  o.tolerance = tolerance;
  o.absolute_tolerance = 1e-300;
  o.threads = 1;
  Interval period = Interval(2.0) * Interval(M_PI, std::nextafter(M_PI, 4.0)) / Interval(r.omega);
  BranchAndBoundSummary s = maximize({Interval(0.0, period.upper())}, [&] { return BoxEvaluator(NormEvaluator(r, order)); }, o);
  SupNorm out;
  out.upper = sqrt(Interval(std::max(0.0, s.upper))).upper();  // sup ‖·‖ = √(sup ‖·‖²)
  out.attained = std::sqrt(std::max(0.0, s.attained));
  out.at_t = s.at.empty() ? 0.0 : s.at[0];
  out.gap = out.attained > 0 ? (out.upper - out.attained) / out.attained : out.upper;
  out.complete = s.complete;
  // (21): Σ_k (kω)^order (‖a_k‖ + ‖b_k‖), rounded up
  Interval est(0.0);
  for (const Harmonic& h : r.harmonics) {
    Interval na(0.0), nb(0.0);
    for (int i = 0; i < r.dof(); ++i) {
      na += Interval(h.a[i]) * Interval(h.a[i]);
      nb += Interval(h.b[i]) * Interval(h.b[i]);
    }
    Interval w = Interval(static_cast<double>(h.k)) * Interval(r.omega);
    Interval wp = order == 1 ? w : w * w;
    est += wp * (sqrt(na) + sqrt(nb));
  }
  out.estimate21 = est.upper();
  return out;
}

}  // namespace rcgain
