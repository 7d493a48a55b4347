#include "rcgain/bounds_json.hpp"

#include "rcgain/coordinates_json.hpp"
#include "rcgain/io.hpp"
#include "rcgain/json_field.hpp"

namespace rcgain {

nlohmann::json bound_constant_json(const BoundConstant& c) {
  nlohmann::json j;
  j[c.is_lower ? "lower" : "upper"] = c.bound;
  j["attained"] = c.attained;
  j["at_q"] = c.at_q;
  j["gap"] = c.gap;
  j["form"] = to_string(c.form);
  j["definition"] = constant_definition(c.name, c.form);
  j["complete"] = c.complete;
  j["target"] = c.target;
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
                      "M(q) and g(q) (interval coefficients) with third-order Taylor boxes; eigenvalues by Taylor forms "
                      "of the entries, Ostrowski and scaled Gershgorin"
                    : "interval branch and bound over [-pi+, pi+]^n, mean-value forms in interval-gradient arithmetic";
  nlohmann::json cs = nlohmann::json::object();
  for (const auto& c : r.constants) cs[c.name] = bound_constant_json(c);
  j["constants"] = cs;
  j["form"] = to_string(r.form);
  j["coordinates"] = coordinates_json(r.coordinates);
  j["tolerance"] = r.tolerance;
  if (r.lambda_min_tolerance) j["lambda_min_tolerance"] = *r.lambda_min_tolerance;
  else j["lambda_min_tolerance"] = nullptr;  // not searched to a tolerance: only M(q) > 0 asked for
  j["complete"] = r.complete();
  j["incomplete"] = r.incomplete();
  nlohmann::json pd = {{"proved", r.mass_matrix_positive()}};
  if (r.positivity.proved)
    pd["by"] = "pivot bound: every pivot of the innovations factorization of M(q) is at least the joint's own link "
               "moment of inertia about its axis plus its reflected motor inertia";
  else if (r.mass_matrix_positive())
    pd["by"] = "the certified lower bound of lambda_min(M) is positive";
  else
    pd["by"] = "not proven";
  pd["min_pivot"] = r.positivity.min_pivot;
  pd["min_pivot_joint"] = r.positivity.joint;
  j["mass_matrix_positive"] = pd;
  j["seconds"] = r.seconds;
  return j;
}

BoundForm bound_form_field(const Field& f) {
  const std::string name = f.string();
  if (name != "norm" && name != "paper") f.fail("must be \"norm\" or \"paper\"");
  return bound_form_from_string(name);
}

BoundsReport load_bounds_file(const std::string& path, const std::string& robot_sha256) {
  return bounds_from_text(read_file(path), path, robot_sha256);
}

BoundsReport bounds_from_text(const std::string& text, const std::string& path, const std::string& robot_sha256) {
  const nlohmann::json doc = parse_json(text, path);
  const Field root(doc, path);
  if (!root.is_object()) root.fail("must be a JSON object (the output of rcgain bounds --json)");
  if (root.at("schema_version").integer() != 1) root.at("schema_version").fail("must be 1");
  const std::string sha = root.at("robot").at("sha256").string();
  if (sha != robot_sha256)
    root.at("robot").at("sha256").fail("the bounds are of another robot file (sha256 " + sha + ") than the case's robot (sha256 " +
                                       robot_sha256 + "): compute them again with rcgain bounds --robot ROBOT --json FILE");
  BoundsReport r;
  // a file written before the norm form existed holds the paper's form
  r.form = BoundForm::Paper;
  if (auto f = root.find("form")) r.form = bound_form_field(*f);
  r.tolerance = root.at("tolerance").positive();
  if (auto t = root.find("lambda_min_tolerance"); t && !t->json().is_null()) r.lambda_min_tolerance = t->positive();
  r.seconds = root.at("seconds").nonnegative();
  const Field cs = root.at("constants");
  for (const char* name : {"kg", "kM", "kc1", "kc2", "lambda_max_M", "lambda_min_M"}) {
    const Field f = cs.at(name);
    BoundConstant c;
    c.name = name;
    c.form = r.form;
    if (auto cf = f.find("form"); cf && cf->string() != to_string(r.form))
      cf->fail(std::string("differs from the file's form \"") + to_string(r.form) + "\": one file holds one form");
    c.is_lower = std::string(name) == "lambda_min_M";
    c.bound = c.is_lower ? f.at("lower").number() : f.at("upper").nonnegative();
    c.attained = f.at("attained").number();
    c.gap = f.at("gap").nonnegative();
    if (!f.at("complete").json().is_boolean()) f.at("complete").fail("must be true or false");
    c.complete = f.at("complete").json().get<bool>();
    if (auto t = f.find("target")) c.target = t->string();
    if (auto m = f.find("method")) c.method = m->string();
    c.absolute_floor = f.at("absolute_floor").nonnegative();
    c.at_q = f.at("at_q").numbers();
    if (auto m = f.find("at_payload_mass")) c.at_mass = m->number();
    if (!c.is_lower && c.bound < c.attained) f.at("upper").fail("is below the attained value: not a bound");
    if (c.is_lower && c.bound > c.attained) f.at("lower").fail("is above the attained value: not a bound");
    r.constants.push_back(c);
  }
  // a file written before coordinates existed holds the joint coordinates' constants
  if (auto cf = root.find("coordinates"))
    r.coordinates = resolved_coordinates_field(*cf, static_cast<int>(r.constants.front().at_q.size()));
  const Field pd = root.at("mass_matrix_positive");
  if (!pd.at("proved").json().is_boolean()) pd.at("proved").fail("must be true or false");
  r.positivity.proved = pd.at("proved").json().get<bool>() && pd.at("min_pivot").number() > 0;
  r.positivity.min_pivot = pd.at("min_pivot").number();
  r.positivity.joint = pd.at("min_pivot_joint").integer();
  if (!r.mass_matrix_positive())
    pd.at("proved").fail("M(q) > 0 is not proven in this file: no certificate can rest on it (run rcgain bounds with a larger --max-seconds)");
  return r;
}

}  // namespace rcgain
