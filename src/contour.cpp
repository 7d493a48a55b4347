#include "rcgain/contour.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace rcgain {

ContourGrid gamma_grid(const DesignScalars& c, const GainScalars& g, const GridAxis& alpha, const GridAxis& kd) {
  ContourGrid r;
  r.alpha = alpha;
  r.kd = kd;
  r.kp = g.kp;
  r.kD1 = g.kD1;
  r.gamma.assign(static_cast<std::size_t>(alpha.n) * kd.n, std::numeric_limits<double>::infinity());
  r.min_gamma = std::numeric_limits<double>::infinity();
  for (int i = 0; i < alpha.n; ++i) {
    const double a = alpha.at(i);
    if (!(g.kD1 > a * c.kc1)) continue;  // (38)
    for (int j = 0; j < kd.n; ++j) {
      L2Gain l = l2_gain(c, a, g.kp, kd.at(j));  // valid ⇔ (39), (40)
      if (!l.valid) continue;
      r.gamma[static_cast<std::size_t>(i) * kd.n + j] = l.gamma;
      ++r.certified_points;
      if (l.gamma < r.min_gamma) {
        r.min_gamma = l.gamma;
        r.min_alpha = a;
        r.min_kd = kd.at(j);
      }
    }
  }
  // Levels: round values (1, 1.5, 2, 3, 4, 5, 7 per decade) from the smallest certified γ up
  // to 20× it.
  if (std::isfinite(r.min_gamma)) {
    double base = std::pow(10.0, std::floor(std::log10(r.min_gamma)));
    for (double dec = base; dec < 100 * r.min_gamma; dec *= 10)
      for (double m : {1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 7.0})
        if (m * dec > r.min_gamma && m * dec <= 20 * r.min_gamma) r.levels.push_back(m * dec);
  }
  return r;
}

nlohmann::json contour_json(const Case& c, const Certificate& design, const ContourGrid& grid) {
  using nlohmann::json;
  json j;
  j["schema_version"] = 1;
  j["case"] = c.file;
  j["constants_source"] = design.source == ConstantsSource::Certified ? "certified" : "reported";
  j["c1"] = design.value("c1");
  j["c2"] = design.value("c2");
  j["kc1"] = design.value("kc1");
  j["lambda_max_M"] = design.value("lambda_max_M");
  j["lambda_min_Kp"] = grid.kp;
  j["kD1"] = grid.kD1;
  std::vector<double> a(grid.alpha.n), k(grid.kd.n);
  for (int i = 0; i < grid.alpha.n; ++i) a[i] = grid.alpha.at(i);
  for (int i = 0; i < grid.kd.n; ++i) k[i] = grid.kd.at(i);
  j["alpha"] = a;
  j["kd"] = k;
  json rows = json::array();  // gamma[i_alpha][i_kd], null where not certified
  for (int i = 0; i < grid.alpha.n; ++i) {
    json row = json::array();
    for (int m = 0; m < grid.kd.n; ++m) {
      double v = grid.gamma[static_cast<std::size_t>(i) * grid.kd.n + m];
      row.push_back(std::isfinite(v) ? json(v) : json(nullptr));
    }
    rows.push_back(row);
  }
  j["gamma"] = rows;
  j["levels"] = grid.levels;
  j["design_point"] = {{"alpha", design.gains.alpha},
                       {"kd", design.gains.kd},
                       {"gamma", design.gamma ? json(*design.gamma) : json(nullptr)}};
  j["minimum_on_grid"] = std::isfinite(grid.min_gamma)
                             ? json{{"alpha", grid.min_alpha}, {"kd", grid.min_kd}, {"gamma", grid.min_gamma}}
                             : json(nullptr);
  return j;
}

std::string contour_csv(const ContourGrid& grid) {
  std::ostringstream o;
  o.precision(12);
  // a point where (38)-(40) do not hold has no γ: its field is empty and `certified` says 0 (no
  // "inf", which CSV readers take for a number)
  o << "alpha,kd,gamma,certified\n";
  for (int i = 0; i < grid.alpha.n; ++i)
    for (int m = 0; m < grid.kd.n; ++m) {
      const double v = grid.gamma[static_cast<std::size_t>(i) * grid.kd.n + m];
      o << grid.alpha.at(i) << "," << grid.kd.at(m) << ",";
      if (std::isfinite(v)) o << v << ",1\n";
      else o << ",0\n";
    }
  return o.str();
}

}  // namespace rcgain
