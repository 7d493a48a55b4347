// rcgain export-mjcf (--robot FILE | --case FILE) [--out FILE]
// The robot as MJCF (mjcf.hpp): the model rcgain simulates, for MuJoCo. With --case, the case's
// plant (its "plant" robot file when it names one) with the case's friction.
#include <iostream>

#include "cli_common.hpp"
#include "rcgain/error.hpp"
#include "rcgain/io.hpp"
#include "rcgain/mjcf.hpp"
#include "rcgain/case_simulation.hpp"
#include "rcgain/simulate.hpp"

namespace rcgain::cli {

namespace {

struct ExportMjcfOptions {
  std::string robot, case_file, out;
  bool quiet = false;
};

void run_export_mjcf(const ExportMjcfOptions& o) {
  if (o.robot.empty() == o.case_file.empty()) throw InputError("", "--robot", "give exactly one of --robot and --case");
  if (!o.out.empty() && o.out != "-") check_outputs({o.out});
  Robot robot;
  MjcfOptions mo;
  if (!o.robot.empty()) {
    robot = read_robot(o.robot);
  } else {
    const Case c = read_case(o.case_file);
    const CaseSimulation cs = case_simulation(c);
    robot = cs.plant_robot;
    mo.viscous = cs.options.friction == FrictionMode::Off ? std::vector<double>(robot.dof(), 0.0) : cs.options.Fv;
    mo.coulomb = cs.options.friction == FrictionMode::Off ? std::vector<double>(robot.dof(), 0.0) : cs.options.Fc;
  }
  print_warnings(robot);
  const MjcfExport ex = export_mjcf(robot, mo);
  if (o.out.empty() || o.out == "-") {
    std::cout << ex.xml;
  } else {
    write_file_atomic(o.out, ex.xml);
    if (!o.quiet) std::cerr << "rcgain: wrote " << o.out << " (" << robot.dof() << " joints)\n";
  }
  for (const std::string& note : ex.notes) std::cerr << "rcgain: note: " << note << "\n";
}

}  // namespace

void add_export_mjcf(CLI::App& app, int& exit_code) {
  auto opts = std::make_shared<ExportMjcfOptions>();
  CLI::App* sub = app.add_subcommand("export-mjcf", "write a robot (or a case's plant) as MJCF for MuJoCo");
  sub->add_option("--robot", opts->robot, "robot file (JSON or URDF)");
  sub->add_option("--case", opts->case_file, "case file: its plant robot, with the case's friction");
  sub->add_option("--out", opts->out, "write the MJCF here (default, or '-': stdout)");
  sub->add_flag("--quiet", opts->quiet, "no message on stderr but the model's notes");
  sub->callback([opts, &exit_code] {
    run_export_mjcf(*opts);
    exit_code = kOk;
  });
}

}  // namespace rcgain::cli
