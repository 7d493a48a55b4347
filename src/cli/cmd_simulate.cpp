// rcgain simulate CASE [--controller rc|pid|ct] [--friction on|off|compensated] [--N k] [--t-end s]
//   [--integrator rk4|dopri5|rosw] [--dt h | --rtol r --atol a] [--saturate] [--scenario NAME]
//   [--samples K] [--csv OUT] [--json OUT]
// rcgain verify CASE_OR_GAINSET [--json OUT] [--no-agreement] [--rate HZ] [--no-l2] [--constants certified|reported]
//   [--bounds FILE] [--lowest-rate [--rate-range LO:HI]] [--plant rcgain|mujoco [--mujoco-timestep S]
//   [--mujoco-integrator rk4|euler|implicit]]
#include <cmath>
#include <cstdio>
#include <iostream>
#include <optional>
#include <utility>

#include "cli_common.hpp"
#include "rcgain/json_field.hpp"
#include "rcgain/case.hpp"
#include "rcgain/certificate.hpp"
#include "rcgain/error.hpp"
#include "rcgain/gainset.hpp"
#include "rcgain/io.hpp"
#include "rcgain/mujoco_plant.hpp"
#include "rcgain/case_simulation.hpp"
#include "rcgain/simulate.hpp"
#include "rcgain/verify.hpp"

