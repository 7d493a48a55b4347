// rcgain tune [CASE] [--solver ipopt|nlopt] [--diagonal] [--margin M] [--torque-margin M]
//   [--constants certified|reported] [--target-gamma G [--kp V]] [--out DIR] [--no-plots] [--quiet]
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <vector>

#include "cli_common.hpp"
#include "rcgain/contour.hpp"
#include "rcgain/error.hpp"
#include "rcgain/io.hpp"
#include "rcgain/gainset.hpp"
#include "rcgain/tune.hpp"

namespace rcgain::cli {

namespace {

struct TuneCliOptions : DesignCommandOptions {
  std::string solver = "ipopt";
  double target_gamma = 0, kp = 0;
  bool diagonal = false, no_plots = false;
  std::vector<double> betas;
  double check_advice_seconds = 120;
};

/// The table of a coordinate search, one line per β.
void print_coordinate_search(const CoordinateSearch& s) {
  std::printf("coordinates searched (S_ii = M_ii(q_d(0))^(-beta/2); the constants of S M S certified for each):\n");
  std::printf("  %6s  %-10s %-8s %12s %12s %12s  %s\n", "beta", "bounds", "result", "gamma", "Kp_x", "final err", "");
  for (std::size_t k = 0; k < s.trials.size(); ++k) {
    const CoordinateTrial& t = s.trials[k];
    const TuneResult& r = t.result;
    double err = 0;
    if (r.verification)
      for (const auto& sc : r.verification->scenarios) err = std::max(err, sc.final_period_max_error);
    char g[32] = "-", kp[32] = "-", e[32] = "-";
    if (r.certificate.gamma) std::snprintf(g, sizeof g, "%.5g", *r.certificate.gamma);
    if (r.have_attempt || r.success) std::snprintf(kp, sizeof kp, "%.5g", r.certificate.gains.kp);
    if (r.verification) std::snprintf(e, sizeof e, "%.3e", err);
    std::printf("  %6.3g  %-10s %-8s %12s %12s %12s  %s\n", t.beta, t.bounds_complete ? "complete" : "incomplete",
                r.success ? "passed" : "failed", g, kp, e,
                static_cast<int>(k) == s.best ? "<- best (smallest verified gamma)" : (r.success ? "" : r.message.substr(0, 60).c_str()));
  }
}


/// Contour map and simulation figures of the tuned gains (PNG, SVG) in `dir`.
void write_plots(const std::string& dir, const Case& c, const TuneResult& r, bool quiet) {
  const std::string tools = std::string(RCGAIN_SOURCE_DIR) + "/tools";
  if (!std::filesystem::exists(tools + "/plot_contour.py") || !have_matplotlib()) {
    if (!quiet) std::fprintf(stderr, "tune: plots skipped (needs /usr/bin/python3 with matplotlib)\n");
    return;
  }
  const DesignScalars d = r.certificate.design();
  const GainScalars g = r.certificate.gains;
  GridAxis a{std::max(0.01, 0.2 * g.alpha), 3 * g.alpha, 300}, k{std::max(1.0, 0.3 * g.kd), 3 * g.kd, 300};
  ContourGrid grid = gamma_grid(d, g, a, k);
  write_json(dir + "/contour.json", contour_json(c, r.certificate, grid));
  if (!run_program({"/usr/bin/python3", tools + "/plot_contour.py", dir + "/contour.json", dir + "/fig1-contour"}))
    std::fprintf(stderr, "tune: plot_contour.py failed\n");
  // simulation figures of the tuned gains: a case with them
  nlohmann::json tuned = nlohmann::json::parse(read_file(c.file));
  tuned["robot"] = std::filesystem::absolute(c.robot_file).string();
  if (tuned["reference"].is_string()) tuned["reference"] = std::filesystem::absolute(resolve_path(c.file, tuned["reference"])).string();
  if (tuned.contains("simulation") && tuned["simulation"].contains("plant"))
    tuned["simulation"]["plant"] = std::filesystem::absolute(resolve_path(c.file, tuned["simulation"]["plant"])).string();
  tuned["gains"] = gains_json(r.gains);
  tuned["gains"]["N"] = r.gains.N;
  write_json(dir + "/tuned_case.json", tuned);
  const std::string self = std::filesystem::read_symlink("/proc/self/exe").string();
  if (!run_program({"/bin/bash", tools + "/make_sim_figures.sh", dir + "/tuned_case.json", dir, self}))
    std::fprintf(stderr, "tune: make_sim_figures.sh failed\n");
}

}  // namespace

std::string default_case() { return std::string(RCGAIN_SOURCE_DIR) + "/data/cases/paper.json"; }

void add_tune(CLI::App& app, int& exit_code) {
  auto o = std::make_shared<TuneCliOptions>();
  CLI::App* sub = app.add_subcommand("tune", "tune, certify and verify gains (the main job; default: the paper case)");
  add_design_command_options(sub, *o, "output directory (default out/)");
  sub->add_option("--solver", o->solver, "ipopt (default: outer loop on a smooth torque surrogate) or nlopt (COBYLA on the simulated torques)")
      ->check(CLI::IsMember({"ipopt", "nlopt"}));
  sub->add_flag("--diagonal", o->diagonal, "per-joint diagonal Kp, Kd");
  sub->add_option("--target-gamma", o->target_gamma, "the paper's form: reach this gamma with the smallest lambda_min(Kd)")
      ->check(positive_number());
  sub->add_option("--kp", o->kp, "with --target-gamma: lambda_min(Kp) (default: the case's)")->check(positive_number());
  sub->add_flag("--no-plots", o->no_plots, "skip the contour and simulation figures");
  sub->add_option("--check-advice-seconds", o->check_advice_seconds,
                  "when tuning fails and a control rate would meet the necessary conditions: follow that advice (tune "
                  "again at the rate, then at 4 times it up to 1 MHz) within this many seconds before printing it "
                  "(default 120; 0: print it as necessary only)")
      ->check(in_range(0.0, 86400.0));
  sub->add_option("--beta", o->betas,
                  "search the coordinates S_ii = M_ii(q_d(0))^(-beta/2) over these beta in [0, 1] (comma-separated): the "
                  "constants of each S M S are certified (--tol, default 1e-3; --max-seconds shared, default 30 s per "
                  "beta), each tuned and verified; the verified result with the smallest gamma is written")
      ->delimiter(',')
      ->check(CLI::Range(0.0, 1.0));
  sub->callback([o, &exit_code] {
    TuneOptions to;
    Case c = read_design_case(*o, to);
    to.solver = o->solver;
    to.diagonal = o->diagonal;
    to.remedy_check_seconds = o->check_advice_seconds;
    if (o->target_gamma > 0) to.target_gamma = o->target_gamma;
    if (o->kp > 0) to.kp = o->kp;
    const bool show = progress_enabled(o->quiet);
    if (show) to.progress = [](const std::string& s) { progress_line("tune: " + s, false); };
    TuneResult r;
    if (!o->betas.empty()) {
      to.bounds.tolerance = o->bounds.tol_option->count() > 0 ? o->bounds.tol : 1e-3;
      to.bounds.max_seconds = o->bounds.max_seconds_option->count() > 0 ? o->bounds.max_seconds : 30.0 * o->betas.size();
      to.given_bounds.reset();
      const CoordinateSearch search = tune_over_coordinates(c, to, o->betas);
      clear_progress();
      print_coordinate_search(search);
      const std::size_t pick = search.best >= 0 ? static_cast<std::size_t>(search.best) : 0;
      r = search.trials[pick].result;
      const Coordinates& chosen = search.trials[pick].coordinates;
      if (search.best >= 0 && !same_scale(chosen, c.coordinates))
        std::printf("note: the gain set is for beta = %g; to verify or run it, set the case's \"coordinates\" to "
                    "{\"scale\": \"inertia\", \"beta\": %g} (and its \"bounds\" to a file of rcgain bounds --case for them)\n",
                    search.trials[pick].beta, search.trials[pick].beta);
      c = with_coordinates(c, chosen);
    } else {
      r = tune(c, to);
    }
    clear_progress();
    std::filesystem::create_directories(o->out);
    const std::string gains_file = o->out + "/certified_gains.json", attempt_file = o->out + "/closest_attempt.json";
    if (!r.success) {
      std::cout << "rcgain tune: FAILED: " << r.message << "\n";
      std::cout << failure_diagnosis(r);
      if (r.verification) std::cout << verify_text(*r.verification);
      for (const std::string& cap : r.gain_caps) std::cout << "gain limits: " << cap << "\n";
      // a stale success from an earlier run must not stand beside this failure
      std::error_code ec;
      if (std::filesystem::remove(gains_file, ec)) std::cout << "removed the earlier " << gains_file << "\n";
      if (r.have_attempt) {
        write_json(attempt_file, gainset_json(c, r));
        std::cout << "wrote the closest attempt (status \"failed\", not to be run) to " << attempt_file << "\n";
      } else {
        std::cout << "no attempt to write\n";
      }
      exit_code = kNegative;
      return;
    }
    std::filesystem::remove(attempt_file);
    write_json(o->out + "/certified_gains.json", gainset_json(c, r));
    std::cout << certificate_text(c, r.certificate);
    std::printf("solver %s: %s, %d iterations (%d outer), %.3f s\n", r.solver.solver.c_str(), r.solver.status.c_str(),
                r.solver.iterations, r.outer_iterations, r.solver.seconds);
    std::cout << verify_text(*r.verification);
    for (const std::string& cap : r.gain_caps) std::cout << "gain limits: " << cap << "\n";
    if (!r.alpha_floors.empty()) {
      std::cout << "note: the gamma-optimal alpha left the tracking error unconverged within the run; alpha's lower end "
                   "was raised to";
      for (double a : r.alpha_floors) std::cout << " " << a;
      std::cout << " (alpha sets how fast the memory learns: z0' = qd~ + alpha q~)\n";
    }
    for (const std::string& g : r.at_box)
      std::cout << "note: lambda_min(" << g << ") sits at its upper end: the torque limits do not bind it, and gamma "
                   "falls as the gains grow, so only the "
                << (r.gain_caps.empty() ? "case's gain box (state \"control\": {\"rate\": Hz} to bound it by the controller)"
                                        : "gain limits above and the case's box")
                << " stop it\n";
    const bool scaled = !r.gains.coordinates.identity();
    std::printf("gains: alpha %.6g, Kp%s %.6g, Kd%s %.6g, kD1 %.6g; gamma <= %.6g\n", r.gains.alpha, scaled ? "_x" : "",
                r.gains.lambda_min_Kp_x(), scaled ? "_x" : "", r.gains.lambda_min_Kd_x(), r.gains.kD1, *r.certificate.gamma);
    if (scaled) {
      std::string kp, kd;
      for (std::size_t i = 0; i < r.gains.Kp.size(); ++i) {
        char b[64];
        std::snprintf(b, sizeof b, "%s%.4g", i ? ", " : "", r.gains.Kp[i]);
        kp += b;
        std::snprintf(b, sizeof b, "%s%.4g", i ? ", " : "", r.gains.Kd[i]);
        kd += b;
      }
      std::printf("joint-space gains (S^-1 K_x S^-1, %s): Kp = [%s], Kd = [%s]\n", r.gains.coordinates.describe().c_str(),
                  kp.c_str(), kd.c_str());
    }
    std::printf("wrote %s/certified_gains.json (%.2f s)\n", o->out.c_str(), r.seconds);
    if (!o->no_plots) write_plots(o->out, c, r, o->quiet);
    exit_code = kOk;
  });
}

}  // namespace rcgain::cli

