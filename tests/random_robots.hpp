// Random robots for the soundness tests and the campaign (tools/soundness-campaign.sh): DH robots
// (standard and modified) and URDF texts whose joint axes and frames are drawn near ±x, ±y, ±z on
// purpose (the near-axis cases are where frame construction loses accuracy), and the independent
// lower bound of each constant: dense sampling of the double-precision dynamics refined by a
// compass search.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "rcgain/bounds.hpp"
#include "rcgain/bounds_spot_check.hpp"
#include "rcgain/derivatives.hpp"
#include "rcgain/dynamics.hpp"
#include "rcgain/model.hpp"
#include "rcgain/robot.hpp"
#include "test_util.hpp"

namespace rcgain::test {

/// A body's inertia about its centre of mass: principal moments from second moments σ (so the
/// triangle inequality holds), turned by a random rotation.
inline Eigen::Matrix3d random_inertia(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1, 1), pos(0.05, 1);
  double sx = 0.05 * pos(rng), sy = 0.05 * pos(rng), sz = 0.05 * pos(rng);
  Eigen::Matrix3d R = Eigen::AngleAxisd(M_PI * u(rng), Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized()).toRotationMatrix();
  return R * Eigen::Vector3d(sy + sz, sx + sz, sx + sy).asDiagonal() * R.transpose();
}

/// A random DH robot (standard or modified), sometimes with motors and a payload-mass range.
inline Robot random_robot(std::mt19937& rng, int n) {
  std::uniform_real_distribution<double> u(-1, 1), pos(0.05, 1);
  Robot r;
  r.name = "random" + std::to_string(n);
  r.convention = rng() % 2 ? Convention::StandardDH : Convention::ModifiedDH;
  Vec3<double> gdir{u(rng), u(rng), u(rng)};
  double gn = std::sqrt(dot(gdir, gdir));
  r.gravity = (9.81 / gn) * gdir;
  if (rng() % 2) r.gravity = {0, 0, -9.81};
  for (int i = 0; i < n; ++i) {
    JointDesc j;
    j.name = "j" + std::to_string(i);
    j.dh = {0.3 * u(rng), 0.5 * u(rng), M_PI * u(rng), M_PI * u(rng)};
    if (rng() % 3 == 0) j.dh.alpha = (rng() % 2 ? 1 : -1) * M_PI / 2;
    j.link.mass = 5 * pos(rng);
    j.link.com = {0.2 * u(rng), 0.2 * u(rng), 0.2 * u(rng)};
    Eigen::Matrix3d In = random_inertia(rng);
    j.link.inertia = {In(0, 0), In(1, 1), In(2, 2), In(0, 1), In(1, 2), In(0, 2)};
    if (rng() % 2) {
      j.motor_inertia = 1e-4 * pos(rng);
      j.gear_ratio = 50;
    }
    r.joints.push_back(j);
  }
  if (rng() % 2) {
    r.payload.present = true;
    r.payload.mass_min = 0.0;
    r.payload.mass_max = 2.0;
    r.payload.com = {0.1 * u(rng), 0.1 * u(rng), 0.1 * u(rng)};
  }
  return r;
}

/// A unit vector near one of ±x, ±y, ±z (off by an angle drawn from 0 to 1e-2 rad on a log scale,
/// 0 and the CAD value 1.2246e-16 included), or now and then a random direction.
inline Eigen::Vector3d near_axis(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  if (rng() % 8 == 0) return Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized();
  const double offs[] = {0.0, 1.2246e-16, 1e-14, 1e-12, 1e-10, 1e-8, 7.3e-8, 1e-6, 1e-4, 1e-2};
  const double eps = offs[rng() % 10];
  Eigen::Vector3d a = Eigen::Vector3d::Zero();
  a(static_cast<int>(rng() % 3)) = rng() % 2 ? 1.0 : -1.0;
  Eigen::Vector3d perp = a.cross(Eigen::Vector3d(u(rng), u(rng), u(rng))).normalized();
  return (std::cos(eps) * a + std::sin(eps) * perp).normalized();
}

/// rpy angles near multiples of π/2 (with tiny offsets) or random.
inline Eigen::Vector3d near_right_angles(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::Vector3d r;
  for (int k = 0; k < 3; ++k) {
    if (rng() % 4 == 0) r(k) = M_PI * u(rng);
    else {
      const double offs[] = {0.0, 1e-16, 1e-12, 1e-8};
      r(k) = (static_cast<int>(rng() % 4) - 1) * M_PI / 2 + offs[rng() % 4] * (rng() % 2 ? 1 : -1);
    }
  }
  return r;
}