namespace rcgain::cli {

namespace {

struct SimulateCliOptions {
  std::string case_file, controller = "rc", friction = "on", integrator, scenario, csv, json;
  int N = -1, samples = 2000;
  double t_end = 0, dt = 0, rtol = 0, atol = 0, smoothing = -1, rate = -1, max_seconds = 600;
  bool saturate = false, quiet = false;
};

}  // namespace

void add_simulate(CLI::App& app, int& exit_code) {
  auto o = std::make_shared<SimulateCliOptions>();
  CLI::App* sub = app.add_subcommand("simulate", "closed-loop simulation of a case");
  sub->add_option("case", o->case_file, "case file (JSON)")->required();
  sub->add_option("--controller", o->controller, "rc (default), pid or ct")->check(CLI::IsMember({"rc", "pid", "ct"}));
  sub->add_option("--friction", o->friction, "on (default), off, or compensated (ct)")
      ->check(CLI::IsMember({"on", "off", "compensated"}));
  sub->add_option("--friction-smoothing", o->smoothing, "eps > 0: tanh(qd/eps) instead of the exact sign (0: exact)")
      ->check(nonnegative_number());
  sub->add_option("--N", o->N, "number of oscillators (overrides the case)")->check(in_range(0, 1000));
  sub->add_option("--t-end", o->t_end, "horizon, s")->check(positive_number());
  sub->add_option("--integrator", o->integrator, "dopri5, rosw (Rosenbrock-W, stiff) or rk4")
      ->check(CLI::IsMember({"rk4", "dopri5", "rosw"}));
  sub->add_option("--dt", o->dt, "RK4 step, s")->check(positive_number());
  sub->add_option("--rtol", o->rtol, "adaptive integrators' relative tolerance")->check(positive_number());
  sub->add_option("--atol", o->atol, "adaptive integrators' absolute tolerance")->check(positive_number());
  sub->add_flag("--saturate", o->saturate, "clip the torques at the robot's limits");
  add_rate_option(sub, o->rate);
  sub->add_option("--max-seconds", o->max_seconds, "wall-clock budget of the run, s (default 600; status time_limit)")
      ->check(positive_number());
  sub->add_option("--scenario", o->scenario, "scenario name (default: the case's first)");
  sub->add_option("--samples", o->samples, "CSV rows (decimated)")->check(positive_number());
  sub->add_option("--csv", o->csv, "write t, q, q_d, error, u per joint here");
  sub->add_option("--json", o->json, "write the metrics JSON here ('-' for stdout)");
  sub->add_flag("--quiet", o->quiet, "no progress on stderr (simulate shows none; accepted everywhere)");
  sub->callback([o, &exit_code] {
    check_outputs({o->csv, o->json});
    if (o->csv == "-" && o->json == "-") throw InputError("-", "--csv", "--csv and --json cannot both go to stdout");
    Case c = read_case(o->case_file);
    CaseSimulation cs = case_simulation(c);
    SimulationOptions& so = cs.options;
    so.controller = o->controller == "pid" ? ControllerKind::PID : o->controller == "ct" ? ControllerKind::CT : ControllerKind::RC;
    so.friction = o->friction == "off" ? FrictionMode::Off : o->friction == "compensated" ? FrictionMode::Compensated : FrictionMode::On;
    if (o->smoothing >= 0) so.friction_smoothing = o->smoothing;
    if (o->t_end > 0) {
      so.t_end = o->t_end;
      const double samples = metric_samples(o->t_end, c.reference.period(), so.samples_per_period);
      if (samples > kMaxSamples)
        throw InputError("", "--t-end", "keeps " + std::to_string(static_cast<long long>(samples)) + " samples at " +
                                            std::to_string(so.samples_per_period) + " per period; at most " +
                                            std::to_string(kMaxSamples));
    }
    if (!o->integrator.empty()) so.integrator = *integrator_from_name(o->integrator);
    if (o->dt > 0) so.dt = o->dt;
    if (o->rtol > 0) so.rtol = o->rtol;
    if (o->atol > 0) so.atol = o->atol;
    if (o->saturate) so.saturate = true;
    if (o->rate >= 0) so.control_rate = o->rate;
    so.max_wall_seconds = o->max_seconds;
    if (o->N >= 0) {
      Gains& g = cs.loop.gains;
      if (o->N > g.N && !g.Q.empty() && g.Q.size() > 1 && g.Q.front() != g.Q.back())
        throw InputError(c.file, "/gains/Q", "--N beyond the per-oscillator Q list");
      std::vector<double> q = g.Q.empty() ? std::vector<double>(c.robot.dof(), 0.0) : g.Q.front();
      g.Q.resize(o->N, q);
      g.N = o->N;
    }
    const Scenario* sc = &cs.scenarios.front();
    if (!o->scenario.empty()) {
      sc = nullptr;
      for (const auto& s : cs.scenarios)
        if (s.name == o->scenario) sc = &s;
      if (!sc) throw InputError(c.file, "/simulation/scenarios", "no scenario named \"" + o->scenario + "\"");
    }
    so.keep_samples = !o->csv.empty();  // the JSON and the summary read the run's metrics alone
    SimulationResult r = simulate(cs.loop, *sc, so);
    nlohmann::json j = simulation_json(r, so);
    j["scenario"] = sc->name;
    j["case"] = c.file;
    j["N"] = cs.loop.gains.N;
    std::vector<std::pair<std::string, std::string>> out;
    if (!o->csv.empty()) out.emplace_back(o->csv, simulation_csv(r, o->samples));
    if (!o->json.empty()) out.emplace_back(o->json, dump_json(j, 2) + "\n");
    write_files_atomic(out);
    if (o->json != "-" && o->csv != "-") {
      std::printf("%s, %s controller %s, friction %s, %s: %s at t = %.4g s\n", sc->name.c_str(), controller_name(so.controller),
                  timing_name(so).c_str(), friction_name(so.friction), integrator_name(so.integrator), r.status.c_str(),
                  r.t_final);
      if (!r.message.empty()) std::printf("  %s\n", r.message.c_str());
      if (r.errors_measured())
        std::printf("  final-period max error %.4e rad, convergence rate %.4g 1/s\n", r.final_period_max_error, r.convergence_rate);
      else
        std::printf("  final-period max error: not measured (the run ended %s before a whole period)\n", r.status.c_str());
      for (std::size_t i = 0; i < r.peak_torque.size(); ++i)
        std::printf("  joint %zu: peak |u| %.3f N m at t = %.3f s, at the limit %.1f%% of the time\n", i + 1, r.peak_torque[i],
                    r.peak_torque_time[i], 100 * r.saturation_fraction[i]);
      std::printf("  %ld steps, %ld rejected, %ld friction events, %.3f s wall\n", r.steps, r.rejected, r.events, r.wall_seconds);
    }
    exit_code = r.ok() ? kOk : kNegative;
  });
}

namespace {

struct VerifyCliOptions {
  std::string file, json, constants, rate_range = "50:100000", initial, plant = "rcgain", mujoco_integrator = "rk4";
  BoundsSource bounds;
  double rate = -1, max_seconds = 600, mujoco_timestep = 0;
  bool no_agreement = false, accept_changed = false, no_l2 = false, lowest_rate = false, quiet = false,
       allow_uncertified = false;
};

/// LO:HI with 0 < LO < HI <= 1e6.
std::pair<double, double> parse_rate_range(const std::string& text) {
  const auto colon = text.find(':');
  char* e1 = nullptr;
  char* e2 = nullptr;
  const std::string a = text.substr(0, colon), b = colon == std::string::npos ? "" : text.substr(colon + 1);
  const double lo = std::strtod(a.c_str(), &e1), hi = std::strtod(b.c_str(), &e2);
  if (colon == std::string::npos || a.empty() || b.empty() || *e1 || *e2 || !(lo > 0) || !(hi > lo) || !(hi <= 1e6))
    throw InputError("", "--rate-range", "expected LO:HI with 0 < LO < HI <= 1e6 (Hz), got \"" + text + "\"");
  return {lo, hi};
}

}  // namespace

void add_verify(CLI::App& app, int& exit_code) {
  auto o = std::make_shared<VerifyCliOptions>();
  CLI::App* sub = app.add_subcommand("verify", "verify a case's gains (or a certified gain set) in simulation");
  sub->add_option("input", o->file, "case file, or a gain set written by rcgain tune")->required();
  sub->add_option("--json", o->json, "write the verification JSON here ('-' for stdout)");
  sub->add_flag("--no-agreement", o->no_agreement, "skip the RK4 / Dormand-Prince agreement run");
  sub->add_flag("--accept-changed-inputs", o->accept_changed,
                "verify a gain set even when its case, robot or reference file changed since it was written");
  add_rate_option(sub, o->rate);
  sub->add_option("--sim-max-seconds", o->max_seconds,
                  "wall-clock budget of each simulation run, s (default 600; --max-seconds is the bound search's)")
      ->check(positive_number());
  sub->add_flag("--no-l2", o->no_l2, "skip the L2-gain measurement (Proposition 4) from the equilibrium");
  sub->add_option("--constants", o->constants,
                  "constants the gains are certified on again (and the measured L2 gain held to their gamma): "
                  "certified or reported (default: those a gain set's certificate names; a case: certified)")
      ->check(CLI::IsMember({"certified", "reported"}));
  add_bounds_source(sub, o->bounds);
  sub->add_flag("--lowest-rate", o->lowest_rate, "also find by bisection the lowest controller rate at which the gains pass");
  sub->add_option("--rate-range", o->rate_range, "with --lowest-rate: LO:HI, Hz (default 50:100000)");
  sub->add_option("--initial", o->initial, "rest or moving: verify from that start instead of the case's scenarios")
      ->check(CLI::IsMember({"rest", "moving"}));
  sub->add_flag("--allow-uncertified", o->allow_uncertified,
                "simulate a gain set whose record says it is not certified (tune's closest_attempt.json); the verdict "
                "still fails, every line marked UNCERTIFIED");
  sub->add_option("--plant", o->plant,
                  "the plant simulated: rcgain (its own dynamics, default) or mujoco (MuJoCo's, beside rcgain's run of the "
                  "same gains; docs/mujoco.md)")
      ->check(CLI::IsMember({"rcgain", "mujoco"}));
  sub->add_option("--mujoco-timestep", o->mujoco_timestep,
                  "MuJoCo's step, s, dividing the control period (default: the longest <= 1e-4 s that does)")
      ->check(positive_number());
  sub->add_option("--mujoco-integrator", o->mujoco_integrator, "MuJoCo's integrator: rk4 (default), euler or implicit")
      ->check(CLI::IsMember({"rk4", "euler", "implicit"}));
  sub->add_flag("--quiet", o->quiet, "no progress on stderr");
  sub->callback([o, &exit_code] {
    check_outputs({o->json});

    std::pair<double, double> range{0, 0};
    if (o->lowest_rate) range = parse_rate_range(o->rate_range);
    CaseAndGains cg = load_case_or_gainset(o->file, o->accept_changed, robot_read_options());
    print_warnings(cg.c.robot);
    try {
      if (!o->allow_uncertified) refuse_recorded_failure(cg, "--allow-uncertified");
    } catch (const UncertifiedGains& e) {
      // refused before any simulation, nothing written: the file says it is not a result
      std::cerr << "rcgain: refused: " << e.what() << "\n";
      exit_code = kNegative;
      return;
    }
    VerifyOptions vo;
    vo.check_agreement = !o->no_agreement;
    vo.control_rate = o->rate;
    vo.measure_l2 = !o->no_l2;
    vo.initial = o->initial;
    vo.max_wall_seconds = o->max_seconds;
    if (o->plant == "mujoco") {
      vo.plant = Plant::MuJoCo;
      vo.mujoco.timestep = o->mujoco_timestep;
      mujoco_integrator_from_name(o->mujoco_integrator, &vo.mujoco.integrator);
      // a step that does not divide the period is the option's fault, said before any work
      SimulationOptions so;
      so.control_rate = verify_control_rate(cg.c, cg.gains, vo);
      double rate = 0, step = 0;
      int substeps = 0;
      try {
        mujoco_timing(so, vo.mujoco, &rate, &step, &substeps);
      } catch (const InputError& e) {
        throw InputError("", "--mujoco-timestep", e.reason());
      }      std::string why;
      if (!mujoco_available(&why)) {
        std::cerr << "rcgain: --plant mujoco: MuJoCo is not available: " << why << "\n";
        exit_code = kInternal;
        return;
      }
    }
    // the gains certified again, every time: from --bounds (or a search asked for), else the gain
    // set's own bounds file, else the case's
    CertifyOptions co = recertify_options(cg);
    if (!o->bounds.file.empty() || o->bounds.search_asked() || !o->bounds.form.empty() || !cg.from_gainset ||
        co.bounds_file.empty())
      apply_bounds_source(o->bounds, cg.c, o->quiet, co);
    if (!o->constants.empty()) co.source = o->constants == "reported" ? ConstantsSource::Reported : ConstantsSource::Certified;
    {
      Case c = cg.c;
      c.gains = cg.gains;
      vo.certificate = certify(c, co);
      end_progress(co.bounds);
    }
    VerifyReport r = verify(cg.c, cg.gains, vo);
    r.inputs = cg.inputs;
    r.certification.take_record(cg);
    nlohmann::json j = verify_json(r);
    std::optional<LowestRate> low;
    if (o->lowest_rate) {
      low = lowest_passing_rate(cg.c, cg.gains, vo, range.first, range.second);
      j["lowest_rate"] = lowest_rate_json(*low, range.first, range.second, 0.01);
    }
    if (!o->json.empty()) write_json(o->json, j);
    if (o->json != "-") {
      std::cout << verify_text(r);
      if (low) {
        if (!low->found)
          std::printf("lowest rate: none in [%g, %g] Hz (fails at %g Hz: %s)\n", range.first, range.second, low->fail_rate,
                      low->fail_reason.c_str());
        else if (low->lo_passes)
          std::printf("lowest rate: passes already at %g Hz, the range's lower end\n", range.first);
        else
          std::printf("lowest rate: passes at %.4g Hz, fails at %.4g Hz (%s); bisection, %d runs\n", low->pass_rate,
                      low->fail_rate, low->fail_reason.c_str(), low->evaluations);
      }
    }
    exit_code = r.pass() ? kOk : kNegative;
  });
}

}  // namespace rcgain::cli
