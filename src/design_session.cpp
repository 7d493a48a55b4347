// The design loop behind rcgain serve (design_session.hpp).
#include "rcgain/design_session.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>

#include "rcgain/batch.hpp"
#include "rcgain/contour.hpp"
#include "rcgain/error.hpp"
#include "rcgain/gainset.hpp"
#include "rcgain/io.hpp"
#include "rcgain/json_field.hpp"
#include "rcgain/l2_gain.hpp"
#include "rcgain/simulate.hpp"
#include "rcgain/verify.hpp"

namespace rcgain {

namespace {

using json = nlohmann::json;

json num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

/// A request's gain: finite, > 0 and at most `hi` (a bound on what one request may ask to simulate).
double gain_field(const Field& r, const char* key, double hi) {
  const double v = r.at(key).positive();
  if (v > hi) r.at(key).fail("must be at most " + std::to_string(static_cast<long long>(hi)));
  return v;
}

/// [lo, hi] with 0 < lo < hi.
std::pair<double, double> range_field(const Field& r, const char* key) {
  const auto v = r.at(key).numbers<2>();
  if (!(v[0] > 0) || !(v[1] > v[0]) || v[1] > 1e9) r.at(key).fail("must be [lo, hi] with 0 < lo < hi <= 1e9");
  return {v[0], v[1]};
}

}  // namespace

DesignSession::DesignSession(Case c, DesignSessionOptions options) : case_(std::move(c)), options_(std::move(options)) {
  setup_ = tune_setup(case_, options_.tune);
  if (!options_.pareto_file.empty()) {
    // a front written by rcgain pareto for this case
    const json j = parse_json(read_file(options_.pareto_file), options_.pareto_file);
    const Field f(j, options_.pareto_file);
    if (f.at("schema_version").integer() != 1) f.at("schema_version").fail("must be 1");
    const Field pts = f.at("points");
    for (std::size_t k = 0; k < pts.size(); ++k) {
      const Field p = pts.at(k);
      const Field gs = p.at("gain_set");
      const std::string cf = gs.at("case").string();
      std::error_code ec;
      if (!std::filesystem::equivalent(cf, case_.file, ec))
        gs.at("case").fail("is " + cf + ", not the case being served (" + case_.file + ")");
      // γ: a positive number, or null for a point the front kept without a certificate
      const Field gamma = p.at("gamma");
      if (!gamma.json().is_null()) gamma.positive();
      pareto_points_.push_back({{"gamma", gamma.json()},
                                {"error", p.at("final_period_max_error").number()},
                                {"role", p.at("role").string()},
                                {"torque_fraction", p.at("torque_fraction").numbers()},
                                {"alpha", gs.at("gains").at("alpha").positive()},
                                {"kp", p.at("lambda_min_Kp").positive()},
                                {"kd", p.at("lambda_min_Kd").positive()},
                                {"kD1", gs.at("gains").at("kD1").positive()},
                                {"status", p.at("status").string()}});
    }
    pareto_status_ = "ready";
    pareto_message_ = "read from " + options_.pareto_file;
  } else if (options_.compute_pareto) {
    pareto_status_ = "running";
    pareto_message_ = "computing the front";
    worker_ = std::thread([this] {
      ParetoOptions po = options_.pareto;
      po.tune = options_.tune;
      po.tune.progress = [this](const std::string& s) {
        std::lock_guard<std::mutex> lock(mutex_);
        pareto_message_ = s;
      };
      po.cancel = &cancel_;
      try {
        const ParetoResult r = rcgain::pareto(case_, po);
        json pts = json::array();
        for (const ParetoPoint& p : r.points)
          pts.push_back({{"gamma", num(p.candidate.gamma)},
                         {"error", p.error},
                         {"role", p.role},
                         {"torque_fraction", p.torque_fraction},
                         {"alpha", p.candidate.alpha},
                         {"kp", p.candidate.kp},
                         {"kd", p.candidate.kd},
                         {"kD1", p.result.gains.kD1},
                         {"status", p.result.success ? "certified" : "failed"}});
        std::lock_guard<std::mutex> lock(mutex_);
        pareto_points_ = pts;
        pareto_status_ = r.points.empty() ? "failed" : "ready";
        pareto_message_ = r.message;
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(mutex_);
        pareto_status_ = "failed";
        pareto_message_ = e.what();
      }
    });
  }
}

DesignSession::~DesignSession() {
  cancel_ = true;
  if (worker_.joinable()) worker_.join();
}

Gains DesignSession::gains_of(const json& request, const std::string& where, bool allow_name) const {
  const Field r(request, where);
  if (!r.is_object()) r.fail("must be a JSON object");
  if (allow_name) r.allow_only({"alpha", "kp", "kd", "kD1", "name"});
  else r.allow_only({"alpha", "kp", "kd", "kD1"});
  Gains g = case_.gains;
  const int n = case_.robot.dof();
  g.alpha = gain_field(r, "alpha", 1e3);
  g.Kp.assign(n, gain_field(r, "kp", 1e7));
  g.Kd.assign(n, gain_field(r, "kd", 1e7));
  g.kD1 = gain_field(r, "kD1", 1e7);
  return g;
}

namespace {

/// The diagnosis of the necessary conditions as the page shows it: the findings and what they need.
std::string failure_text(const Diagnosis& d) {
  return "no gain set the theorem admits can meet the case: every one fails a necessary condition\n" + d.text();
}

}  // namespace

json DesignSession::info() const {
  const DesignScalars& d = setup_.design;
  const GainBox& b = setup_.options.box;
  json constants = json::object();
  for (const UsedConstant& k : setup_.constants) constants[k.name] = {{"value", k.value}, {"source", k.source}};
  json limits = json::array();
  for (double l : setup_.sim.loop.torque_limits) limits.push_back(num(l));
  json scen = json::array();
  for (const Scenario& s : setup_.sim.scenarios) scen.push_back(s.name);
  return {{"case", case_.file},
          {"joints", case_.robot.dof()},
          {"torque_limits", limits},
          {"torque_margin", setup_.torque_margin},
          {"margin", setup_.options.margin},
          {"gains", gains_json(case_.gains)},
          {"constants", constants},
          {"c1", d.c1},
          {"c2", d.c2},
          {"kc1", d.kc1},
          {"lambda_max_M", d.lambda_max_M},
          {"box",
           {{"alpha", {b.alpha_lo, b.alpha_hi}}, {"kp", {b.kp_lo, b.kp_hi}}, {"kd", {b.kd_lo, b.kd_hi}}, {"kD1", {b.kD1_lo, b.kD1_hi}}}},
          {"gain_limits", setup_.gain_caps},
          {"control_rate", num(setup_.sim.options.control_rate > 0 ? setup_.sim.options.control_rate : NAN)},
          {"period", case_.reference.period()},
          {"t_end", setup_.sim.options.t_end},
          {"scenarios", scen},
          {"out_dir", options_.out_dir},
          // the necessary conditions tune checks: when one fails, no gain set on the page can be saved
          {"diagnosis", setup_.diagnosis.json()},
          {"diagnosis_text", setup_.diagnosis.infeasible() ? failure_text(setup_.diagnosis) : std::string()}};
}

json DesignSession::contour(const json& request) const {
  const std::string where = "<contour request>";
  const Field r(request, where);
  if (!r.is_object()) r.fail("must be a JSON object");
  r.allow_only({"kp", "kD1", "alpha", "kd", "n"});
  GainScalars g;
  g.kp = gain_field(r, "kp", 1e7);
  g.kD1 = gain_field(r, "kD1", 1e7);
  const auto [a_lo, a_hi] = range_field(r, "alpha");
  const auto [k_lo, k_hi] = range_field(r, "kd");
  int n = 120;
  if (r.has("n")) {
    n = r.at("n").integer();
    if (n < 2 || n > 400) r.at("n").fail("must be between 2 and 400");
  }
  g.alpha = a_lo;
  g.kd = k_lo;
  const ContourGrid grid = gamma_grid(setup_.design, g, GridAxis{a_lo, a_hi, n}, GridAxis{k_lo, k_hi, n});
  json alpha = json::array(), kd = json::array(), z = json::array(), b40 = json::array();
  for (int i = 0; i < n; ++i) alpha.push_back(grid.alpha.at(i));
  for (int k = 0; k < n; ++k) kd.push_back(grid.kd.at(k));
  for (int k = 0; k < n; ++k) {  // rows: λm{Kd} (the plot's y), columns: α
    json row = json::array();
    for (int i = 0; i < n; ++i) row.push_back(num(grid.gamma[static_cast<std::size_t>(i) * n + k]));
    z.push_back(row);
  }
  for (int i = 0; i < n; ++i) b40.push_back(num(condition40_rhs(setup_.design, grid.alpha.at(i), g.kp)));
  // where (40) can hold at this λm{Kp} over the whole box of α (400 points, log-spaced): the least
  // λm{Kd} it needs and the α that needs it, so that the page can range its map there
  double kd40 = std::numeric_limits<double>::infinity(), alpha40 = NAN;
  const GainBox& box = setup_.options.box;
  const double alo = std::max(box.alpha_lo, 1e-6), ahi = std::max(box.alpha_hi, alo);
  for (int i = 0; i < 400; ++i) {
    const double a = alo * std::pow(ahi / alo, i / 399.0), v = condition40_rhs(setup_.design, a, g.kp);
    if (std::isfinite(v) && v < kd40) kd40 = v, alpha40 = a;
  }
  return {{"alpha", alpha},
          {"kd", kd},
          {"gamma", z},
          {"boundary40", b40},
          {"alpha38", g.kD1 / setup_.design.kc1},
          {"holds39", g.kp > setup_.design.c1},
          {"c1", setup_.design.c1},
          {"levels", grid.levels},
          {"certified_points", grid.certified_points},
          {"kd40_min", num(kd40)},
          {"alpha_at_kd40_min", num(alpha40)},
          {"min_gamma", num(grid.certified_points > 0 ? grid.min_gamma : NAN)}};
}

json DesignSession::certify(const json& request) const {
  const Gains g = gains_of(request, "<certify request>", false);
  Certificate cert = certify_gains(setup_.constants, gain_scalars(g), setup_.options.constants);
  cert.qd_dot = setup_.qd;
  cert.qd_ddot = setup_.qdd;
  json j = certificate_json(case_, cert);
  json ratios = json::array();
  for (const Condition& cd : cert.conditions)
    ratios.push_back({{"id", cd.id}, {"lhs", cd.lhs}, {"rhs", num(cd.rhs)}, {"ratio", num(cd.ratio())}, {"holds", cd.holds},
                      {"statement", cd.statement}, {"keeps_margin", cd.lhs >= (1 + setup_.options.margin) * cd.rhs}});
  j["condition_ratios"] = ratios;
  return j;
}

json DesignSession::simulate(const json& request) const {
  const Gains g = gains_of(request, "<simulate request>", false);
  const auto t0 = std::chrono::steady_clock::now();
  SimulationOptions o = setup_.sim.options;
  o.controller = ControllerKind::RC;
  o.max_wall_seconds = options_.sim_max_seconds;
  std::vector<BatchJob> jobs;
  for (const Scenario& sc : setup_.sim.scenarios) jobs.push_back({g, sc, std::nullopt});
  BatchOptions bo;
  bo.keep_samples = true;
  const std::vector<SimulationResult> runs = simulate_batch(setup_.sim.loop, jobs, o, bo);
  const int n = case_.robot.dof();
  const std::vector<double>& lim = setup_.sim.loop.torque_limits;
  json scen = json::array();
  double worst = 0;
  bool torques_ok = true, all_ok = true;
  for (std::size_t s = 0; s < runs.size(); ++s) {
    const SimulationResult& r = runs[s];
    const bool tok = r.ok() && torque_violations(r, lim, 0.0).empty();
    torques_ok = torques_ok && tok;
    all_ok = all_ok && r.ok();
    worst = std::max(worst, r.ok() ? r.final_period_max_error : std::numeric_limits<double>::infinity());
    json frac = json::array();
    for (int i = 0; i < n; ++i) frac.push_back(num(std::isfinite(lim[i]) && r.ok() ? r.peak_torque[i] / lim[i] : NAN));
    scen.push_back({{"name", setup_.sim.scenarios[s].name},
                    {"status", r.status},
                    {"message", r.message},  // why a run did not complete (the page shows it over its empty plots)
                    {"final_period_max_error", num(r.errors_measured() ? r.final_period_max_error : NAN)},
                    {"peak_torque", r.peak_torque},
                    {"torque_fraction", frac},
                    {"torques_within_limits", tok},
                    {"steps", r.steps}});
  }
  // the first scenario's series, thinned to at most 1500 samples
  const SimulationResult& r = runs.front();
  const std::size_t stride = std::max<std::size_t>(1, (r.t.size() + 1499) / 1500);
  json t = json::array(), e = json::array(), u = json::array();
  for (int i = 0; i < n; ++i) {
    e.push_back(json::array());
    u.push_back(json::array());
  }
  for (std::size_t k = 0; k < r.t.size(); k += stride) {
    t.push_back(r.t[k]);
    for (int i = 0; i < n; ++i) {
      e[i].push_back(std::fabs(r.error[k][i]));
      u[i].push_back(r.u[k][i]);
    }
  }
  json limits = json::array();
  for (double l : lim) limits.push_back(num(l));
  return {{"final_period_max_error", num(worst)},
          {"completed", all_ok},
          {"torques_within_limits", torques_ok},
          {"scenarios", scen},
          {"series", {{"scenario", setup_.sim.scenarios.front().name}, {"t", t}, {"abs_error", e}, {"u", u}, {"torque_limits", limits}}},
          {"controller", o.control_rate > 0 ? "sampled at " + std::to_string(static_cast<long long>(o.control_rate)) + " Hz" : "continuous"},
          {"seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()}};
}

json DesignSession::save(const json& request) const {
  const std::string where = "<save request>";
  const Gains g = gains_of(request, where, true);
  std::string name = "design_gains";
  if (request.contains("name")) {
    const Field f = Field(request, where).at("name");
    name = f.string();
    const bool ok = !name.empty() && name.size() <= 64 &&
                    std::all_of(name.begin(), name.end(), [](char ch) { return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '-'; });
    if (!ok) f.fail("must be 1 to 64 of A-Z, a-z, 0-9, '_' and '-'");
  }
  // a --out that cannot be written is said before the verification's seconds, not after them
  // (and checked again when writing)
  auto refused = [this](const std::string& why) {
    return DesignStateError("cannot save to --out " + options_.out_dir + ": " + why + "; nothing written");
  };
  auto require_directory = [&] {
    std::error_code ec;
    if (std::filesystem::exists(options_.out_dir, ec) && !std::filesystem::is_directory(options_.out_dir, ec))
      throw refused("it is not a directory");
  };
  require_directory();
  const auto t0 = std::chrono::steady_clock::now();
  TuneResult res = setup_.result();
  res.gains = g;
  res.solver = {"design-page", "chosen on the design page", true, 0, 0, {g.alpha, g.lambda_min_Kp_x(), g.lambda_min_Kd_x()}, 0};
  res.certificate = setup_.certificate(g);
  res.verification = verify(case_, g, setup_.verify_options(res.certificate));
  res.peak_torque = res.verification->scenarios.front().peak_torque;
  res.success = res.certificate.certified && res.verification->pass();
  if (!res.certificate.certified) res.message = "not certified: (" + res.certificate.failing + ") fails";
  else if (!res.verification->pass()) res.message = "certified, but the verification in simulation failed";
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  json gs = gainset_json(case_, res);
  json out = {{"status", res.success ? "saved" : "refused"}, {"gain_set", gs}, {"seconds", res.seconds}};
  if (!res.success) {
    out["message"] = res.message + "; nothing written";
    return out;
  }
  const std::string path = (std::filesystem::absolute(options_.out_dir) / (name + ".json")).lexically_normal().string();
  require_directory();
  try {
    std::filesystem::create_directories(options_.out_dir);
    write_file_atomic(path, dump_json(gs, 2) + "\n");
  } catch (const std::exception& e) {
    throw refused(e.what());
  }
  out["path"] = path;
  out["message"] = "certified and verified; wrote " + path;
  return out;
}

json DesignSession::pareto() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return {{"status", pareto_status_}, {"message", pareto_message_}, {"points", pareto_points_}};
}

namespace {

// The API's routes, once: answer() dispatches on them and get_routes()/post_routes() list them.
using GetMethod = json (DesignSession::*)() const;
using PostMethod = json (DesignSession::*)(const json&) const;
const std::vector<std::pair<std::string, GetMethod>> kGetRoutes{{"info", &DesignSession::info}, {"pareto", &DesignSession::pareto}};
const std::vector<std::pair<std::string, PostMethod>> kPostRoutes{{"contour", &DesignSession::contour},
                                                                   {"certify", &DesignSession::certify},
                                                                   {"simulate", &DesignSession::simulate},
                                                                   {"save", &DesignSession::save}};

template <class Table>
std::vector<std::string> names_of(const Table& t) {
  std::vector<std::string> n;
  for (const auto& r : t) n.push_back(r.first);
  return n;
}

}  // namespace

const std::vector<std::string>& DesignSession::get_routes() {
  static const std::vector<std::string> r = names_of(kGetRoutes);
  return r;
}

const std::vector<std::string>& DesignSession::post_routes() {
  static const std::vector<std::string> r = names_of(kPostRoutes);
  return r;
}

DesignSession::Reply DesignSession::answer(const std::string& route, const std::string& body) const {
  auto error = [](int status, const std::string& message) { return Reply{status, dump_json(json{{"error", message}})}; };
  try {
    for (const auto& [name, get] : kGetRoutes)
      if (name == route) return {200, dump_json((this->*get)())};
    for (const auto& [name, post] : kPostRoutes)
      if (name == route) return {200, dump_json((this->*post)(parse_json(body, "<" + route + " request>")))};
    return error(404, "no such API route: " + route);
  } catch (const InputError& e) {
    return error(400, e.what());
  } catch (const DesignStateError& e) {
    return error(409, e.what());
  } catch (const std::exception& e) {
    return error(500, std::string("internal error: ") + e.what());
  } catch (...) {
    return error(500, "internal error");
  }
}

}  // namespace rcgain
