#include "rcgain/l2_linearised.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

#include "rcgain/dynamics.hpp"

namespace rcgain {
namespace {

/// M(q_d), D_q = ∂τ/∂q̇ and K_q = ∂τ/∂q at the instant t, by central differences of the inverse
/// dynamics (step 1e-6 · (1 + |x|): the dynamics are smooth trigonometric functions, so the
/// truncation error ~h² and the rounding ~u/h are both near 1e-12 of the terms).
struct Frozen {
  Eigen::MatrixXd M, Dq, Kq;
};

Frozen frozen_at(const ClosedLoop& loop, double t) {
  const Model& model = loop.plant_model;
  const int n = model.n;
  Data data(n);
  std::vector<double> q(n), qd(n), qdd(n);
  loop.reference.eval(t, q.data(), qd.data(), qdd.data());
  Frozen f;
  const std::vector<double>& Mq = mass_matrix(model, data, q.data());
  f.M = Eigen::Map<const Eigen::MatrixXd>(Mq.data(), n, n);
  f.Dq.resize(n, n);
  f.Kq.resize(n, n);
  for (int j = 0; j < n; ++j) {
    for (int which = 0; which < 2; ++which) {
      std::vector<double>& x = which == 0 ? q : qd;
      const double x0 = x[j], h = 1e-6 * (1 + std::fabs(x0));
      x[j] = x0 + h;
      const std::vector<double> up = rnea(model, data, q.data(), qd.data(), qdd.data());
      x[j] = x0 - h;
      const std::vector<double> down = rnea(model, data, q.data(), qd.data(), qdd.data());
      x[j] = x0;
      for (int i = 0; i < n; ++i) (which == 0 ? f.Kq : f.Dq)(i, j) = (up[i] - down[i]) / (2 * h);
    }
  }
  return f;
}

double gain_of(const ClosedLoop& loop, const Frozen& f, double nu, std::vector<std::complex<double>>* direction) {
  const Gains& g = loop.gains;
  const int n = static_cast<int>(f.M.rows());
  const double omega = loop.reference.omega;
  using C = std::complex<double>;
  const C s(0, nu);
  Eigen::MatrixXcd A = (s * s) * f.M.cast<C>() + s * f.Dq.cast<C>() + f.Kq.cast<C>();
  for (int i = 0; i < n; ++i) {
    C h = g.KI[i] != 0 ? C(g.KI[i]) / s : C(0);
    for (int k = 1; k <= g.N; ++k) {
      const double q = g.Q[k - 1][i], w = k * omega;
      if (q != 0) h += q * q * s / (s * s + w * w);
    }
    A(i, i) += s * g.Kd[i] + g.Kp[i] + h * (s + g.alpha);
  }
  // G_x = S⁻¹ (s + α) A⁻¹ S⁻¹: the rows and columns of A⁻¹ divided by s_i
  Eigen::MatrixXcd G = (s + g.alpha) * A.partialPivLu().inverse();
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) G(i, j) /= g.coordinates.s(i) * g.coordinates.s(j);
  const Eigen::JacobiSVD<Eigen::MatrixXcd> svd(G, direction ? Eigen::ComputeFullV : 0);
  if (direction) {
    direction->resize(n);
    for (int i = 0; i < n; ++i) (*direction)[i] = svd.matrixV()(i, 0) / g.coordinates.s(i);  // d = S⁻¹ v
  }
  return svd.singularValues()(0);
}

}  // namespace

double linearised_gain_at(const ClosedLoop& loop, double t, double nu, std::vector<std::complex<double>>* direction) {
  return gain_of(loop, frozen_at(loop, t), nu, direction);
}

LinearisedGain linearised_l2_gain(const ClosedLoop& loop, double nu_lo, double nu_hi, int instants, int frequencies) {
  LinearisedGain out;
  out.instants = instants;
  out.frequencies = frequencies;
  const double period = loop.reference.period();
  std::vector<Frozen> frozen;
  for (int j = 0; j < instants; ++j) frozen.push_back(frozen_at(loop, period * j / instants));
  // the grid avoids the oscillators' own frequencies kω, where H(s) has its poles and G its zeros
  auto nu_at = [&](int k) { return nu_lo * std::pow(nu_hi / nu_lo, (k + 0.5) / frequencies); };
  int best_j = 0;
  for (int j = 0; j < instants; ++j)
    for (int k = 0; k < frequencies; ++k) {
      const double v = gain_of(loop, frozen[j], nu_at(k), nullptr);
      if (v > out.hinf) out.hinf = v, out.frequency = nu_at(k), best_j = j;
    }
  // golden-section search in log ν between the best grid point's neighbours, at its instant
  const double step = std::log(nu_hi / nu_lo) / frequencies;
  double lo = std::log(out.frequency) - step, hi = std::log(out.frequency) + step;
  const double phi = (std::sqrt(5.0) - 1) / 2;
  auto f = [&](double x) { return gain_of(loop, frozen[best_j], std::exp(x), nullptr); };
  double x1 = hi - phi * (hi - lo), x2 = lo + phi * (hi - lo), f1 = f(x1), f2 = f(x2);
  for (int it = 0; it < 40; ++it) {
    if (f1 > f2) {
      hi = x2, x2 = x1, f2 = f1, x1 = hi - phi * (hi - lo), f1 = f(x1);
    } else {
      lo = x1, x1 = x2, f1 = f2, x2 = lo + phi * (hi - lo), f2 = f(x2);
    }
  }
  const double x = f1 > f2 ? x1 : x2;
  if (std::max(f1, f2) > out.hinf) out.hinf = std::max(f1, f2), out.frequency = std::exp(x);
  out.at_t = period * best_j / instants;
  gain_of(loop, frozen[best_j], out.frequency, &out.direction);
  return out;
}

}  // namespace rcgain
