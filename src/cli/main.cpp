// rcgain: tune and certify the gains of a passivity-based repetitive controller (Kasac et al. 2008).
#include <filesystem>
#include <iostream>
#include <string>

#include <CLI/CLI.hpp>

#include "cli_common.hpp"
#include "rcgain/error.hpp"

namespace {

/// After a parse error: an argument like "-case.json" was taken for an option. Says how to name
/// such a file when one exists by that name or the argument looks like an input file.
void hint_dash_file_names(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--") break;
    if (a.size() < 2 || a[0] != '-' || a[1] == '-') continue;
    std::error_code ec;
    const bool looks_like_file = std::filesystem::exists(a, ec) || a.find(".json") != std::string::npos || a.find(".urdf") != std::string::npos;
    if (looks_like_file)
      std::cerr << "rcgain: '" << a.substr(0, 60) << "' was read as an option; name a file that begins with '-' as ./"
                << a.substr(0, 60) << " (or put -- before it)\n";
  }
}

}  // namespace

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
  add_export_mjcf(app, exit_code);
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
                << "a subcommand is required: dynamics, bounds, certify, contour, simulate, verify, tune, design, pareto, serve or export-mjcf "
                   "(rcgain --help; rcgain SUBCOMMAND --help)\n";
      return kBadInput;
    }
    app.exit(e);
    hint_dash_file_names(argc, argv);
    return kBadInput;
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    hint_dash_file_names(argc, argv);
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
