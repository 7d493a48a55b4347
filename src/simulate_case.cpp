// The "simulation" object of a case, and simulation output (simulate.hpp).
#include <cmath>
#include <limits>
#include <sstream>

#include <Eigen/Eigenvalues>

#include "rcgain/gains_json.hpp"
#include "rcgain/dynamics.hpp"
#include "rcgain/error.hpp"
#include "rcgain/case.hpp"
#include "rcgain/json_field.hpp"
#include "rcgain/case_simulation.hpp"
#include "rcgain/simulate.hpp"

namespace rcgain {

Scenario scenario_state(const std::string& name, const std::string& kind, const Reference& r) {
  Scenario s;
  s.name = name;
  s.initial = kind;
  const int n = r.dof();
  s.q0.resize(n);
  s.qd0.resize(n);
  std::vector<double> qd(n);
  r.eval(0.0, s.q0.data(), qd.data(), static_cast<double*>(nullptr));
  s.qd0 = kind == "moving" ? qd : std::vector<double>(n, 0.0);
  return s;
}

double min_inertia_along(const Model& model, const Reference& ref, int samples, const Coordinates& coordinates) {
  const int n = model.n;
  Data data(n);
  std::vector<double> q(n);
  double mu = std::numeric_limits<double>::infinity();
  for (int k = 0; k < samples; ++k) {
    ref.eval(ref.period() * k / samples, q.data(), static_cast<double*>(nullptr), static_cast<double*>(nullptr));
    const std::vector<double>& M = mass_matrix(model, data, q.data());
    Eigen::MatrixXd Mq = Eigen::Map<const Eigen::MatrixXd>(M.data(), n, n);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) Mq(i, j) *= coordinates.s(i) * coordinates.s(j);
    mu = std::min(mu, Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(Mq, Eigen::EigenvaluesOnly).eigenvalues()(0));
  }
  return mu;
}