namespace rcgain::cli {

// rcgain design CASE --kp V --target-gamma G [--constants certified|reported] [--solver ipopt|nlopt]
//   [--margin M] [--json OUT]: the paper's design step alone (no simulation): the smallest λm{Kd}
//   and its α that reach γ ≤ G at λm{Kp} = V.
void add_design(CLI::App& app, int& exit_code) {
  struct Opts {
    std::string case_file, constants = "certified", solver = "ipopt", json;
    double kp = 0, gamma = 0, margin = 0;
    BoundsSource bounds;
    bool quiet = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand("design", "the paper's design step: smallest lambda_min(Kd) reaching a target gamma at fixed Kp");
  sub->add_option("case", o->case_file, "case file (JSON)")->required();
  sub->add_option("--kp", o->kp, "lambda_min(Kp) (default: the case's)")->check(positive_number());
  sub->add_option("--target-gamma", o->gamma, "the L2 gain to reach")->required()->check(positive_number());
  sub->add_option("--constants", o->constants, "certified (default) or reported")->check(CLI::IsMember({"certified", "reported"}));
  sub->add_option("--solver", o->solver, "ipopt (default) or nlopt (SLSQP)")->check(CLI::IsMember({"ipopt", "nlopt"}));
  sub->add_option("--margin", o->margin, "relative margin on (40) (default 0, as in the paper)")->check(in_range(0.0, 1.0));
  sub->add_option("--json", o->json, "write the result here ('-' for stdout)");
  sub->add_flag("--quiet", o->quiet, "no progress on stderr");
  add_bounds_source(sub, o->bounds);
  sub->callback([o, &exit_code] {
    check_outputs({o->json});
    Case c = read_case(o->case_file);
    CertifyOptions co;
    co.source = o->constants == "reported" ? ConstantsSource::Reported : ConstantsSource::Certified;
    apply_bounds_source(o->bounds, c, o->quiet, co);
    Certificate base = certify(c, co);
    end_progress(co.bounds);
    const double kp = o->kp > 0 ? o->kp : c.gains.lambda_min_Kp_x();
    SolverSummary s = minimize_kd(base.design(), kp, o->gamma, o->margin, GainBox{}, o->solver);
    Certificate at = certify_gains(base.constants, {s.x[0], kp, s.x[1], c.gains.kD1}, co.source);
    nlohmann::json j = {{"constants_source", o->constants}, {"lambda_min_Kp", kp}, {"target_gamma", o->gamma},
                        {"alpha", s.x[0]}, {"lambda_min_Kd", s.x[1]}, {"gamma", at.gamma ? nlohmann::json(*at.gamma) : nlohmann::json(nullptr)},
                        {"c1", base.value("c1")}, {"c2", base.value("c2")},
                        {"bounds", {{"file", base.bounds_file.empty() ? nlohmann::json(nullptr) : nlohmann::json(base.bounds_file)},
                                    {"complete", base.bounds_complete()}, {"incomplete", base.incomplete_bounds()}}},
                        {"solver", {{"name", s.solver}, {"status", s.status}, {"iterations", s.iterations}, {"seconds", s.seconds}}}};
    if (!o->json.empty()) write_json(o->json, j);
    if (o->json != "-")
      std::printf("Kp = %g, gamma <= %g: alpha = %.6g, lambda_min(Kd) = %.6g (%s, %s, %d iterations)\n", kp, o->gamma, s.x[0],
                  s.x[1], s.solver.c_str(), s.status.c_str(), s.iterations);
    exit_code = s.success ? kOk : kNegative;
  });
}

}  // namespace rcgain::cli
