#include "rcgain/bounds_json.hpp"

#include "rcgain/io.hpp"

namespace rcgain {

nlohmann::json bound_constant_json(const BoundConstant& c) {
  nlohmann::json j;
  j[c.is_lower ? "lower" : "upper"] = c.bound;
  j["attained"] = c.attained;
  j["at_q"] = c.at_q;
  j["gap"] = c.gap;
  j["complete"] = c.complete;
  j["absolute_floor"] = c.absolute_floor;  // complete: |bound - attained| <= tolerance*|attained| + this
  if (!c.method.empty()) j["method"] = c.method;
  j["boxes"] = c.boxes;
  j["seconds"] = c.seconds;
  j["free_joints"] = c.free_joints;
  if (c.at_mass != 0) j["at_payload_mass"] = c.at_mass;
  return j;
}

std::string model_statement(const Robot& robot) {
  std::string s =
      "the rigid-body model of the robot file's numbers as read into double precision (masses, centres of mass, "
      "inertias, motor inertias and gear ratios exact as doubles; the payload mass over its whole range); ";
  if (robot.convention == Convention::Frames)
    s += "URDF joint frames as rcgain computed them in double precision (rotations from rpy through urdfdom's "
         "quaternion, axes normalised, fixed joints merged), then carried as exact: orthogonal to within a few ulps, "
         "so the bounds are those of a rigid body within about 1e-15 relative of the file's";
  else
    s += "the DH angles and their sines and cosines enclosed in interval arithmetic (exact)";
  return s + "; every rounding of the dynamics and the search is enclosed (outward-rounded intervals)";
}

nlohmann::json bounds_json(const Robot& robot, const std::string& robot_text, const BoundsReport& r) {
  nlohmann::json j;
  j["model"] = model_statement(robot);
  j["schema_version"] = 1;
  j["tool"] = {{"name", "rcgain"}, {"version", RCGAIN_VERSION}};
  j["robot"] = {{"name", robot.name}, {"file", robot.source}, {"sha256", sha256_hex(robot_text)}};
  j["method"] = r.method == BoundMethod::Trigonometric
                    ? "branch and bound over [-pi+, pi+]^n (pi+ the double above pi); kg, kM, kc1, kc2 on the exact trigonometric-polynomial form of "
                      "M(q) and g(q) (interval coefficients) with second-order Taylor boxes; eigenvalues by Taylor forms "
                      "of the entries, Ostrowski and scaled Gershgorin"
                    : "interval branch and bound over [-pi+, pi+]^n, mean-value forms in interval-gradient arithmetic";
  nlohmann::json cs = nlohmann::json::object();
  for (const auto& c : r.constants) cs[c.name] = bound_constant_json(c);
  j["constants"] = cs;
  j["tolerance"] = r.tolerance;
  j["complete"] = r.complete();
  j["seconds"] = r.seconds;
  return j;
}

}  // namespace rcgain
