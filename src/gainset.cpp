#include "rcgain/gainset.hpp"

#include "rcgain/error.hpp"
#include "rcgain/io.hpp"
#include "rcgain/json_field.hpp"

namespace rcgain {

CaseAndGains load_case_or_gainset(const std::string& path) {
  std::string text = read_file(path);
  nlohmann::json doc = parse_json(text, path);
  Field root(doc, path);
  if (root.is_object() && root.has("certificate") && root.has("case")) {
    Case c = load_case(resolve_path(path, root.at("case").string()));
    Gains g = parse_gains(root.at("gains"), c.robot.dof());
    return {c, g};
  }
  Case c = load_case(path);
  return {c, c.gains};
}

nlohmann::json gains_json(const Gains& g) {
  nlohmann::json j = {{"alpha", g.alpha}, {"Kp", g.Kp}, {"Kd", g.Kd}, {"kD1", g.kD1}, {"KI", g.KI}, {"N", g.N}};
  j["Q"] = g.Q;
  return j;
}

}  // namespace rcgain
