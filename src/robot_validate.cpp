#include <cmath>
#include <sstream>

#include <Eigen/Eigenvalues>

#include "rcgain/error.hpp"
#include "rcgain/io.hpp"
#include "rcgain/robot.hpp"

namespace rcgain {

void validate_inertial(const LinkInertial& l, const std::string& joint, const std::string& file,
                       const std::string& pointer, std::vector<InputWarning>& warnings) {
  const Inertia& I = l.inertia;
  const double vals[] = {l.mass, l.com.x, l.com.y, l.com.z, I.xx, I.yy, I.zz, I.xy, I.yz, I.xz};
  for (double v : vals)
    if (!std::isfinite(v)) throw InputError(file, pointer, "mass, com and inertia must be finite numbers");
  if (l.mass < 0) throw InputError(file, pointer + "/mass", "mass must be >= 0");
  // beyond these no arm exists, and the dynamics of such numbers overflow into inf
  if (l.mass > kMaxMass) throw InputError(file, pointer + "/mass", "mass above 1e6 kg is not a robot link");
  if (std::fabs(l.com.x) > kMaxLength || std::fabs(l.com.y) > kMaxLength || std::fabs(l.com.z) > kMaxLength)
    throw InputError(file, pointer + "/com", "a centre of mass beyond 1e3 m is not a robot link");
  for (double v : {I.xx, I.yy, I.zz, I.xy, I.yz, I.xz})
    if (std::fabs(v) > kMaxInertia) throw InputError(file, pointer + "/inertia", "inertia entries above 1e6 kg m^2 are not a robot link");
  Eigen::Matrix3d J;
  J << I.xx, I.xy, I.xz, I.xy, I.yy, I.yz, I.xz, I.yz, I.zz;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(J, Eigen::EigenvaluesOnly);
  Eigen::Vector3d p = es.eigenvalues();  // ascending principal moments
  // Equality cases (thin rods: one principal moment 0 and the other two equal) are physical;
  // allow for rounding in the eigen-decomposition, relative to the largest moment.
  double tol = 1e-9 * std::max(std::fabs(p[2]), 1e-300);
  std::ostringstream s;
  s.precision(9);
  if (p[0] < -tol) {
    s << "inertia is not positive semidefinite (principal moments " << p[0] << ", " << p[1] << ", " << p[2] << ")";
    throw InputError(file, pointer + "/inertia", s.str());
  }
  if (p[0] + p[1] < p[2] - tol) {
    s << "joint '" << joint << "': principal moments " << p[0] << ", " << p[1] << ", " << p[2]
      << " kg m^2 violate the triangle inequality I1 + I2 >= I3 by " << p[2] - p[0] - p[1]
      << " kg m^2 (no rigid mass distribution has them; M(q) stays positive semidefinite); accepted, "
         "--strict refuses it";
    warnings.push_back({file, pointer + "/inertia", s.str()});
  }
}

void apply_strictness(const Robot& robot, const RobotReadOptions& options) {
  if (options.strict && !robot.warnings.empty()) robot.warnings.front().raise();
}

Robot load_robot(const std::string& path, const RobotReadOptions& options) {
  Robot r = parse_robot(read_file(path), path);
  apply_strictness(r, options);
  return r;
}

Robot parse_robot(const std::string& text, const std::string& path) {
  std::size_t k = text.find_first_not_of(" \t\r\n\xef\xbb\xbf");
  if (k == std::string::npos) throw InputError(path, "", "file is empty");
  if (text[k] == '{') return parse_robot_json(text, path);
  if (text[k] == '<') return parse_robot_urdf(text, path);
  throw InputError(path, "", "neither JSON (starts with '{') nor URDF (starts with '<')");
}

}  // namespace rcgain