CaseSimulation case_simulation(const Case& c) {
  CaseSimulation cs;
  const int n = c.robot.dof();
  cs.loop.controller_model = build_model(c.robot);
  cs.loop.plant_model = cs.loop.controller_model;
  cs.plant_robot = c.robot;
  cs.loop.reference = c.reference;
  cs.loop.gains = c.gains;
  cs.loop.ct_gains = c.ct_gains;
  for (const auto& j : c.robot.joints)
    cs.loop.torque_limits.push_back(j.torque_limit ? *j.torque_limit : std::numeric_limits<double>::infinity());
  SimulationOptions& o = cs.options;
  o.control_rate = c.control_rate;  // sampled-data when the case names the rate it runs at
  for (const auto& j : c.robot.joints) {
    o.Fv.push_back(j.viscous);
    o.Fc.push_back(j.coulomb);
  }
  Field s(c.simulation, c.file, "/simulation");
  s.allow_only({"t_end", "friction", "friction_smoothing", "integrator", "rtol", "atol", "dt", "saturate", "plant",
                "scenarios", "disturbance", "samples_per_period", "verify", "torque_margin", "description"});
  if (s.has("t_end")) o.t_end = s.at("t_end").positive();
  if (auto fr = s.find("friction")) {
    fr->allow_only({"viscous", "coulomb"});
    if (fr->has("viscous")) o.Fv = parse_diagonal(fr->at("viscous"), n);
    if (fr->has("coulomb")) o.Fc = parse_diagonal(fr->at("coulomb"), n);
    for (int i = 0; i < n; ++i)
      if (o.Fv[i] < 0 || o.Fc[i] < 0) fr->fail("friction coefficients must be >= 0");
  }
  if (s.has("friction_smoothing")) o.friction_smoothing = s.at("friction_smoothing").nonnegative();
  if (auto ig = s.find("integrator")) {
    auto v = integrator_from_name(ig->string());
    if (!v) ig->fail("must be \"rk4\", \"dopri5\" or \"rosw\"");
    o.integrator = *v;
  }
  if (s.has("rtol")) o.rtol = s.at("rtol").positive();
  if (s.has("atol")) o.atol = s.at("atol").positive();
  if (s.has("dt")) o.dt = s.at("dt").positive();
  if (auto sat = s.find("saturate")) {
    if (!sat->json().is_boolean()) sat->fail("must be true or false");
    o.saturate = sat->json().get<bool>();
  }
  if (s.has("samples_per_period")) {
    o.samples_per_period = s.at("samples_per_period").integer();
    if (o.samples_per_period < 10) s.at("samples_per_period").fail("must be >= 10");
    if (o.samples_per_period > kMaxSamples) s.at("samples_per_period").fail("must be at most " + std::to_string(kMaxSamples));
  }
  if (s.has("torque_margin")) {
    cs.torque_margin = s.at("torque_margin").nonnegative();
    if (cs.torque_margin >= 1) s.at("torque_margin").fail("must be below 1");
  }
  if (auto p = s.find("plant")) {
    // model mismatch: simulate another robot file (e.g. another payload) than the one certified
    const std::string plant_file = resolve_path(c.file, p->string());
    Robot plant = parse_robot(read_referenced(*p, plant_file), plant_file);
    if (plant.dof() != n) p->fail("the plant must have the same number of joints as the robot");
    cs.loop.plant_model = build_model(plant);
    cs.plant_robot = std::move(plant);
  }
  if (auto d = s.find("disturbance")) {
    for (std::size_t k = 0; k < d->size(); ++k) {
      Field t = d->at(k);
      t.allow_only({"joint", "k", "amplitude", "phase"});
      DisturbanceTerm w;
      w.joint = t.at("joint").integer() - 1;
      if (w.joint < 0 || w.joint >= n) t.at("joint").fail("joint must be 1.." + std::to_string(n));
      w.k = t.at("k").integer();
      w.amplitude = t.at("amplitude").number();
      w.phase = t.has("phase") ? t.at("phase").number() : 0.0;
      o.disturbance.push_back(w);
    }
  }
  if (auto v = s.find("verify")) {
    v->allow_only({"error_tolerance", "agreement_tolerance", "rk4_dt"});
    if (v->has("error_tolerance")) cs.error_tolerance = v->at("error_tolerance").positive();
    if (v->has("agreement_tolerance")) cs.agreement_tolerance = v->at("agreement_tolerance").positive();
    if (v->has("rk4_dt")) cs.rk4_dt = v->at("rk4_dt").positive();
  }
  // the sample store one run keeps (simulate.hpp's kMaxSamples), refused here with the field
  auto check_samples = [&](double t_end, const Field& where) {
    const double samples = metric_samples(t_end, c.reference.period(), o.samples_per_period);
    if (samples > kMaxSamples) {
      std::ostringstream m;
      m << "t_end = " << t_end << " s keeps " << samples << " samples at " << o.samples_per_period
        << " per period; at most " << kMaxSamples << ": shorten t_end or lower samples_per_period";
      where.fail(m.str());
    }
  };
  if (s.has("t_end")) check_samples(o.t_end, s.at("t_end"));
  // an RK4 step too small for any run of t_end, refused here with the field (the simulator's own
  // check names no file)
  if (s.has("dt") && o.integrator == Integrator::RK4 && o.t_end / o.dt > double(o.max_steps)) {
    std::ostringstream m;
    m << "RK4 at dt = " << o.dt << " s needs " << o.t_end / o.dt << " steps for t_end = " << o.t_end << " s; at most "
      << o.max_steps;
    s.at("dt").fail(m.str());
  }
  if (auto sc = s.find("scenarios")) {
    if (sc->size() == 0) sc->fail("at least one scenario (or leave \"scenarios\" out: one at rest)");
    for (std::size_t k = 0; k < sc->size(); ++k) {
      Field e = sc->at(k);
      e.allow_only({"name", "initial", "t_end"});
      std::string name = e.has("name") ? e.at("name").string() : "scenario" + std::to_string(k + 1);
      Scenario scen;
      Field init = e.at("initial");
      if (init.is_string()) {
        std::string kind = init.string();
        if (kind != "rest" && kind != "moving") init.fail("must be \"rest\", \"moving\" or {\"q\": [...], \"qd\": [...]}");
        scen = scenario_state(name, kind, c.reference);
      } else {
        init.allow_only({"q", "qd"});
        scen.name = name;
        scen.initial = "state";
        scen.q0 = parse_diagonal(init.at("q"), n);
        scen.qd0 = init.has("qd") ? parse_diagonal(init.at("qd"), n) : std::vector<double>(n, 0.0);
      }
      if (e.has("t_end")) {
        scen.t_end = e.at("t_end").positive();
        check_samples(scen.t_end, e.at("t_end"));
      }
      cs.scenarios.push_back(scen);
    }
  }
  if (cs.scenarios.empty()) cs.scenarios.push_back(scenario_state("rest", "rest", c.reference));
  return cs;
}

