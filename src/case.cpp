#include "rcgain/reference_json.hpp"
#include "rcgain/gains_json.hpp"
#include "rcgain/case.hpp"
#include "rcgain/json_field.hpp"

#include <filesystem>

#include "rcgain/bounds_json.hpp"
#include "rcgain/bounds_spot_check.hpp"
#include "rcgain/coordinates_json.hpp"
#include "rcgain/error.hpp"
#include "rcgain/io.hpp"
#include "rcgain/model.hpp"

namespace rcgain {

std::string resolve_path(const std::string& file, const std::string& rel) {
  std::filesystem::path p(rel);
  if (p.is_absolute()) return rel;
  return (std::filesystem::path(file).parent_path() / p).lexically_normal().string();
}

std::string read_referenced(const Field& field, const std::string& path) {
  try {
    return read_file(path);
  } catch (const InputError& e) {
    field.fail(e.reason() + ": " + path);
  }
}

Case load_case(const std::string& path, const RobotReadOptions& robot_options) {
  std::string text = read_file(path);
  nlohmann::json doc = parse_json(text, path);
  const std::string dir = std::filesystem::path(path).parent_path().string();
  Case c = case_from_json(doc, path, dir.empty() ? "." : dir, robot_options);
  c.sha256["case"] = sha256_hex(text);
  return c;
}

Case case_from_json(const nlohmann::json& doc, const std::string& origin, const std::string& base_dir,
                    const RobotReadOptions& robot_options) {
  Case c;
  c.file = origin;
  c.sha256["case"] = sha256_hex(dump_json(doc));
  const std::string path = (std::filesystem::path(base_dir.empty() ? "." : base_dir) / "case.json").string();
  Field root(doc, origin);
  root.allow_only({"schema_version", "description", "robot", "reference", "gains", "reported_constants", "simulation",
                   "ct_gains", "tuning", "control", "bounds", "bounds_form", "coordinates"});
  if (root.has("schema_version") && root.at("schema_version").integer() != 1)
    root.at("schema_version").fail("unsupported schema_version (this rcgain reads 1)");

  c.robot_file = resolve_path(path, root.at("robot").string());  // relative to base_dir
  std::string robot_text = read_referenced(root.at("robot"), c.robot_file);
  c.sha256["robot"] = sha256_hex(robot_text);
  c.robot = parse_robot(robot_text, c.robot_file);  // the bytes hashed are the bytes parsed
  apply_strictness(c.robot, robot_options);
  const int n = c.robot.dof();

  Field ref = root.at("reference");
  if (ref.is_string()) {
    std::string rf = resolve_path(path, ref.string());
    c.reference_file = rf;
    std::string rt = read_referenced(ref, rf);
    c.sha256["reference"] = sha256_hex(rt);
    nlohmann::json rj = parse_json(rt, rf);
    c.reference = parse_reference(Field(rj, rf), n);
  } else {
    c.reference = parse_reference(ref, n);
  }
  if (auto co = root.find("coordinates")) c.coordinates = case_coordinates_field(*co, build_model(c.robot), c.reference);
  c.gains = parse_gains(root.at("gains"), n);
  // the case's gains are joint-space gains in the case's coordinates, or ("frame": "x") the
  // gains in x, mapped to joint space
  const Field gf = root.at("gains");
  if (gf.has("coordinates")) {
    if (!same_scale(c.gains.coordinates, c.coordinates))
      gf.at("coordinates").fail("differs from the case's \"coordinates\" (" + c.coordinates.describe() + ")");
  }
  c.given_gains = c.gains;
  c.gains_in_x = gf.has("frame") && gf.at("frame").string() == "x";
  if (c.gains_in_x) c.gains = joint_space_gains(c.gains, c.coordinates);
  c.gains.coordinates = c.coordinates;
  if (auto rc = root.find("reported_constants")) {
    rc->allow_only({"kg", "kM", "kc1", "kc2", "lambda_max_M", "c1", "c2", "source"});
    auto get = [&](const char* k) -> std::optional<double> {
      if (!rc->has(k)) return std::nullopt;
      return rc->at(k).positive();
    };
    c.reported = {get("kg"), get("kM"), get("kc1"), get("kc2"), get("lambda_max_M"), get("c1"), get("c2")};
  }
  if (auto ct = root.find("ct_gains")) c.ct_gains = parse_ct_gains(*ct, n);
  if (auto tu = root.find("tuning")) {
    tu->allow_only({"bounds", "description"});
    if (auto b = tu->find("bounds")) {
      b->allow_only({"alpha", "Kp", "Kd", "kD1"});
      auto range = [&](const char* key, std::optional<std::array<double, 2>>& out) {
        if (!b->has(key)) return;
        Field f = b->at(key);
        auto v = f.numbers<2>();
        if (!(v[0] >= 0 && v[0] < v[1])) f.fail("must be [lo, hi] with 0 <= lo < hi");
        out = v;
      };
      range("alpha", c.tuning_bounds.alpha);
      range("Kp", c.tuning_bounds.Kp);
      range("Kd", c.tuning_bounds.Kd);
      range("kD1", c.tuning_bounds.kD1);
    }
  }
  if (auto ctl = root.find("control")) {
    ctl->allow_only({"rate", "description"});
    Field rate = ctl->at("rate");
    c.control_rate = rate.positive();
    if (c.control_rate > 1e6) rate.fail("must be at most 1e6 Hz");
  }
  if (auto sim = root.find("simulation")) {
    if (!sim->is_object()) sim->fail("must be an object");
    c.simulation = sim->json();
  }
  if (auto f = root.find("bounds_form")) c.bounds_form = bound_form_field(*f);
  if (auto b = root.find("bounds")) {
    c.bounds_file = resolve_path(path, b->string());
    // a missing file is an error at /bounds; its content's errors name the bounds file
    c.bounds = bounds_from_text(read_referenced(*b, c.bounds_file), c.bounds_file, c.sha256.at("robot"));
    if (c.bounds->form != c.bounds_form)
      b->fail(std::string("the bounds file holds the ") + to_string(c.bounds->form) + " form of the constants, the case asks for the " +
              to_string(c.bounds_form) + " form (\"bounds_form\"): compute them with rcgain bounds --form " +
              to_string(c.bounds_form));
    if (!same_scale(c.bounds->coordinates, c.coordinates))
      b->fail("the bounds file is for the coordinates " + c.bounds->coordinates.describe() + ", the case's are " +
              c.coordinates.describe() + ": compute them with rcgain bounds --case CASE");
    spot_check_bounds(*c.bounds, c.robot, c.bounds_file);
  }
  return c;
}

Case with_coordinates(const Case& c, const Coordinates& coordinates) {
  Case out = c;
  out.coordinates = coordinates;
  out.gains = c.gains_in_x ? joint_space_gains(c.given_gains, coordinates) : c.given_gains;
  out.gains.coordinates = coordinates;
  out.bounds.reset();
  out.bounds_file.clear();
  return out;
}

}  // namespace rcgain
