// γ(α, λm{Kd}) on a grid at fixed λm{Kp} and kD1 (the paper's Fig. 1); +∞ where a condition of
// (38)–(40) fails.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "rcgain/case.hpp"
#include "rcgain/certificate.hpp"
#include "rcgain/l2_gain.hpp"

namespace rcgain {

struct GridAxis {
  double lo = 0, hi = 1;
  int n = 2;
  double at(int i) const { return lo + (hi - lo) * i / (n - 1); }
};

struct ContourGrid {
  GridAxis alpha, kd;
  double kp = 0, kD1 = 0;
  std::vector<double> gamma;  ///< gamma[i_alpha * kd.n + i_kd]; +∞ where not certified
  long certified_points = 0;
  double min_gamma = 0, min_alpha = 0, min_kd = 0;
  std::vector<double> levels;  ///< contour levels for plotting
};

/// Evaluates the grid (double precision; the certificate's γ is the sound value at one point).
ContourGrid gamma_grid(const DesignScalars& c, const GainScalars& g, const GridAxis& alpha, const GridAxis& kd);

nlohmann::json contour_json(const Case& c, const Certificate& design, const ContourGrid& grid);
std::string contour_csv(const ContourGrid& grid);

}  // namespace rcgain
