// rcgain bounds --robot FILE [--tol X] [--max-seconds S] [--threads N] [--json OUT] [--quiet]
#include <cmath>
#include <cstdio>
#include <iostream>

#include "cli_common.hpp"
#include "rcgain/bounds.hpp"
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
  bool quiet = false;
};

nlohmann::json constant_json(const BoundConstant& c) {
  nlohmann::json j;
  j[c.is_lower ? "lower" : "upper"] = c.bound;
  j["attained"] = c.attained;
  j["at_q"] = c.at_q;
  j["gap"] = c.gap;
  j["complete"] = c.complete;
  j["boxes"] = c.boxes;
  j["seconds"] = c.seconds;
  j["free_joints"] = c.free_joints;
  if (c.at_mass != 0) j["at_payload_mass"] = c.at_mass;
  return j;
}

}  // namespace

nlohmann::json bounds_json(const Robot& robot, const std::string& robot_text, const BoundsReport& r) {
  nlohmann::json j;
  j["schema_version"] = 1;
  j["tool"] = {{"name", "rcgain"}, {"version", RCGAIN_VERSION}};
  j["robot"] = {{"name", robot.name}, {"file", robot.source}, {"sha256", sha256_hex(robot_text)}};
  j["method"] = "interval branch and bound over [-pi, pi]^n, mean-value forms in interval-gradient arithmetic";
  nlohmann::json cs = nlohmann::json::object();
  for (const auto& c : r.constants) cs[c.name] = constant_json(c);
  j["constants"] = cs;
  j["tolerance"] = r.tolerance;
  j["complete"] = r.complete();
  j["seconds"] = r.seconds;
  return j;
}

void print_bounds_table(const BoundsReport& r) {
  std::printf("%-14s %18s %18s %10s %9s %8s  %s\n", "constant", "certified", "attained", "gap", "boxes", "seconds", "at q");
  for (const auto& c : r.constants) {
    std::string at;
    for (double x : c.at_q) at += (at.empty() ? "" : ", ") + std::to_string(x).substr(0, 7);
    std::printf("%-14s %2s %15.9g %18.9g %10.2e %9ld %8.3f  [%s]%s\n", c.name.c_str(), c.is_lower ? ">=" : "<=", c.bound,
                c.attained, c.gap, c.boxes, c.seconds, at.c_str(), c.complete ? "" : "  (stopped early)");
  }
  std::printf("tolerance %.1e, %s, %.3f s\n", r.tolerance, r.complete() ? "complete" : "INCOMPLETE (time limit)", r.seconds);
}

void add_bounds(CLI::App& app, int& exit_code) {
  auto o = std::make_shared<BoundsCliOptions>();
  CLI::App* sub = app.add_subcommand("bounds", "certified bound constants kg, kM, kc1, kc2, lambda_max(M), lambda_min(M)");
  sub->add_option("--robot", o->robot, "robot file (JSON or URDF)")->required();
  sub->add_option("--tol", o->tol, "relative gap at which each search stops (default 1e-6)")->check(CLI::PositiveNumber);
  sub->add_option("--max-seconds", o->max_seconds, "time limit per constant; the bounds stay sound")->check(CLI::PositiveNumber);
  sub->add_option("--threads", o->threads, "worker threads (default: all cores)")->check(CLI::NonNegativeNumber);
  sub->add_option("--json", o->json, "write the JSON report here ('-' for stdout)");
  sub->add_flag("--quiet", o->quiet, "no progress on stderr");
  sub->callback([o, &exit_code] {
    std::string text = read_file(o->robot);
    Robot robot = load_robot(o->robot);
    BoundsOptions bo;
    bo.tolerance = o->tol;
    bo.max_seconds = o->max_seconds;
    bo.threads = o->threads;
    if (progress_enabled(o->quiet))
      bo.progress = [](const std::string& name, double u, double a, std::size_t open) {
        std::fprintf(stderr, "\r%-13s bound %.9g attained %.9g open boxes %zu   ", name.c_str(), u, a, open);
      };
    BoundsReport r = compute_bounds(robot, bo);
    if (bo.progress) std::fprintf(stderr, "\r%80s\r", "");
    if (!o->json.empty()) write_json(o->json, bounds_json(robot, text, r));
    if (o->json != "-") print_bounds_table(r);
    exit_code = kOk;
  });
}

}  // namespace rcgain::cli
