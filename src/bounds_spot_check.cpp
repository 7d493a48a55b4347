#include "rcgain/bounds_spot_check.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <Eigen/Eigenvalues>

#include "rcgain/dynamics.hpp"
#include "rcgain/error.hpp"

namespace rcgain {
namespace {

double frobenius(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return std::sqrt(s);
}

double largest_magnitude(const std::vector<double>& v) {
  double m = 0;
  for (double x : v) m = std::max(m, std::fabs(x));
  return m;
}

/// v (a flat tensor of `rank` indices over n joints, the first index fastest) with each entry
/// times the product of s over its indices: the scaled model's entries. In double and apart from
/// tensor_weights (coordinates.hpp, the searches' interval weights) on purpose: the soundness tests
/// sample this function to check those searches, weights included.
std::vector<double> weighted(std::vector<double> v, int n, int rank, const Coordinates& coords) {
  if (coords.identity()) return v;
  for (std::size_t e = 0; e < v.size(); ++e) {
    std::size_t rest = e;
    double w = 1;
    for (int r = 0; r < rank; ++r) {
      w *= coords.s(static_cast<int>(rest % static_cast<std::size_t>(n)));
      rest /= static_cast<std::size_t>(n);
    }
    v[e] *= w;
  }
  return v;
}

}  // namespace

double constant_quantity_at(const std::string& name, const Model& model, DynamicsDerivatives<double>& der,
                            const std::vector<double>& q, BoundForm form, const Coordinates& coords) {
  const int n = model.n;
  const bool norm = form == BoundForm::Norm;
  // the paper's form multiplies the largest entry by n^k (k = 1, 2, 2, 3), the norm form takes the
  // Frobenius norm of the whole tensor (bounds.hpp)
  auto quantity = [&](const std::vector<double>& t, int power) {
    return norm ? frobenius(t) : std::pow(static_cast<double>(n), power) * largest_magnitude(t);
  };
  std::vector<double> M, dM, d2M, g, dg;
  if (name == "kg") {
    der.gravity_jacobian(q.data(), g, dg);
    return quantity(weighted(dg, n, 2, coords), 1);
  }
  if (name == "kM" || name == "kc1") {
    der.mass_matrix_jacobian(q.data(), M, dM);
    return quantity(weighted(name == "kM" ? dM : christoffel(n, dM), n, 3, coords), 2);
  }
  if (name == "kc2") {
    der.mass_matrix_hessian(q.data(), dM, d2M);
    return quantity(weighted(christoffel_derivatives(n, d2M), n, 4, coords), 3);
  }
  Data data(n);
  const std::vector<double>& Mq = mass_matrix(model, data, q.data());
  Eigen::MatrixXd Mx = Eigen::Map<const Eigen::MatrixXd>(Mq.data(), n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) Mx(i, j) *= coords.s(i) * coords.s(j);
  const Eigen::VectorXd ev = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(Mx, Eigen::EigenvaluesOnly).eigenvalues();
  if (name == "lambda_max_M") return ev(n - 1);
  if (name == "lambda_min_M") return ev(0);
  throw std::invalid_argument("constant_quantity_at: no constant named " + name);
}

std::vector<std::vector<double>> spot_check_postures(int n) {
  // the Kronecker sequence k·(φ₁, …, φₙ) mod 1 with φ_i the fractional parts of √p_i (p_i the
  // primes): well spread over the torus for any n, and the same every time
  static const double primes[] = {2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47, 53};
  std::vector<std::vector<double>> out{std::vector<double>(n, 0.0)};
  for (int k = 1; k < kSpotCheckPostures; ++k) {
    std::vector<double> q(n);
    for (int i = 0; i < n; ++i) {
      const double root = std::sqrt(primes[i % 16] + 16.0 * (i / 16));
      const double frac = std::fmod(k * (root - std::floor(root)), 1.0);
      q[i] = -M_PI + 2 * M_PI * frac;
    }
    out.push_back(std::move(q));
  }
  return out;
}

void spot_check_bounds(const BoundsReport& bounds, const Robot& robot, const std::string& file) {
  const int n = robot.dof();
  std::vector<double> masses{robot.payload.present ? robot.payload.mass_min : 0.0};
  if (robot.payload.is_range()) masses.push_back(robot.payload.mass_max);
  const std::vector<std::vector<double>> postures = spot_check_postures(n);
  char buf[320];
  for (double mass : masses) {
    const Model model = build_model<double>(robot, mass);
    DynamicsDerivatives<double> der(model);
    for (const BoundConstant& c : bounds.constants) {
      const std::string field = "/constants/" + c.name;
      const double slack = 1e-6 * std::fabs(c.bound) + c.absolute_floor;
      // where the file says the value is attained: at its payload mass (the lightest when the file
      // names none and the robot has one mass)
      const bool at_this_mass = c.at_mass == mass || (masses.size() == 1 && (c.at_mass == 0 || c.at_mass == mass));
      if (at_this_mass && static_cast<int>(c.at_q.size()) == n) {
        const double v = constant_quantity_at(c.name, model, der, c.at_q, bounds.form, bounds.coordinates);
        if (!(std::fabs(v - c.attained) <= 1e-6 * std::fabs(c.attained) + c.absolute_floor)) {
          std::snprintf(buf, sizeof buf,
                        "the robot gives %.10g at the file's at_q, where the file says %.10g is attained: the file does "
                        "not describe this robot (edited, or written for another model); compute it again with rcgain "
                        "bounds",
                        v, c.attained);
          throw InputError(file, field + "/attained", buf);
        }
      }
      for (const std::vector<double>& q : postures) {
        const double v = constant_quantity_at(c.name, model, der, q, bounds.form, bounds.coordinates);
        const bool beyond = c.is_lower ? !(v >= c.bound - slack) : !(v <= c.bound + slack);
        if (!beyond) continue;
        std::string at;
        for (int i = 0; i < n; ++i) at += (i ? ", " : "") + std::to_string(q[i]);
        std::snprintf(buf, sizeof buf, "the robot gives %.10g at q = (%s)%s, %s the file's %s bound %.10g: not a bound for this robot; compute it again with rcgain bounds",
                      v, at.c_str(), masses.size() > 1 ? (" with payload mass " + std::to_string(mass)).c_str() : "",
                      c.is_lower ? "below" : "above", c.is_lower ? "lower" : "upper", c.bound);
        throw InputError(file, field + (c.is_lower ? "/lower" : "/upper"), buf);
      }
    }
  }
}

}  // namespace rcgain