/// A serial URDF of n revolute/continuous joints (links "base", then "l1", ...; sometimes a fixed
/// joint and an extra massive link between two moving joints, which the reader merges). The chain's
/// tip, for kdl_parser, is `tip`.
inline std::string random_urdf(std::mt19937& rng, int n, std::string* tip = nullptr) {
  std::uniform_real_distribution<double> u(-1, 1), pos(0.05, 1);
  char buf[1024];
  std::string links, joints;
  auto v3 = [&](const Eigen::Vector3d& v) {
    std::snprintf(buf, sizeof buf, "%.17g %.17g %.17g", v(0), v(1), v(2));
    return std::string(buf);
  };
  auto inertial = [&](double mass) {
    Eigen::Matrix3d I = random_inertia(rng);
    std::string s = "    <inertial>\n      <origin xyz=\"" + v3(0.2 * Eigen::Vector3d(u(rng), u(rng), u(rng))) + "\" rpy=\"" +
                    v3(near_right_angles(rng)) + "\"/>\n";
    std::snprintf(buf, sizeof buf,
                  "      <mass value=\"%.17g\"/>\n      <inertia ixx=\"%.17g\" iyy=\"%.17g\" izz=\"%.17g\" ixy=\"%.17g\" "
                  "iyz=\"%.17g\" ixz=\"%.17g\"/>\n    </inertial>\n",
                  mass, I(0, 0), I(1, 1), I(2, 2), I(0, 1), I(1, 2), I(0, 2));
    return s + buf;
  };
  links += "  <link name=\"base\"/>\n";
  std::string parent = "base";
  int extra = 0;
  for (int i = 1; i <= n; ++i) {
    const std::string child = "l" + std::to_string(i);
    links += "  <link name=\"" + child + "\">\n" + inertial(5 * pos(rng)) + "  </link>\n";
    const bool revolute = rng() % 2;
    joints += "  <joint name=\"j" + std::to_string(i) + "\" type=\"" + (revolute ? "revolute" : "continuous") + "\">\n" +
              "    <parent link=\"" + parent + "\"/>\n    <child link=\"" + child + "\"/>\n" + "    <origin xyz=\"" +
              v3(0.3 * Eigen::Vector3d(u(rng), u(rng), u(rng))) + "\" rpy=\"" + v3(near_right_angles(rng)) + "\"/>\n" +
              "    <axis xyz=\"" + v3(near_axis(rng)) + "\"/>\n" +
              (revolute ? "    <limit lower=\"-3.14\" upper=\"3.14\" effort=\"100\" velocity=\"2\"/>\n" : "") + "  </joint>\n";
    parent = child;
    if (i < n && rng() % 3 == 0) {  // a fixed link between two moving joints, merged by the reader
      const std::string fx = "f" + std::to_string(++extra);
      links += "  <link name=\"" + fx + "\">\n" + inertial(pos(rng)) + "  </link>\n";
      joints += "  <joint name=\"fixed" + std::to_string(extra) + "\" type=\"fixed\">\n    <parent link=\"" + parent +
                "\"/>\n    <child link=\"" + fx + "\"/>\n    <origin xyz=\"" + v3(0.2 * Eigen::Vector3d(u(rng), u(rng), u(rng))) +
                "\" rpy=\"" + v3(near_right_angles(rng)) + "\"/>\n  </joint>\n";
      parent = fx;
    }
  }
  if (tip) *tip = parent;
  Eigen::Vector3d g = rng() % 2 ? Eigen::Vector3d(0, 0, -9.81) : Eigen::Vector3d(9.81 * near_axis(rng));
  return "<?xml version=\"1.0\"?>\n<robot name=\"random_urdf\">\n  <rcgain gravity=\"" + v3(g) + "\"/>\n" + links + joints +
         "</robot>\n";
}

/// The constant's quantity at q (double), from the automatic-differentiation derivatives (not the
/// trigonometric polynomials the searches use): constant_quantity_at (bounds_spot_check.hpp), with
/// −λmin for lambda_min_M so that every constant is a maximum. With `coords`, the quantity of the
/// scaled model S M S, S g (coordinates.hpp).
inline double sample(const std::string& name, const Model& model, DynamicsDerivatives<double>& der, const std::vector<double>& q,
                     BoundForm form = BoundForm::Paper, const Coordinates* coords = nullptr) {
  const double v = constant_quantity_at(name, model, der, q, form, coords ? *coords : Coordinates{});
  return name == "lambda_min_M" ? -v : v;
}

/// Largest sampled value over `samples` random q (and both payload-mass ends), then compass
/// search from the `refine` best.
inline double sampled_max(const Robot& robot, const std::string& name, int samples, std::mt19937& rng, int refine = 10,
                          BoundForm form = BoundForm::Paper, const Coordinates* coords = nullptr) {
  double best = -1e300;
  std::vector<double> masses{robot.payload.mass_min};
  if (robot.payload.is_range()) masses.push_back(robot.payload.mass_max);
  for (double mass : masses) {
    Model model = build_model<double>(robot, mass);
    DynamicsDerivatives<double> der(model);
    std::vector<std::pair<double, std::vector<double>>> top;
    auto keep = [&] {
      const std::size_t k = std::min<std::size_t>(refine, top.size());
      std::nth_element(top.begin(), top.begin() + (k - 1), top.end(), [](auto& x, auto& y) { return x.first > y.first; });
      top.resize(k);
    };
    for (int s = 0; s < samples; ++s) {
      auto q = random_vector(rng, robot.dof(), -M_PI, M_PI);
      double v = sample(name, model, der, q, form, coords);
      top.emplace_back(v, q);
      if (top.size() > 5u * refine + 40) keep();
    }
    keep();
    for (auto& [v, q] : top) {
      double step = 0.1;
      // at most 200 moves per step length: on a ridge the lattice walk q + step·Zⁿ never closes
      // on the torus, and the values can creep up along it for as long as one lets them (random
      // coordinates' weights of 1e-3..1e3 made one such walk run for minutes)
      int moves = 0;
      while (step > 1e-9) {
        bool improved = false;
        for (int i = 0; i < robot.dof(); ++i)
          for (double dir : {step, -step}) {
            auto qq = q;
            qq[i] += dir;
            double w = sample(name, model, der, qq, form, coords);
            if (w > v) {
              v = w;
              q = qq;
              improved = true;
            }
          }
        if (!improved || ++moves >= 200) {
          step *= 0.5;
          moves = 0;
        }
      }
      best = std::max(best, v);
    }
  }
  return best;
}

}  // namespace rcgain::test