nlohmann::json simulation_json(const SimulationResult& r, const SimulationOptions& o) {
  using nlohmann::json;
  json j;
  j["status"] = r.status;
  if (!r.message.empty()) j["message"] = r.message;
  j["controller"] = controller_name(o.controller);
  j["friction"] = friction_name(o.friction);
  j["integrator"] = integrator_name(o.integrator);
  if (o.integrator == Integrator::RK4) j["dt"] = o.dt;
  else j["tolerances"] = {{"rtol", o.rtol}, {"atol", o.atol}};
  j["saturate"] = o.saturate;
  j["timing"] = timing_name(o);
  j["control_rate"] = o.control_rate > 0 ? nlohmann::json(o.control_rate) : nlohmann::json(nullptr);
  j["control_samples"] = r.control_samples;
  j["t_final"] = r.t_final;
  json per = json::array();
  for (const auto& p : r.periods)
    per.push_back({{"max_error", p.max_error}, {"rms_error", p.rms_error}, {"max_error_per_joint", p.max_per_joint},
                   {"rms_error_per_joint", p.rms_per_joint}});
  j["periods"] = per;
  const bool measured = r.errors_measured();
  j["final_period_max_error"] = measured ? json(r.final_period_max_error) : json(nullptr);
  j["final_period_max_error_per_joint"] = measured ? json(r.final_period_max_error_per_joint) : json(nullptr);
  j["peak_torque"] = r.peak_torque;
  j["peak_torque_time"] = r.peak_torque_time;
  j["saturation_fraction"] = r.saturation_fraction;
  j["convergence_rate"] = measured ? json(r.convergence_rate) : json(nullptr);
  j["steps"] = r.steps;
  j["rejected_steps"] = r.rejected;
  j["friction_events"] = r.events;
  j["wall_seconds"] = r.wall_seconds;
  return j;
}

std::string simulation_csv(const SimulationResult& r, int max_rows) {
  std::ostringstream o;
  o.precision(10);
  const int n = r.q.empty() ? 0 : static_cast<int>(r.q[0].size());
  o << "t";
  for (const char* col : {"q", "q_ref", "e", "u"})  // q_ref: the reference q_d (not a velocity)
    for (int i = 0; i < n; ++i) o << "," << col << i + 1;
  o << "\n";
  const std::size_t total = r.t.size();
  const std::size_t stride = max_rows > 0 ? std::max<std::size_t>(1, (total + max_rows - 1) / max_rows) : 1;
  for (std::size_t s = 0; s < total; s += stride) {
    o << r.t[s];
    for (int i = 0; i < n; ++i) o << "," << r.q[s][i];
    for (int i = 0; i < n; ++i) o << "," << r.q_ref[s][i];
    for (int i = 0; i < n; ++i) o << "," << r.error[s][i];
    for (int i = 0; i < n; ++i) o << "," << r.u[s][i];
    o << "\n";
  }
  return o.str();
}

}  // namespace rcgain
