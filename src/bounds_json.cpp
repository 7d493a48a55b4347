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

nlohmann::json bounds_json(const Robot& robot, const std::string& robot_text, const BoundsReport& r) {
  nlohmann::json j;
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
