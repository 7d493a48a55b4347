// rcgain: tune and certify the gains of a passivity-based repetitive controller (Kasac et al. 2008).
#include <iostream>

#include <CLI/CLI.hpp>

#include "cli_common.hpp"
#include "rcgain/error.hpp"

int main(int argc, char** argv) {
  using namespace rcgain::cli;
  CLI::App app{"rcgain: certified gain tuning for passive finite-dimensional repetitive control of robot manipulators"};
  app.set_version_flag("--version", std::string("rcgain ") + RCGAIN_VERSION);
  app.require_subcommand(1);
  int exit_code = kOk;
  add_dynamics(app, exit_code);
  add_bounds(app, exit_code);
  add_certify(app, exit_code);
  add_contour(app, exit_code);
  add_simulate(app, exit_code);
  add_verify(app, exit_code);
  add_tune(app, exit_code);
  add_design(app, exit_code);
  add_pareto(app, exit_code);
  add_serve(app, exit_code);
  add_strict_flag(app);
  forbid_non_finite(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::RequiredError& e) {
    if (app.get_subcommands().empty()) {
      std::cerr << "rcgain: " << (argc > 1 ? "unknown subcommand '" + std::string(argv[1]).substr(0, 40) + "'; " : std::string())
                << "a subcommand is required: dynamics, bounds, certify, contour, simulate, verify, tune, design, pareto or serve "
                   "(rcgain --help; rcgain SUBCOMMAND --help)\n";
      return kBadInput;
    }
    app.exit(e);
    return kBadInput;
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return kBadInput;
  } catch (const rcgain::InputError& e) {
    std::cerr << "rcgain: error: " << e.what() << "\n";
    return kBadInput;
  } catch (const std::exception& e) {
    std::cerr << "rcgain: internal error: " << e.what() << "\n";
    return kInternal;
  }
  return exit_code;
}
