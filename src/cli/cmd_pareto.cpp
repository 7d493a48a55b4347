// rcgain pareto [CASE] [--out DIR] [--points K] [--grid G] [--max-evals N] [--threads T]
//   [--margin M] [--torque-margin M] [--constants certified|reported] [--no-agreement] [--no-plots]
//   [--quiet] [--bounds FILE | --tol T --max-seconds S]
// Writes DIR/pareto.json (the front, every point with its gain set) and DIR/pareto/point-KK.json
// (each point's gain set alone, as tune writes it: loadable by verify and the controller), all
// committed together; then DIR/pareto.png and .svg (tools/plot_pareto.py).
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "cli_common.hpp"
#include "rcgain/json_field.hpp"
#include "rcgain/io.hpp"
#include "rcgain/pareto.hpp"

namespace rcgain::cli {

namespace {

struct ParetoCliOptions : DesignCommandOptions {
  int points = 10, grid = 5, max_evals = 40, threads = 0;
  bool no_agreement = false, no_plots = false;
};

std::string point_file(const std::string& out, std::size_t k) {
  char name[64];
  std::snprintf(name, sizeof name, "point-%02zu.json", k + 1);
  return out + "/pareto/" + name;
}

}  // namespace

void add_pareto(CLI::App& app, int& exit_code) {
  auto o = std::make_shared<ParetoCliOptions>();
  CLI::App* sub = app.add_subcommand("pareto", "the front of certified, verified gain sets trading gamma against the tracking error");
  add_design_command_options(sub, *o, "output directory (default out/): pareto.json, pareto/point-KK.json, pareto.png/.svg");
  sub->add_option("--points", o->points, "gamma caps, both ends included (default 10)")->check(CLI::Range(2, 100));
  sub->add_option("--grid", o->grid, "starting-grid values per axis of alpha and lambda_min(Kp) (default 5)")->check(CLI::Range(2, 20));
  sub->add_option("--max-evals", o->max_evals, "COBYLA evaluations (simulations) per gamma cap (default 40)")->check(CLI::Range(5, 10000));
  sub->add_option("--threads", o->threads, "threads (default 0: every core)")->check(CLI::Range(0, 256));
  sub->add_flag("--no-agreement", o->no_agreement, "verify each point without the RK4 agreement run and the L2 measurement (faster)");
  sub->add_flag("--no-plots", o->no_plots, "skip the figure");
  sub->callback([o, &exit_code] {
    ParetoOptions po;
    Case c = read_design_case(*o, po.tune);
    po.points = o->points;
    po.grid = o->grid;
    po.max_evals = o->max_evals;
    po.threads = o->threads;
    po.verify_agreement = !o->no_agreement;
    if (progress_enabled(o->quiet)) po.tune.progress = [](const std::string& s) { progress_line("pareto: " + s, false); };
    ParetoResult r = pareto(c, po);
    clear_progress();
    if (r.points.empty()) {
      std::cout << "rcgain pareto: FAILED: " << r.message << "\n";
      if (r.diagnosis.infeasible()) std::cout << r.diagnosis.text();
      exit_code = kNegative;
      return;
    }
    std::filesystem::create_directories(o->out + "/pareto");
    const nlohmann::json j = pareto_json(c, r);
    std::vector<std::pair<std::string, std::string>> files{{o->out + "/pareto.json", dump_json(j, 2) + "\n"}};
    for (std::size_t k = 0; k < j["points"].size(); ++k) files.push_back({point_file(o->out, k), dump_json(j["points"][k]["gain_set"], 2) + "\n"});
    write_files_atomic(files);
    // a longer front from an earlier run must not leave its extra points beside this one
    for (std::size_t k = j["points"].size(); std::filesystem::exists(point_file(o->out, k)); ++k) std::filesystem::remove(point_file(o->out, k));
    std::printf("%-4s %-18s %12s %12s %10s %10s %10s  %s\n", "", "role", "gamma", "error rad", "alpha", "Kp", "Kd", "peak |u|/tau_max");
    for (std::size_t k = 0; k < r.points.size(); ++k) {
      const ParetoPoint& p = r.points[k];
      std::printf("%-4zu %-18s %12.6g %12.4e %10.4g %10.5g %10.5g ", k + 1, p.role.c_str(),
                  p.result.certificate.gamma ? *p.result.certificate.gamma : p.candidate.gamma, p.error, p.candidate.alpha,
                  p.candidate.kp, p.candidate.kd);
      for (double f : p.torque_fraction) std::printf(" %.3f", f);
      std::printf("  %s", p.result.success ? "certified" : "FAILED");
      if (p.result.verification && p.result.verification->control_rate > 0)
        std::printf(", sampled at %g Hz: %s", p.result.verification->control_rate, p.result.verification->pass() ? "pass" : "fail");
      std::printf("\n");
    }
    for (const std::string& cap : r.gain_caps) std::cout << "gain limits: " << cap << "\n";
    std::printf("%s (%.1f s)\n", r.message.c_str(), r.seconds);
    std::printf("wrote %s/pareto.json and %zu gain sets in %s/pareto/\n", o->out.c_str(), r.points.size(), o->out.c_str());
    if (!o->no_plots) {
      const std::string script = std::string(RCGAIN_SOURCE_DIR) + "/tools/plot_pareto.py";
      if (!have_matplotlib()) {
        if (!o->quiet) std::fprintf(stderr, "pareto: plot skipped (needs /usr/bin/python3 with matplotlib)\n");
      } else if (!run_program({"/usr/bin/python3", script, o->out + "/pareto.json", o->out + "/pareto"})) {
        std::fprintf(stderr, "pareto: plot_pareto.py failed\n");
      } else {
        std::printf("wrote %s/pareto.png and %s/pareto.svg\n", o->out.c_str(), o->out.c_str());
      }
    }
    exit_code = r.success ? kOk : kNegative;
  });
}

}  // namespace rcgain::cli
