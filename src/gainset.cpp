#include "rcgain/gains_json.hpp"
#include "rcgain/gainset.hpp"

#include <filesystem>

#include "rcgain/bounds_json.hpp"
#include "rcgain/bounds_spot_check.hpp"
#include "rcgain/coordinates_json.hpp"
#include "rcgain/error.hpp"
#include "rcgain/io.hpp"
#include "rcgain/json_field.hpp"

namespace rcgain {

CaseAndGains load_case_or_gainset(const std::string& path, bool accept_changed_inputs,
                                  const RobotReadOptions& robot_options) {
  std::string text = read_file(path);
  nlohmann::json doc = parse_json(text, path);
  Field root(doc, path);
  if (root.is_object() && root.has("certificate") && root.has("case")) {
    CaseAndGains out;
    const std::string case_file = resolve_path(path, root.at("case").string());
    read_referenced(root.at("case"), case_file);  // a missing case is named at /case
    out.c = load_case(case_file, robot_options);
    out.gains = parse_gains(root.at("gains"), out.c.robot.dof());
    // a gain set written before coordinates existed is in joint coordinates (S = I)
    if (!same_scale(out.gains.coordinates, out.c.coordinates))
      throw InputError(path, "/gains/coordinates",
                       "the gains are for the coordinates " + out.gains.coordinates.describe() + ", the case " + case_file +
                           " is in " + out.c.coordinates.describe() + ": re-run rcgain tune on the case");
    out.from_gainset = true;
    out.gainset_file = path;
    const nlohmann::json* rec = nullptr;
    const nlohmann::json& cert = doc["certificate"];
    if (cert.is_object() && cert.contains("inputs") && cert["inputs"].is_object() && cert["inputs"].contains("sha256") &&
        cert["inputs"]["sha256"].is_object())
      rec = &cert["inputs"]["sha256"];
    if (!rec) throw InputError(path, "/certificate/inputs/sha256", "a gain set must record the SHA-256 of its input files");
    if (doc.contains("status") && doc["status"].is_string()) out.recorded_status = doc["status"].get<std::string>();
    else out.recorded_status = "certified";  // written before gain sets recorded a status: only results were
    if (cert.contains("bounds") && cert["bounds"].is_object() && cert["bounds"].contains("file") &&
        cert["bounds"]["file"].is_string())
      out.recorded_bounds_file = cert["bounds"]["file"].get<std::string>();
    if (cert.contains("gamma") && cert["gamma"].is_number() && cert.value("certified", false)) {
      out.gamma = cert["gamma"].get<double>();
      out.gamma_constants = cert.value("constants_source", std::string("certified"));
    }
    for (const auto& [role, actual] : out.c.sha256) {
      InputCheck chk;
      chk.role = role;
      chk.file = role == "case" ? out.c.file : role == "robot" ? out.c.robot_file : out.c.reference_file;
      chk.actual = actual;
      if (rec->contains(role) && (*rec)[role].is_string()) chk.recorded = (*rec)[role].get<std::string>();
      if (chk.changed() && !accept_changed_inputs)
        throw InputError(chk.file, "",
                         "changed since the gain set " + path + " was written (sha256 recorded " +
                             (chk.recorded.empty() ? std::string("none") : chk.recorded) + ", now " + actual +
                             "); re-run rcgain tune, or pass --accept-changed-inputs to verify against the new file");
      out.inputs.push_back(chk);
    }
    return out;
  }
  CaseAndGains out;
  out.c = load_case(path, robot_options);
  out.gains = out.c.gains;
  return out;
}

CertifyOptions recertify_options(const CaseAndGains& cg) {
  // the constants the record names: a gain set tuned on the case's reported constants is
  // certified again on them (every verdict says which constants it rests on)
  const ConstantsSource source = cg.gamma_constants == "reported" ? ConstantsSource::Reported : ConstantsSource::Certified;
  if (source == ConstantsSource::Reported) {
    CertifyOptions o = case_certify_options(cg.c);
    o.source = source;
    return o;
  }
  if (!cg.recorded_bounds_file.empty() && std::filesystem::is_regular_file(cg.recorded_bounds_file)) {
    CertifyOptions o;
    o.bounds.form = cg.c.bounds_form;
    o.bounds_file = cg.recorded_bounds_file;
    std::error_code ec;
    if (cg.c.bounds && std::filesystem::equivalent(cg.recorded_bounds_file, cg.c.bounds_file, ec)) {
      o.given_bounds = *cg.c.bounds;  // the case's own file, read and checked with the case
      return o;
    }
    o.given_bounds = load_bounds_file(o.bounds_file, cg.c.sha256.at("robot"));
    check_bounds_fit(*o.given_bounds, cg.c.bounds_form, cg.c.coordinates, o.bounds_file);
    spot_check_bounds(*o.given_bounds, cg.c.robot, o.bounds_file);
    return o;
  }
  return case_certify_options(cg.c);
}

Certificate recertify(const CaseAndGains& cg) {
  Case c = cg.c;
  c.gains = cg.gains;
  return certify(c, recertify_options(cg));
}

void refuse_recorded_failure(const CaseAndGains& cg, const std::string& how_to_allow) {
  if (cg.records_failure())
    throw UncertifiedGains(cg.gainset_file + ": /status: the gain set records \"status\": \"" + cg.recorded_status +
                           "\" (tune's closest attempt): its gains are not certified; " + how_to_allow + " runs them anyway");
}

void require_certified(const CaseAndGains& cg, bool allow_uncertified) {
  if (allow_uncertified) return;
  refuse_recorded_failure(cg, "allow_uncertified");
  const Certificate cert = recertify(cg);
  if (!cert.certified)
    throw UncertifiedGains("the gains " + std::string(cg.from_gainset ? "of the gain set for " : "of ") + cg.c.file +
                           " are not certified: (" + cert.failing + ") fails; allow_uncertified runs them anyway");
}

nlohmann::json gains_json(const Gains& g) {
  nlohmann::json j = {{"alpha", g.alpha}, {"Kp", g.Kp}, {"Kd", g.Kd}, {"kD1", g.kD1}, {"KI", g.KI}, {"N", g.N}};
  j["Q"] = g.Q;
  j["coordinates"] = coordinates_json(g.coordinates);
  if (!g.coordinates.identity())
    j["scaled"] = {{"lambda_min_Kp_x", g.lambda_min_Kp_x()}, {"lambda_min_Kd_x", g.lambda_min_Kd_x()},
                   {"description", "lambda_min(S Kp S) and lambda_min(S Kd S), the gains (38)-(40) see"}};
  return j;
}

}  // namespace rcgain
