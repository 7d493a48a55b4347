// rcgain bounds --robot FILE | --case FILE [--scale S1,...,Sn] [--form norm|paper] [--tol X] [--max-seconds S] [--threads N] [--method trig|dynamics] [--json OUT] [--quiet]
#include <cmath>
#include <filesystem>
#include <cstdio>
#include <iostream>

#include "cli_common.hpp"
#include "rcgain/bounds.hpp"
#include "rcgain/bounds_json.hpp"
#include "rcgain/case.hpp"
#include "rcgain/error.hpp"
#include "rcgain/io.hpp"
#include "rcgain/robot.hpp"

namespace rcgain::cli {

namespace {

struct BoundsCliOptions {
  std::string robot, case_file, json;
  std::vector<double> scale;
  double tol = 1e-6;
  double max_seconds = std::numeric_limits<double>::infinity();
  int threads = 0;
  std::string method = "trig";
  std::string form;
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
  std::printf("coordinates %s\n", r.coordinates.describe().c_str());
  std::printf("tolerance %.1e, %s, %.3f s\n", r.tolerance, r.complete() ? "complete" : "INCOMPLETE (tolerance not met within the time limit; bounds sound)", r.seconds);
}

void add_bounds(CLI::App& app, int& exit_code) {
  auto o = std::make_shared<BoundsCliOptions>();
  CLI::App* sub = app.add_subcommand("bounds", "certified bound constants kg, kM, kc1, kc2, lambda_max(M), lambda_min(M)");
  CLI::Option* robot_option = sub->add_option("--robot", o->robot, "robot file (JSON or URDF)");
  CLI::Option* from_case =
      sub->add_option("--case", o->case_file,
                      "take the robot, the form (\"bounds_form\") and the coordinates (\"coordinates\") from this case "
                      "file (its own \"bounds\" file is not read: this computes it)");
  robot_option->excludes(from_case);
  sub->add_option("--scale", o->scale,
                  "the constants of the model in x = S^-1 q for S = diag(S1, ..., Sn) (n positive numbers; default: the "
                  "case's coordinates, else S = I)")
      ->delimiter(',')
      ->excludes(from_case);
  sub->add_option("--tol", o->tol, "relative gap at which each search stops (default 1e-6; 1e-12 to 1)")->check(in_range(1e-12, 1.0));
  sub->add_option("--max-seconds", o->max_seconds, "time budget of the whole command (set-up included); the bounds stay sound")->check(positive_number());
  sub->add_option("--threads", o->threads, "worker threads (default: all cores; at most 256)")->check(in_range(0, kMaxThreads));
  sub->add_option("--method", o->method,
                  "trig (default: trigonometric-polynomial form, Taylor boxes) or dynamics (interval dynamics, mean-value "
                  "forms; slower, an independent check)")
      ->check(CLI::IsMember({"trig", "dynamics"}));
  sub->add_option("--form", o->form,
                  "norm (default, or the case's \"bounds_form\": Frobenius norms of dg/dq, dM/dq, c, dc/dq) or paper (n^k times the "
                  "largest entry, the paper's (8)-(9)); both satisfy Property 2, norm is never larger")
      ->check(CLI::IsMember({"norm", "paper"}));
  sub->add_option("--lambda-min-tol", o->lambda_min_tol,
                  "search lambda_min(M) to this tolerance (default: only prove M(q) > 0, all the certificate needs)")
      ->check(in_range(1e-12, 1.0));
  sub->add_option("--json", o->json, "write the JSON report here ('-' for stdout)");
  sub->add_flag("--quiet", o->quiet, "no progress on stderr");
  sub->callback([o, &exit_code] {
    if (o->robot.empty() && o->case_file.empty()) throw InputError("", "--robot", "give --robot FILE or --case FILE");
    std::string text;
    Robot robot;
    BoundsOptions bo = bounds_progress(o->quiet);
    BoundForm form = BoundForm::Norm;
    if (!o->case_file.empty()) {
      nlohmann::json doc = parse_json(read_file(o->case_file), o->case_file);
      if (doc.is_object()) doc.erase("bounds");  // the file this computes; it may not exist yet or be stale
      const Case c = case_from_json(doc, o->case_file, std::filesystem::path(o->case_file).parent_path().string(),
                                    robot_read_options());
      robot = c.robot;
      text = read_file(c.robot_file);
      form = c.bounds_form;
      bo.coordinates = c.coordinates;
    } else {
      text = read_file(o->robot);
      robot = parse_robot(text, o->robot);  // the bytes hashed are the bytes parsed
      apply_strictness(robot, robot_read_options());
      if (!o->scale.empty()) {
        if (static_cast<int>(o->scale.size()) != robot.dof())
          throw InputError("", "--scale", "needs one value per joint (" + std::to_string(robot.dof()) + "), got " +
                                              std::to_string(o->scale.size()));
        for (double v : o->scale)
          if (!(v > 0) || !std::isfinite(v)) throw InputError("", "--scale", "every value must be a positive finite number");
        bo.coordinates = explicit_coordinates(o->scale);
      }
    }
    print_warnings(robot);
    bo.tolerance = o->tol;
    bo.max_seconds = o->max_seconds;
    bo.threads = o->threads;
    bo.method = o->method == "dynamics" ? BoundMethod::IntervalDynamics : BoundMethod::Trigonometric;
    bo.form = o->form.empty() ? form : bound_form_from_string(o->form);
    if (o->lambda_min_tol > 0) bo.lambda_min_tolerance = o->lambda_min_tol;
    if (!o->json.empty()) check_writable(o->json);
    BoundsReport r = compute_bounds(robot, bo);
    end_progress(bo);
    if (!o->json.empty()) write_json(o->json, bounds_json(robot, text, r));
    if (o->json != "-") print_bounds_table(r);
    exit_code = kOk;
    if (!r.complete()) {
      // sound but incomplete: the JSON is written, the exit code says so (exit code 3)
      std::string list;
      for (const std::string& name : r.incomplete())
        list += " " + name + " (gap " + std::to_string(r.get(name).gap).substr(0, 8) + ")";
      std::fprintf(stderr, "rcgain bounds: incomplete within --max-seconds:%s; every bound is sound (exit 3)\n", list.c_str());
      exit_code = kIncomplete;
    }
  });
}

}  // namespace rcgain::cli
