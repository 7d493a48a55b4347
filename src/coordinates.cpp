// Coordinates x = S⁻¹q (coordinates.hpp).
#include "rcgain/coordinates.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "rcgain/dynamics.hpp"

namespace rcgain {

bool Coordinates::identity() const {
  for (double v : scale)
    if (v != 1.0) return false;
  return true;
}

const char* Coordinates::kind_name() const {
  switch (kind) {
    case CoordinatesKind::Joint: return "joint";
    case CoordinatesKind::Inertia: return "inertia";
    case CoordinatesKind::Explicit: return "explicit";
  }
  return "joint";
}

std::string Coordinates::describe() const {
  if (kind == CoordinatesKind::Joint || scale.empty()) return "joint (S = I)";
  std::string out = kind_name();
  char buf[64];
  if (kind == CoordinatesKind::Inertia) {
    std::snprintf(buf, sizeof buf, " (S_ii = M_ii(q_d(0))^(-%g/2))", beta);
    out += buf;
  }
  out += ": S = diag(";
  for (std::size_t i = 0; i < scale.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%s%.5g", i ? ", " : "", scale[i]);
    out += buf;
  }
  return out + ")";
}

Coordinates joint_coordinates() { return {}; }

Coordinates inertia_coordinates(const Model& model, const Reference& reference, double beta) {
  if (!(beta >= 0 && beta <= 1)) throw std::invalid_argument("inertia coordinates: beta must be in [0, 1]");
  const int n = model.n;
  std::vector<double> q(n);
  reference.eval(0.0, q.data(), static_cast<double*>(nullptr), static_cast<double*>(nullptr));
  Data data(n);
  const std::vector<double>& M = mass_matrix(model, data, q.data());
  Coordinates c;
  c.kind = CoordinatesKind::Inertia;
  c.beta = beta;
  for (int i = 0; i < n; ++i) {
    const double m = M[static_cast<std::size_t>(i) * n + i];
    if (!(m > 0) || !std::isfinite(m)) throw std::invalid_argument("inertia coordinates: M_ii(q_d(0)) is not positive");
    c.scale.push_back(std::pow(m, -0.5 * beta));
  }
  return c;
}

Coordinates explicit_coordinates(std::vector<double> scale) {
  for (double v : scale)
    if (!(v > 0) || !std::isfinite(v)) throw std::invalid_argument("coordinates: every scale must be a positive finite number");
  Coordinates c;
  c.kind = CoordinatesKind::Explicit;
  c.scale = std::move(scale);
  return c;
}

bool same_scale(const Coordinates& a, const Coordinates& b) {
  if (a.identity() && b.identity()) return true;
  return a.scale == b.scale;
}

Reference scaled_reference(const Reference& reference, const Coordinates& coordinates) {
  if (coordinates.scale.empty()) return reference;
  Reference x = reference;
  const int n = reference.dof();
  for (int i = 0; i < n; ++i) {
    const double s = coordinates.s(i);
    x.a0[i] /= s;
    for (Harmonic& h : x.harmonics) {
      h.a[i] /= s;
      h.b[i] /= s;
    }
  }
  return x;
}

Interval entry_weight(const Coordinates& coordinates, const int* index, int count) {
  Interval w(1.0);
  for (int m = 0; m < count; ++m) w = w * Interval(coordinates.s(index[m]));
  return w;
}

std::vector<Interval> tensor_weights(const Coordinates& coordinates, int n, int rank) {
  std::size_t size = 1;
  for (int r = 0; r < rank; ++r) size *= static_cast<std::size_t>(n);
  std::vector<Interval> w(size, Interval(1.0));
  std::vector<int> digits(static_cast<std::size_t>(rank));
  for (std::size_t e = 0; e < size; ++e) {
    std::size_t rest = e;
    for (int r = rank - 1; r >= 0; --r) {
      digits[static_cast<std::size_t>(r)] = static_cast<int>(rest % static_cast<std::size_t>(n));
      rest /= static_cast<std::size_t>(n);
    }
    w[e] = entry_weight(coordinates, digits.data(), rank);
  }
  return w;
}

double scaled_min_diagonal(const Coordinates& coordinates, const std::vector<double>& v) {
  double m = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < v.size(); ++i) {
    const Interval s(coordinates.s(static_cast<int>(i)));
    m = std::min(m, (s * s * Interval(v[i])).lower());
  }
  return m;
}

}  // namespace rcgain
