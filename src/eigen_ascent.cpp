// climb_extreme_eigenvalue (eigen_ascent.hpp).
#include "rcgain/eigen_ascent.hpp"

#include <cmath>

#include <Eigen/Eigenvalues>

namespace rcgain {

double extreme_eigenvalue(const Model& model, DataTpl<double>& data, const std::vector<double>& q, bool top,
                          const std::vector<double>& scale) {
  const int n = model.n;
  const std::vector<double>& M = mass_matrix(model, data, q.data());
  Eigen::MatrixXd A(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) A(i, j) = scale.empty() ? M[i * n + j] : scale[i] * M[i * n + j] * scale[j];
  const Eigen::VectorXd ev = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(A, Eigen::EigenvaluesOnly).eigenvalues();
  return top ? ev(n - 1) : -ev(0);
}

double climb_extreme_eigenvalue(const Model& model, DataTpl<double>& data, std::vector<double>& q, bool top,
                                const std::vector<double>& scale) {
  double best = extreme_eigenvalue(model, data, q, top, scale);
  std::vector<double> trial = q;
  for (double h = 1.0 / 16; h >= 1e-8;) {
    bool moved = false;
    for (int j = 1; j < model.n; ++j)
      for (double step : {h, -h}) {
        trial[j] = std::remainder(q[j] + step, 2 * M_PI);
        const double v = extreme_eigenvalue(model, data, trial, top, scale);
        if (v > best) {
          best = v;
          q[j] = trial[j];
          moved = true;
          break;
        }
        trial[j] = q[j];
      }
    if (!moved) h /= 2;
  }
  return best;
}

}  // namespace rcgain
