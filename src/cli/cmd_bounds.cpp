// rcgain bounds --robot FILE [--form norm|paper] [--tol X] [--max-seconds S] [--threads N] [--method trig|dynamics] [--json OUT] [--quiet]
#include <cmath>
#include <cstdio>
#include <iostream>

#include "cli_common.hpp"
#include "rcgain/bounds.hpp"
#include "rcgain/bounds_json.hpp"
#include "rcgain/error.hpp"
#include "rcgain/io.hpp"
#include "rcgain/robot.hpp"

namespace rcgain::cli {

namespace {

struct BoundsCliOptions {
  std::string robot, json;
  double tol = 1e-6;
  double max_seconds = std::numeric_limits<double>::infinity();
  int threads = 0;
  std::string method = "trig";
  std::string form = "norm";
  double lambda_min_tol = 0;
  bool quiet = false;
};

}  // namespace

void print_bounds_table(const BoundsReport& r) {
  std::printf("%-14s %18s %18s %10s %9s %8s  %s\n", "constant", "certified", "attained", "gap", "boxes", "seconds", "at q");
  for (const auto& c : r.constants) {
    std::string at;
    for (double x : c.at_q) at += (at.empty() ? "" : ", ") + std::to_string(x).substr(0, 7);
    std::printf("%-14s %2s %15.9g %18.9g %10.2e %9ld %8.3f  [%s]%s\n", c.name.c_str(), c.is_lower ? ">=" : "<=", c.bound,
                c.attained, c.gap, c.boxes, c.seconds, at.c_str(), c.complete ? "" : "  (tolerance not met)");
  }
  std::printf("form %s: kg, kM, kc1, kc2 are %s\n", to_string(r.form), form_summary(r.form));
  std::printf("tolerance %.1e, %s, %.3f s\n", r.tolerance, r.complete() ? "complete" : "INCOMPLETE (tolerance not met within the time limit; bounds sound)", r.seconds);
}

void add_bounds(CLI::App& app, int& exit_code) {
  auto o = std::make_shared<BoundsCliOptions>();
  CLI::App* sub = app.add_subcommand("bounds", "certified bound constants kg, kM, kc1, kc2, lambda_max(M), lambda_min(M)");
  sub->add_option("--robot", o->robot, "robot file (JSON or URDF)")->required();
  sub->add_option("--tol", o->tol, "relative gap at which each search stops (default 1e-6; 1e-12 to 1)")->check(in_range(1e-12, 1.0));
  sub->add_option("--max-seconds", o->max_seconds, "time budget of the whole command (set-up included); the bounds stay sound")->check(positive_number());
  sub->add_option("--threads", o->threads, "worker threads (default: all cores; at most 256)")->check(in_range(0, kMaxThreads));
  sub->add_option("--method", o->method,
                  "trig (default: trigonometric-polynomial form, Taylor boxes) or dynamics (interval dynamics, mean-value "
                  "forms; slower, an independent check)")
      ->check(CLI::IsMember({"trig", "dynamics"}));
  sub->add_option("--form", o->form,
                  "norm (default: Frobenius norms of dg/dq, dM/dq, c, dc/dq) or paper (n^k times the "
                  "largest entry, the paper's (8)-(9)); both satisfy Property 2, norm is never larger")
      ->check(CLI::IsMember({"norm", "paper"}));
  sub->add_option("--lambda-min-tol", o->lambda_min_tol,
                  "search lambda_min(M) to this tolerance (default: only prove M(q) > 0, all the certificate needs)")
      ->check(in_range(1e-12, 1.0));
  sub->add_option("--json", o->json, "write the JSON report here ('-' for stdout)");
  sub->add_flag("--quiet", o->quiet, "no progress on stderr");
  sub->callback([o, &exit_code] {
    std::string text = read_file(o->robot);
    Robot robot = parse_robot(text, o->robot);  // the bytes hashed are the bytes parsed
    apply_strictness(robot, robot_read_options());
    print_warnings(robot);
    BoundsOptions bo = bounds_progress(o->quiet);
    bo.tolerance = o->tol;
    bo.max_seconds = o->max_seconds;
    bo.threads = o->threads;
    bo.method = o->method == "dynamics" ? BoundMethod::IntervalDynamics : BoundMethod::Trigonometric;
    bo.form = bound_form_from_string(o->form);
    if (o->lambda_min_tol > 0) bo.lambda_min_tolerance = o->lambda_min_tol;
    if (!o->json.empty()) check_writable(o->json);
    BoundsReport r = compute_bounds(robot, bo);
    end_progress(bo);
    if (!o->json.empty()) write_json(o->json, bounds_json(robot, text, r));
    if (o->json != "-") print_bounds_table(r);
    exit_code = kOk;
    if (!r.complete()) {
      // sound but incomplete: the JSON is written, the exit code says so (README, exit codes)
      std::string list;
      for (const std::string& name : r.incomplete())
        list += " " + name + " (gap " + std::to_string(r.get(name).gap).substr(0, 8) + ")";
      std::fprintf(stderr, "rcgain bounds: incomplete within --max-seconds:%s; every bound is sound (exit 3)\n", list.c_str());
      exit_code = kIncomplete;
    }
  });
}

}  // namespace rcgain::cli
