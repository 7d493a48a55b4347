// Shared helpers of the rcgain subcommands: option parsing, printing, JSON output.
#pragma once

#include <limits>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "rcgain/bounds.hpp"
#include "rcgain/robot.hpp"
#include "rcgain/tune.hpp"

namespace rcgain {
struct Case;
struct CertifyOptions;
}  // namespace rcgain

namespace rcgain::cli {

/// Exit codes: 0 success, 1 a negative verdict (not certified, verification failed), 2 bad input,
/// 3 sound but incomplete (`bounds` stopped by --max-seconds before a tolerance: every bound is
/// still sound, the JSON is written), 4 internal error.
enum Exit { kOk = 0, kNegative = 1, kBadInput = 2, kIncomplete = 3, kInternal = 4 };

/// Parses "v1,v2,..." of finite numbers given to `option`; throws InputError naming the option.
std::vector<double> parse_list(const std::string& text, const std::string& option);

/// Writes `j` (pretty-printed, newline-terminated) atomically to `path` ("-" = stdout).
void write_json(const std::string& path, const nlohmann::json& j);

/// Progress is shown unless --quiet: on a terminal rewritten in place, otherwise one line a second
/// at most (progress_line).
bool progress_enabled(bool quiet);
/// Shows a progress line now if the rate allows (or `force`).
void progress_line(const std::string& text, bool force);
/// Clears the in-place line on a terminal (before results are printed).
void clear_progress();

/// Bound-search options that report progress on one stderr line when enabled.
BoundsOptions bounds_progress(bool quiet);
/// Clears that line.
void end_progress(const BoundsOptions& o);

/// Where certify, design and tune take their certified constants from: a bounds file
/// (`--bounds FILE`, checked against the case's robot SHA-256), a search here (`--tol`,
/// `--max-seconds`, progress unless `--quiet`), and when neither is asked for the case's own
/// bounds file (its "bounds"), else a search at the defaults.
struct BoundsSource {
  std::string file;
  double tol = 1e-6;
  double max_seconds = std::numeric_limits<double>::infinity();
  std::string form;  ///< --form: "norm" or "paper" ("": the case's "bounds_form")
  const CLI::Option* tol_option = nullptr;          ///< --tol, to tell whether it was given
  const CLI::Option* max_seconds_option = nullptr;  ///< --max-seconds
  /// --tol or --max-seconds was given: a search is asked for.
  bool search_asked() const {
    return (tol_option && tol_option->count() > 0) || (max_seconds_option && max_seconds_option->count() > 0);
  }
};
void add_bounds_source(CLI::App* sub, BoundsSource& s);
/// Fills co.bounds (with progress unless quiet) or co.given_bounds from `s` for case `c`.
void apply_bounds_source(const BoundsSource& s, const Case& c, bool quiet, CertifyOptions& co);

/// What tune, pareto and serve share: the case (default the paper's), the output directory, the
/// margin on (38)-(40), the torque margin, the constants' source and where certified constants
/// come from, and --quiet.
struct DesignCommandOptions {
  std::string case_file, constants = "certified", out = "out";
  double margin = 0.01, torque_margin = -1;
  BoundsSource bounds;
  bool quiet = false;
};
void add_design_command_options(CLI::App* sub, DesignCommandOptions& o, const std::string& out_help);
/// Checks the output directory before any work, reads the case and sets `to`'s margins, constants
/// source and bounds from `o`.
Case read_design_case(const DesignCommandOptions& o, TuneOptions& to);

/// Adds to every option of every subcommand that takes a value (file and output options aside) a
/// check that any number in it is finite: "nan" and "inf" pass CLI11's range checks (every
/// comparison with NaN is false), then would be used or ignored.
void forbid_non_finite(CLI::App& app);

/// `--strict`, accepted after any subcommand: refuse robots the reader accepts with a warning.
/// Set while parsing, read by the subcommands' callbacks (which run after parsing).
const RobotReadOptions& robot_read_options();
void add_strict_flag(CLI::App& app);
/// Prints the robot's warnings on stderr ("rcgain: warning: file: pointer: reason"), quiet or not.
void print_warnings(const Robot& robot);
/// load_robot / load_case with --strict applied and the warnings printed.
Robot read_robot(const std::string& path);
Case read_case(const std::string& path);

/// Option checks whose messages print numbers in %g (CLI11's own print the largest double in
/// full): "must be between LO and HI", "must be > 0", "must be >= 0".
CLI::Validator in_range(double lo, double hi);
CLI::Validator positive_number();
CLI::Validator nonnegative_number();

/// Before any work: every non-empty output path can be written (check_writable) and no two are
/// the same file; InputError naming the path otherwise.
void check_outputs(const std::vector<std::string>& paths);
/// An output directory (tune --out): an existing writable directory, or creatable under the
/// nearest existing ancestor.
void check_output_directory(const std::string& dir);

/// `--rate HZ`: the controller's sample rate for the simulations (0: continuous; unset, left < 0:
/// the case's "control": {"rate"}).
void add_rate_option(CLI::App* sub, double& rate);

/// Runs a program with an argument vector (posix_spawn, no shell: no user text is ever parsed as
/// a command, whatever characters the paths hold); true when it exits 0. Output to /dev/null when
/// `silent`.
bool run_program(const std::vector<std::string>& args, bool silent = false);
/// /usr/bin/python3 can import matplotlib (the plotting scripts in tools/ need it).
bool have_matplotlib();

/// Each subcommand adds itself to the app; its callback sets `exit_code`.
void add_dynamics(CLI::App& app, int& exit_code);
void add_bounds(CLI::App& app, int& exit_code);
void add_certify(CLI::App& app, int& exit_code);
void add_contour(CLI::App& app, int& exit_code);
void add_simulate(CLI::App& app, int& exit_code);
void add_verify(CLI::App& app, int& exit_code);
void add_tune(CLI::App& app, int& exit_code);
void add_design(CLI::App& app, int& exit_code);
void add_pareto(CLI::App& app, int& exit_code);
void add_serve(CLI::App& app, int& exit_code);
void add_export_mjcf(CLI::App& app, int& exit_code);
/// data/cases/paper.json of the source tree (tune and pareto default to it).
std::string default_case();

}  // namespace rcgain::cli
