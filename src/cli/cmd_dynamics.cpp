// rcgain dynamics --robot FILE --q v1,... [--qd v1,...] [--json OUT]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>

#include "cli_common.hpp"
#include "rcgain/dynamics.hpp"
#include "rcgain/error.hpp"
#include "rcgain/model.hpp"
#include "rcgain/robot.hpp"

namespace rcgain::cli {

namespace {

struct DynamicsOptions {
  std::string robot, q, qd, json;
  bool quiet = false;
};

void run_dynamics(const DynamicsOptions& o) {
  check_outputs({o.json});
  Robot robot = read_robot(o.robot);
  const int n = robot.dof();
  std::vector<double> q = parse_list(o.q, "--q");
  std::vector<double> qd = o.qd.empty() ? std::vector<double>(n, 0.0) : parse_list(o.qd, "--qd");
  if (static_cast<int>(q.size()) != n)
    throw InputError("", "--q", "expected " + std::to_string(n) + " values for " + robot.name + ", got " + std::to_string(q.size()));
  if (static_cast<int>(qd.size()) != n)
    throw InputError("", "--qd", "expected " + std::to_string(n) + " values for " + robot.name + ", got " + std::to_string(qd.size()));

  Model model = build_model(robot);
  Data data(n);
  std::vector<double> M = mass_matrix(model, data, q.data());
  std::vector<double> cqd = coriolis_times_qd(model, data, q.data(), qd.data());
  std::vector<double> g = gravity_torque(model, data, q.data());
  // a state this large overflows (C(q, qd)qd is quadratic in qd): refused, never printed as inf or nan
  auto finite = [](const std::vector<double>& v) { return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); }); };
  if (!finite(M) || !finite(g)) throw InputError("", "--q", "M(q) or g(q) is not finite at this q (outside double range)");
  if (!finite(cqd)) throw InputError("", "--qd", "C(q, qd)qd is not finite at this qd: it overflows double range");

  nlohmann::json j;
  j["robot"] = robot.name;
  j["q"] = q;
  j["qd"] = qd;
  j["M"] = nlohmann::json::array();
  for (int i = 0; i < n; ++i) j["M"].push_back(std::vector<double>(M.begin() + i * n, M.begin() + (i + 1) * n));
  j["C_qd"] = cqd;
  j["g"] = g;
  if (!o.json.empty()) write_json(o.json, j);
  if (o.json == "-") return;

  std::printf("robot %s (%d joints, %s)\n", robot.name.c_str(), n, robot.source.c_str());
  auto row = [](const char* label, const double* v, int len) {
    std::printf("%-10s", label);
    for (int k = 0; k < len; ++k) std::printf(" %14.8g", v[k]);
    std::printf("\n");
  };
  row("q [rad]", q.data(), n);
  row("qd [rad/s]", qd.data(), n);
  std::printf("M(q) [kg m^2]\n");
  for (int i = 0; i < n; ++i) row("", M.data() + i * n, n);
  row("C(q,qd)qd", cqd.data(), n);
  row("g(q) [Nm]", g.data(), n);
}

}  // namespace

void add_dynamics(CLI::App& app, int& exit_code) {
  auto opts = std::make_shared<DynamicsOptions>();
  CLI::App* sub = app.add_subcommand("dynamics", "M(q), C(q,qd)qd and g(q) of a robot at one state");
  sub->add_option("--robot", opts->robot, "robot file (JSON or URDF)")->required();
  sub->add_option("--q", opts->q, "joint positions, rad: v1,v2,...")->required();
  sub->add_option("--qd", opts->qd, "joint velocities, rad/s (default 0)");
  sub->add_option("--json", opts->json, "write JSON {M, C_qd, g} to this file ('-' for stdout)");
  sub->add_flag("--quiet", opts->quiet, "no progress on stderr (dynamics shows none; accepted everywhere)");
  sub->callback([opts, &exit_code] {
    run_dynamics(*opts);
    exit_code = kOk;
  });
}

}  // namespace rcgain::cli
