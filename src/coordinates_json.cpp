// Coordinates in JSON (coordinates_json.hpp).
#include "rcgain/coordinates_json.hpp"

namespace rcgain {

nlohmann::json coordinates_json(const Coordinates& c) {
  nlohmann::json j = {{"kind", c.kind_name()}};
  if (c.kind == CoordinatesKind::Inertia) j["beta"] = c.beta;
  if (c.scale.empty()) j["scale"] = nullptr;
  else j["scale"] = c.scale;
  j["statement"] = "x = S^-1 q with S = " + (c.scale.empty() ? std::string("I") : "diag(scale)") +
                   ": the constants, reference norms and gains lambda_min(Kp), lambda_min(Kd) of the certificate are "
                   "those of the model M_x = S M S, g_x = S g (joint-space gains Kp = S^-1 Kp_x S^-1)";
  return j;
}

namespace {
CoordinatesKind kind_field(const Field& f) {
  const std::string k = f.string();
  if (k == "joint") return CoordinatesKind::Joint;
  if (k == "inertia") return CoordinatesKind::Inertia;
  if (k == "explicit") return CoordinatesKind::Explicit;
  f.fail("must be \"joint\", \"inertia\" or \"explicit\"");
}

std::vector<double> scale_field(const Field& f, int n) {
  const std::vector<double> s = f.numbers();
  if (static_cast<int>(s.size()) != n)
    f.fail("must hold one scale per joint (" + std::to_string(n) + "), got " + std::to_string(s.size()));
  for (std::size_t i = 0; i < s.size(); ++i)
    if (!(s[i] > 0)) f.at(i).fail("must be a positive number (S is positive definite)");
  return s;
}
}  // namespace

Coordinates resolved_coordinates_field(const Field& f, int n) {
  if (!f.is_object()) f.fail("must be an object {\"kind\", \"scale\"}");
  Coordinates c;
  c.kind = kind_field(f.at("kind"));
  if (auto b = f.find("beta")) c.beta = b->nonnegative();
  const Field s = f.at("scale");
  if (!s.json().is_null()) c.scale = scale_field(s, n);
  if (c.kind != CoordinatesKind::Joint && c.scale.empty()) s.fail("must list S's diagonal for coordinates other than joint");
  if (c.kind == CoordinatesKind::Joint && !c.identity()) s.fail("must be null (or all ones) for joint coordinates");
  return c;
}

Coordinates case_coordinates_field(const Field& f, const Model& model, const Reference& reference) {
  if (f.is_string()) {
    if (f.string() != "joint") f.fail("must be \"joint\" or an object {\"scale\": \"inertia\" | [s_1, ..., s_n]}");
    return joint_coordinates();
  }
  if (!f.is_object()) f.fail("must be \"joint\" or an object {\"scale\": \"inertia\" | [s_1, ..., s_n]}");
  f.allow_only({"scale", "beta", "description"});
  const Field s = f.at("scale");
  if (s.is_string()) {
    if (s.string() != "inertia") s.fail("must be \"inertia\" or an array of positive numbers, one per joint");
    double beta = 1;
    if (auto b = f.find("beta")) {
      beta = b->number();
      if (!(beta >= 0 && beta <= 1)) b->fail("must be in [0, 1]");
    }
    try {
      return inertia_coordinates(model, reference, beta);
    } catch (const std::invalid_argument& e) {
      s.fail(e.what());
    }
  }
  if (auto b = f.find("beta")) b->fail("applies only to \"scale\": \"inertia\"");
  return explicit_coordinates(scale_field(s, model.n));
}

}  // namespace rcgain
