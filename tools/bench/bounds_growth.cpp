// One run of the certified bound search for the growth table of reports/benchmarks.md:
// a random robot of the tests' own generator (tests/random_robots.hpp, the soundness tests' and
// the campaign's) or a robot file, all six constants at one tolerance within one time limit.
// Prints a JSON object: wall time, peak resident memory of this process (getrusage, so one
// process per run: tools/bench/bounds_growth.sh), and each constant's bound, attained value,
// gap, completion and time.
//
//   bounds_growth (--n N --seed S | --robot FILE) --tol T --max-seconds L
#include <chrono>
#include <cstdio>
#include <iostream>
#include <random>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <sys/resource.h>

#include "random_robots.hpp"
#include "rcgain/bounds.hpp"
#include "rcgain/io.hpp"

int main(int argc, char** argv) {
  CLI::App app{"one bound search of the growth table"};
  int n = 0;
  unsigned seed = 1;
  std::string robot_file;
  double tol = 1e-3, max_seconds = 60;
  app.add_option("--n", n, "joints of the random robot")->check(CLI::Range(1, 12));
  app.add_option("--seed", seed, "its generator's seed");
  app.add_option("--robot", robot_file, "a robot file instead")->check(CLI::ExistingFile);
  app.add_option("--tol", tol, "relative tolerance")->check(CLI::Range(1e-12, 1.0));
  app.add_option("--max-seconds", max_seconds, "time limit of the whole search")->check(CLI::PositiveNumber);
  CLI11_PARSE(app, argc, argv);
  if ((n > 0) == !robot_file.empty()) {
    std::cerr << "bounds_growth: give either --n (with --seed) or --robot\n";
    return 2;
  }
  const auto t0 = std::chrono::steady_clock::now();
  rcgain::Robot robot;
  rcgain::BoundsReport r;
  try {
    if (n > 0) {
      std::mt19937 rng(seed);
      robot = rcgain::test::random_robot(rng, n);
    } else {
      robot = rcgain::load_robot(robot_file);
    }
    rcgain::BoundsOptions o;
    o.form = rcgain::BoundForm::Paper;
    o.tolerance = tol;
    o.max_seconds = max_seconds;
    r = rcgain::compute_bounds(robot, o);
  } catch (const std::exception& e) {  // a bad robot file: its message (file, pointer, reason)
    std::cerr << "bounds_growth: " << e.what() << "\n";
    return 2;
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  nlohmann::json j = {{"robot", n > 0 ? "random" : robot_file},
                      {"n", static_cast<int>(robot.joints.size())},
                      {"seed", n > 0 ? nlohmann::json(seed) : nlohmann::json(nullptr)},
                      {"payload", robot.payload.present},
                      {"tolerance", tol},
                      {"max_seconds", max_seconds},
                      {"seconds", wall},
                      {"peak_rss_mb", ru.ru_maxrss / 1024.0},
                      {"complete", r.complete()}};
  for (const auto& c : r.constants)
    j["constants"][c.name] = {{"bound", c.bound}, {"attained", c.attained}, {"gap", c.gap},
                              {"complete", c.complete}, {"seconds", c.seconds}, {"boxes", c.boxes}};
  std::cout << j.dump() << "\n";
  return 0;
}
