#include "rcgain/certificate.hpp"

#include "rcgain/bounds_json.hpp"
#include "rcgain/coordinates_json.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

#include "rcgain/error.hpp"
#include "rcgain/interval.hpp"

namespace rcgain {

namespace {
using I = Interval;

UsedConstant from_bound(const BoundConstant& b) {
  UsedConstant u;
  u.name = b.name;
  u.value = b.bound;
  u.source = "certified";
  u.bound = b;
  return u;
}
}  // namespace

double Certificate::value(const std::string& name) const {
  for (const auto& c : constants)
    if (c.name == name) return c.value;
  throw std::out_of_range("no constant " + name);
}

const Condition& Certificate::condition(const std::string& id) const {
  for (const auto& c : conditions)
    if (c.id == id) return c;
  throw std::out_of_range("no condition " + id);
}

std::vector<std::string> Certificate::incomplete_bounds() const {
  std::vector<std::string> r;
  for (const auto& u : constants)
    if (u.bound && !u.bound->complete) r.push_back(u.name);
  return r;
}

bool Certificate::bounds_complete() const { return incomplete_bounds().empty(); }

std::optional<BoundForm> Certificate::form() const {
  for (const auto& u : constants)
    if (u.name == "kg" && u.bound) return u.bound->form;
  return std::nullopt;
}

DesignScalars Certificate::design() const { return {value("c1"), value("c2"), value("kc1"), value("lambda_max_M")}; }

GainScalars gain_scalars(const Gains& g) { return {g.alpha, g.lambda_min_Kp_x(), g.lambda_min_Kd_x(), g.kD1}; }

void check_bounds_fit(const BoundsReport& b, BoundForm form, const Coordinates& coordinates, const std::string& file) {
  if (b.form != form)
    throw InputError(file, "/form",
                     std::string("holds the ") + to_string(b.form) + " form of the constants, not the " + to_string(form) +
                         " form asked for (--form, or the case's \"bounds_form\")");
  if (!same_scale(b.coordinates, coordinates))
    throw InputError(file, "/coordinates",
                     "holds the constants of the coordinates " + b.coordinates.describe() + ", the case is certified in " +
                         coordinates.describe() + ": compute them with rcgain bounds --case CASE");
}

std::vector<UsedConstant> design_constants(const Case& c, const CertifyOptions& options, SupNorm* qd_dot_out,
                                           SupNorm* qd_ddot_out) {
  // the reference in the certificate's coordinates, x_d = S⁻¹q_d. Its coefficients a/s_i are
  // rounded (relative error ≤ u = 2⁻⁵³ each), so x_d's derivative differs from the rounded one's
  // by at most u(1 + u) Σ_k (kω)^p (‖a_k‖ + ‖b_k‖), u(1 + u) times the estimate (21): the sup norms
  // are raised by 2u times it, rounded up (no change with S = I, where a/1 is exact).
  const Reference xd = scaled_reference(c.reference, c.coordinates);
  SupNorm qd = reference_sup_norm(xd, 1), qdd = reference_sup_norm(xd, 2);
  if (!c.coordinates.identity())
    for (SupNorm* s : {&qd, &qdd}) s->upper = (I(s->upper) + I(std::ldexp(1.0, -52)) * I(s->estimate21)).upper();
  if (qd_dot_out) *qd_dot_out = qd;
  if (qd_ddot_out) *qd_ddot_out = qdd;
  std::vector<UsedConstant> out;
  if (options.source == ConstantsSource::Certified) {
    const BoundForm form = options.form.value_or(c.bounds_form);
    if (options.given_bounds)
      check_bounds_fit(*options.given_bounds, form, c.coordinates, options.bounds_file.empty() ? c.file : options.bounds_file);
    BoundsOptions bo = options.bounds;
    bo.form = form;
    bo.coordinates = c.coordinates;
    const BoundsReport b = options.given_bounds ? *options.given_bounds : compute_bounds(c.robot, bo);
    if (!b.mass_matrix_positive())
      throw InputError(c.robot.source, "/joints",
                       "M(q) > 0 was not proven within the time limit (its pivot bound fails for this robot): no "
                       "certificate can rest on these bounds; raise --max-seconds");
    for (const char* name : {"kg", "kM", "kc1", "kc2", "lambda_max_M"}) out.push_back(from_bound(b.get(name)));
  } else {
    const ReportedConstants& r = c.reported;
    auto need = [&](const std::optional<double>& v, const char* name) {
      if (!v) throw InputError(c.file, std::string("/reported_constants/") + name,
                               "--constants reported needs this constant in the case");
      return UsedConstant{name, *v, "reported", std::nullopt};
    };
    out = {need(r.kg, "kg"), need(r.kM, "kM"), need(r.kc1, "kc1"), need(r.kc2, "kc2"), need(r.lambda_max_M, "lambda_max_M")};
  }
  auto get = [&](const char* name) {
    for (const auto& u : out)
      if (u.name == name) return u.value;
    return 0.0;
  };
  // (18): c1 = kg + kM ‖q̈_d‖_M + kc2 ‖q̇_d‖_M², c2 = kc1 ‖q̇_d‖_M, rounded up.
  I v(qd.upper), a(qdd.upper);
  double c1 = (I(get("kg")) + I(get("kM")) * a + I(get("kc2")) * v * v).upper();
  double c2 = (I(get("kc1")) * v).upper();
  const bool rep = options.source == ConstantsSource::Reported;
  out.push_back(rep && c.reported.c1 ? UsedConstant{"c1", *c.reported.c1, "reported", std::nullopt}
                                     : UsedConstant{"c1", c1, "derived", std::nullopt});
  out.push_back(rep && c.reported.c2 ? UsedConstant{"c2", *c.reported.c2, "reported", std::nullopt}
                                     : UsedConstant{"c2", c2, "derived", std::nullopt});
  return out;
}

Certificate certify_gains(std::vector<UsedConstant> constants, const GainScalars& g, ConstantsSource source) {
  Certificate cert;
  cert.source = source;
  cert.constants = std::move(constants);
  cert.gains = g;
  const I c1(cert.value("c1")), c2(cert.value("c2")), kc1(cert.value("kc1")), lM(cert.value("lambda_max_M"));
  const I alpha(g.alpha), kp(g.kp), kd(g.kd), kD1(g.kD1);

  Condition c38{"38", "kD1 > alpha*kc1", g.kD1, (alpha * kc1).upper(), false};
  c38.holds = c38.lhs > c38.rhs;
  Condition c39{"39", "lambda_min(Kp) > c1", g.kp, c1.upper(), false};
  // every number the certificate rests on must be finite (a NaN or inf would fail or pass a
  // comparison by accident); constants must be non-negative, λM{M} positive, gains positive
  for (const auto& u : cert.constants)
    if (!std::isfinite(u.value) || u.value < 0 || (u.name == "lambda_max_M" && !(u.value > 0)))
      throw InputError("", "/constants/" + u.name,
                       "the certificate needs a finite, non-negative value (got " + std::to_string(u.value) + ")");
  for (const auto& [name, v] : {std::pair<const char*, double>{"alpha", g.alpha}, {"lambda_min_Kp", g.kp},
                                {"lambda_min_Kd", g.kd}, {"kD1", g.kD1}})
    if (!std::isfinite(v)) throw InputError("", std::string("/gains/") + name, "the certificate needs a finite gain");
  c39.holds = c39.lhs > c39.rhs;
  Condition c40{"40", "lambda_min(Kd) > (c1 + 2*alpha*c2)^2 / (4*alpha*(lambda_min(Kp) - c1)) + alpha*lambda_max(M) + c2",
                g.kd, std::numeric_limits<double>::infinity(), false};
  if (c39.holds) {
    I a3 = c1 + I(2.0) * alpha * c2;
    c40.rhs = (a3 * a3 / (I(4.0) * alpha * (kp - c1)) + alpha * lM + c2).upper();
    c40.holds = c40.lhs > c40.rhs;
  }
  // Not an independent condition: the quadratic form of the storage derivative in (52),
  // [a1, −a3/2; −a3/2, a2], is positive definite (a1 > 0, a2 > 0, a1 a2 > a3²/4) exactly when (39)
  // and (40) hold (with a2 > 0 it is (40) rearranged). Reported as a consistency check of the
  // interval evaluation of δ, labelled as implied, never counted as extra evidence.
  auto t = l2_gain_terms<I>(c1, c2, lM, alpha, kp, kd);
  Condition c34{"52pd", "implied by (39)-(40), not a separate condition: a1 > 0, a2 > 0 and a1*a2 > a3^2/4 "
                "(the quadratic form of (52) is positive definite)",
                (t.a1 * t.a2).lower(), (t.a3 * t.a3 * I(0.25)).upper(), false};
  c34.holds = t.a1.lower() > 0 && t.a2.lower() > 0 && c34.lhs > c34.rhs;
  cert.conditions = {c38, c39, c40, c34};
  cert.certified = true;
  for (const auto& c : cert.conditions)
    if (!c.holds) {
      cert.certified = false;
      if (cert.failing.empty()) cert.failing = c.id;
    }
  if (c39.holds && c40.holds && c34.holds && t.num.lower() > 0 && t.den.lower() > 0) {
    cert.gamma = (t.den / t.num).upper();
    cert.delta = (t.num / t.den).lower();
    cert.gamma_gradient = l2_gain(cert.design(), g.alpha, g.kp, g.kd).gradient;
  }
  if (!cert.gamma) cert.certified = false;
  return cert;
}

CertifyOptions case_certify_options(const Case& c) {
  CertifyOptions o;
  o.bounds.form = c.bounds_form;
  if (c.bounds) {
    o.given_bounds = *c.bounds;
    o.bounds_file = c.bounds_file;
  }
  return o;
}

Certificate certify(const Case& c, const CertifyOptions& options) {
  if (!same_scale(c.gains.coordinates, c.coordinates))
    throw InputError(c.file, "/gains/coordinates",
                     "the gains are for " + c.gains.coordinates.describe() + ", the case is in " + c.coordinates.describe());
  SupNorm qd, qdd;
  std::vector<UsedConstant> k = design_constants(c, options, &qd, &qdd);
  Certificate cert = certify_gains(std::move(k), gain_scalars(c.gains), options.source);
  cert.qd_dot = qd;
  cert.qd_ddot = qdd;
  cert.bounds_file = options.given_bounds ? options.bounds_file : "";
  cert.coordinates = c.coordinates;
  return cert;
}

nlohmann::json certificate_json(const Case& c, const Certificate& cert) {
  using nlohmann::json;
  json j;
  j["schema_version"] = 1;
  j["tool"] = {{"name", "rcgain"}, {"version", RCGAIN_VERSION}};
  j["inputs"] = {{"case", c.file}, {"robot", c.robot_file}, {"sha256", c.sha256}};
  j["model"] = model_statement(c.robot) +
               "; the reference's Fourier coefficients as written in the case (doubles), its sup norms certified";
  j["constants_source"] = cert.source == ConstantsSource::Certified ? "certified" : "reported";
  json k = json::object();
  for (const auto& u : cert.constants) {
    json e = {{"value", u.value}, {"source", u.source}};
    if (u.bound) {
      e.update(bound_constant_json(*u.bound));  // its "method" names the algorithm that bounded it
    } else if (u.source == "derived") {
      e["method"] = u.name == "c1" ? "c1 = kg + kM*|qdd_d|_M + kc2*|qd_d|_M^2 (18)" : "c2 = kc1*|qd_d|_M (18)";
    }
    k[u.name] = e;
  }
  j["constants"] = k;
  if (cert.source == ConstantsSource::Certified) {
    const std::optional<BoundForm> form = cert.form();
    j["bounds"] = {{"file", cert.bounds_file.empty() ? json(nullptr) : json(cert.bounds_file)},
                   {"form", form ? json(to_string(*form)) : json(nullptr)},
                   {"complete", cert.bounds_complete()},
                   {"incomplete", cert.incomplete_bounds()},
                   {"note", "an incomplete constant stopped before its tolerance (time limit): its bound is sound "
                            "but looser, and the certificate holds with it"}};
    j["premises"] = {{"mass_matrix_positive_definite",
                      "M(q) > 0 for every q, proven (pivot bound or a positive certified lower bound of "
                      "lambda_min(M)); lambda_min(M) itself enters none of (38)-(40) nor gamma"}};
  }
  auto norm = [](const SupNorm& s) {
    return json{{"upper", s.upper}, {"attained", s.attained}, {"at_t", s.at_t}, {"gap", s.gap},
                {"estimate_21", s.estimate21}, {"complete", s.complete}};
  };
  j["reference"] = {{"omega", c.reference.omega}, {"qd_dot_max", norm(cert.qd_dot)}, {"qd_ddot_max", norm(cert.qd_ddot)}};
  j["coordinates"] = coordinates_json(cert.coordinates);
  j["c1"] = cert.value("c1");
  j["c2"] = cert.value("c2");
  j["gains"] = {{"alpha", cert.gains.alpha}, {"lambda_min_Kp", cert.gains.kp}, {"lambda_min_Kd", cert.gains.kd},
                {"kD1", cert.gains.kD1}};
  json conds = json::object();
  for (const auto& cd : cert.conditions)
    conds[cd.id] = {{"statement", cd.statement},
                    {"lhs", cd.lhs},
                    {"rhs", std::isfinite(cd.rhs) ? json(cd.rhs) : json(nullptr)},
                    {"rhs_unbounded", !std::isfinite(cd.rhs)},
                    {"margin", std::isfinite(cd.rhs) ? json(cd.margin()) : json(nullptr)},
                    {"ratio", std::isfinite(cd.rhs) && cd.rhs != 0 ? json(cd.ratio()) : json(nullptr)},
                    {"holds", cd.holds}};
  j["conditions"] = conds;
  j["gamma"] = cert.gamma ? json(*cert.gamma) : json(nullptr);
  j["delta"] = cert.delta ? json(*cert.delta) : json(nullptr);
  if (cert.gamma)
    j["gamma_gradient"] = {{"alpha", cert.gamma_gradient[0]}, {"lambda_min_Kp", cert.gamma_gradient[1]},
                           {"lambda_min_Kd", cert.gamma_gradient[2]}};
  j["certified"] = cert.certified;
  if (!cert.failing.empty()) j["failing_condition"] = cert.failing;
  return j;
}

std::string certificate_text(const Case& c, const Certificate& cert) {
  std::ostringstream o;
  char buf[512];
  o << "rcgain certificate for " << c.file << "\n";
  o << "  robot      " << c.robot.name << " (" << c.robot.dof() << " joints, " << c.robot_file << ")\n";
  o << "  assumes    the rigid-body model (1) with d = 0, gains as given, constants from "
    << (cert.source == ConstantsSource::Certified ? "certified interval bounds" : "the case's reported values") << "\n";
  std::snprintf(buf, sizeof buf, "  reference  omega = %g rad/s, |qd_d|_M <= %.9g (attained %.9g; estimate (21) %.6g)\n",
                c.reference.omega, cert.qd_dot.upper, cert.qd_dot.attained, cert.qd_dot.estimate21);
  o << buf;
  std::snprintf(buf, sizeof buf, "             |qdd_d|_M <= %.9g (attained %.9g; estimate (21) %.6g)\n", cert.qd_ddot.upper,
                cert.qd_ddot.attained, cert.qd_ddot.estimate21);
  o << buf;
  o << "  coordinates " << cert.coordinates.describe()
    << (cert.coordinates.identity() ? "\n"
                                    : "\n             (constants of S M S, norms of S^-1 q_d, gains lambda_min(S Kp S), "
                                      "lambda_min(S Kd S); gamma from S d to S^-1 (qd~ + alpha q~))\n");
  if (cert.source == ConstantsSource::Certified) {
    o << "  premise    M(q) > 0 for every q (proven; lambda_min(M) enters no condition)\n";
    if (const std::optional<BoundForm> form = cert.form())
      o << "  form       " << to_string(*form) << ": kg, kM, kc1, kc2 = " << form_summary(*form) << "\n";
    o << "  bounds     " << (cert.bounds_file.empty() ? "computed now" : "from " + cert.bounds_file);
    const auto inc = cert.incomplete_bounds();
    if (inc.empty()) o << ", complete\n";
    else {
      o << ", INCOMPLETE (sound but looser, stopped by the time limit):";
      for (const auto& n : inc) o << " " << n;
      o << "\n";
    }
  }
  o << "  constants\n";
  for (const auto& u : cert.constants) {
    std::snprintf(buf, sizeof buf, "    %-13s %14.8g  %s", u.name.c_str(), u.value, u.source.c_str());
    o << buf;
    if (u.bound) {
      std::snprintf(buf, sizeof buf, " (attained %.8g, gap %.1e%s)", u.bound->attained, u.bound->gap,
                    u.bound->complete ? "" : ", stopped early");
      o << buf;
    }
    o << "\n";
  }
  std::snprintf(buf, sizeof buf, "  gains      alpha = %g, lambda_min(Kp) = %g, lambda_min(Kd) = %g, kD1 = %g\n", cert.gains.alpha,
                cert.gains.kp, cert.gains.kd, cert.gains.kD1);
  o << buf << "  conditions\n";
  for (const auto& cd : cert.conditions) {
    if (std::isfinite(cd.rhs))
      std::snprintf(buf, sizeof buf, "    (%s) %-5s lhs %14.8g  rhs %14.8g  margin %+12.6g  ratio %8.5f   %s\n", cd.id.c_str(),
                    cd.holds ? "holds" : "FAILS", cd.lhs, cd.rhs, cd.margin(), cd.ratio(), cd.statement.c_str());
    else  // (40) with lambda_min(Kp) <= c1: no Kd is enough
      std::snprintf(buf, sizeof buf, "    (%s) %-5s lhs %14.8g  rhs   unbounded (no Kd satisfies it while (39) fails)   %s\n",
                    cd.id.c_str(), cd.holds ? "holds" : "FAILS", cd.lhs, cd.statement.c_str());
    o << buf;
  }
  if (cert.gamma) {
    std::snprintf(buf, sizeof buf, "  L2 gain    gamma <= %.9g, delta >= %.9g (52)-(53)\n", *cert.gamma, *cert.delta);
    o << buf;
  } else {
    o << "  L2 gain    not certified: condition (" << cert.failing << ") fails\n";
  }
  o << "  verdict    " << (cert.certified ? "CERTIFIED: global asymptotic stability and finite L2 gain"
                                          : "NOT CERTIFIED: the theorem does not apply to these gains")
    << "\n";
  return o.str();
}

}  // namespace rcgain
