#include "cli_common.hpp"
#include "rcgain/json_field.hpp"

#include <cmath>
#include <memory>
#include <map>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <set>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <sstream>

#include <cerrno>
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include "rcgain/bounds_json.hpp"
#include "rcgain/bounds_spot_check.hpp"
#include "rcgain/case.hpp"
#include "rcgain/certificate.hpp"
#include "rcgain/error.hpp"
#include "rcgain/io.hpp"

namespace rcgain::cli {

std::vector<double> parse_list(const std::string& text, const std::string& option) {
  std::vector<double> v;
  std::stringstream s(text);
  std::string item;
  while (std::getline(s, item, ',')) {
    std::size_t used = 0;
    double x = 0;
    try {
      x = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    while (used < item.size() && std::isspace(static_cast<unsigned char>(item[used]))) ++used;
    if (used == 0 || used != item.size() || !std::isfinite(x))
      throw InputError("", option, "\"" + item + "\" is not a finite number (expected a comma-separated list)");
    v.push_back(x);
  }
  if (v.empty()) throw InputError("", option, "expected a comma-separated list of numbers");
  return v;
}

void write_json(const std::string& path, const nlohmann::json& j) { write_file_atomic(path, dump_json(j, 2) + "\n"); }

namespace {

/// The option's text as a number, or nullopt.
std::optional<double> option_number(const std::string& text) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0') return std::nullopt;
  return v;
}

std::string g_format(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

}  // namespace

CLI::Validator in_range(double lo, double hi) {
  return CLI::Validator(
      [lo, hi](std::string& text) -> std::string {
        const auto v = option_number(text);
        if (!v) return "'" + text.substr(0, 40) + "' is not a number";
        if (!(*v >= lo && *v <= hi)) return "must be between " + g_format(lo) + " and " + g_format(hi) + ", got " + g_format(*v);
        return "";
      },
      "[" + g_format(lo) + ", " + g_format(hi) + "]");
}

CLI::Validator positive_number() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        const auto v = option_number(text);
        if (!v) return "'" + text.substr(0, 40) + "' is not a number";
        if (!(*v > 0)) return "must be > 0, got " + g_format(*v);
        return "";
      },
      "> 0");
}

CLI::Validator nonnegative_number() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        const auto v = option_number(text);
        if (!v) return "'" + text.substr(0, 40) + "' is not a number";
        if (!(*v >= 0)) return "must be >= 0, got " + g_format(*v);
        return "";
      },
      ">= 0");
}

void check_outputs(const std::vector<std::string>& paths) {
  std::set<std::string> seen;
  for (const std::string& p : paths) {
    if (p.empty()) continue;
    check_writable(p);
    if (p == "-") continue;
    std::error_code ec;
    const std::string key = std::filesystem::weakly_canonical(p, ec).string();
    if (!seen.insert(ec ? p : key).second) throw InputError(p, "", "given as two outputs of one command");
  }
}

void check_output_directory(const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (dir.empty()) throw InputError(dir, "--out", "an empty output directory");
  fs::path p(dir);
  if (fs::exists(p, ec)) {
    if (!fs::is_directory(p, ec)) throw InputError(dir, "--out", "exists and is not a directory");
    if (::access(p.c_str(), W_OK | X_OK) != 0) throw InputError(dir, "--out", "is not writable");
    return;
  }
  fs::path a = fs::absolute(p, ec).parent_path();
  while (!a.empty() && !fs::exists(a, ec)) a = a.parent_path();
  if (a.empty() || !fs::is_directory(a, ec)) throw InputError(dir, "--out", "cannot be created: " + a.string() + " is not a directory");
  if (::access(a.c_str(), W_OK | X_OK) != 0) throw InputError(dir, "--out", "cannot be created: " + a.string() + " is not writable");
}

bool progress_enabled(bool quiet) { return !quiet; }

namespace {

/// One progress sink per process: on a terminal one line rewritten in place (at most 10 times a
/// second); otherwise (a log, a pipe, CI) whole lines, at most one a second.
struct ProgressSink {
  bool tty = ::isatty(STDERR_FILENO) != 0;
  std::chrono::steady_clock::time_point last{};
  bool shown = false;
  bool due() {
    const auto now = std::chrono::steady_clock::now();
    if (shown && now - last < std::chrono::milliseconds(tty ? 100 : 1000)) return false;
    last = now;
    shown = true;
    return true;
  }
};
ProgressSink& sink() {
  static ProgressSink s;
  return s;
}

}  // namespace

void progress_line(const std::string& text, bool force) {
  ProgressSink& s = sink();
  if (!s.due() && !force) return;
  if (s.tty) std::fprintf(stderr, "\r%-100s", text.c_str());
  else std::fprintf(stderr, "%s\n", text.c_str());
}

BoundsOptions bounds_progress(bool quiet) {
  BoundsOptions bo;
  if (progress_enabled(quiet)) {
    // the bound shown for a constant never rises (the search's bound is monotone; a later, looser
    // report of another entry is not shown above it), with its gap to the attained value
    auto best = std::make_shared<std::map<std::string, double>>();
    bo.progress = [best](const std::string& name, double u, double a, std::size_t open) {
      // lambda_min's bound is a lower one: it never falls
      const bool lower = name.rfind("lambda_min", 0) == 0;
      auto it = best->find(name);
      if (it == best->end()) it = best->emplace(name, u).first;
      it->second = lower ? std::max(it->second, u) : std::min(it->second, u);
      const double shown = it->second;
      char buf[200];
      std::snprintf(buf, sizeof buf, "bounds: %-13s %s %.9g (attained %.9g, gap %.2e, %zu open boxes)", name.c_str(), lower ? ">=" : "<=", shown, a,
                    a != 0 ? std::fabs(shown - a) / std::fabs(a) : 0.0, open);
      progress_line(buf, false);
    };
  }
  return bo;
}

void clear_progress() {
  ProgressSink& s = sink();
  if (s.tty && s.shown) std::fprintf(stderr, "\r%100s\r", "");
  s.shown = false;
}

void end_progress(const BoundsOptions& o) {
  if (o.progress) clear_progress();
}

void add_bounds_source(CLI::App* sub, BoundsSource& s) {
  sub->add_option("--bounds", s.file, "certified constants from this rcgain bounds --json file (checked against the robot's SHA-256) instead of a new search");
  s.tol_option = sub->add_option("--tol", s.tol, "tolerance of the bound search done here (default 1e-6; given, it searches even when the case names a bounds file)")
                     ->check(in_range(1e-12, 1.0));
  s.max_seconds_option =
      sub->add_option("--max-seconds", s.max_seconds, "time budget of the bound search done here (sound but looser when it runs out)")
          ->check(positive_number());
  sub->add_option("--form", s.form,
                  "form of the bound constants: norm (Frobenius norms) or paper (n^k times the largest "
                  "entry); default: the case's \"bounds_form\", else norm")
      ->check(CLI::IsMember({"norm", "paper"}));
}

void apply_bounds_source(const BoundsSource& s, const Case& c, bool quiet, CertifyOptions& co) {
  const BoundForm form = s.form.empty() ? c.bounds_form : bound_form_from_string(s.form);
  co.form = form;
  if (!s.file.empty()) {
    co.given_bounds = load_bounds_file(s.file, c.sha256.at("robot"));
    co.bounds_file = s.file;
    check_bounds_fit(*co.given_bounds, form, c.coordinates, s.file);
    spot_check_bounds(*co.given_bounds, c.robot, s.file);
    return;
  }
  // the case's bounds file serves unless a search or another form is asked for
  if (c.bounds && !s.search_asked() && c.bounds->form == form) {
    // the case's own constants (read and checked with the case): on a 7-joint arm the default
    // search at 1e-6 runs for hours, where its bounds file answers at once
    const CertifyOptions own = case_certify_options(c);
    co.given_bounds = own.given_bounds;
    co.bounds_file = own.bounds_file;
    if (!quiet)
      std::cerr << "rcgain: certified constants from the case's bounds file " << c.bounds_file
                << " (tolerance " << c.bounds->tolerance << "; --tol or --max-seconds searches instead)\n";
    return;
  }
  co.bounds = bounds_progress(quiet);
  co.bounds.tolerance = s.tol;
  co.bounds.max_seconds = s.max_seconds;
  co.bounds.form = form;
  co.bounds.coordinates = c.coordinates;
}

void add_design_command_options(CLI::App* sub, DesignCommandOptions& o, const std::string& out_help) {
  sub->add_option("case", o.case_file, "case file (default: data/cases/paper.json)");
  sub->add_option("--margin", o.margin, "relative margin on (38)-(40) (default 0.01)")->check(in_range(0.0, 1.0));
  sub->add_option("--torque-margin", o.torque_margin, "peak |u| <= (1 - margin) tau_max (default: the case's, else 0.01)")
      ->check(in_range(0.0, 0.99));
  sub->add_option("--constants", o.constants, "certified (default) or reported")->check(CLI::IsMember({"certified", "reported"}));
  sub->add_option("--out", o.out, out_help);
  sub->add_flag("--quiet", o.quiet, "no progress on stderr");
  add_bounds_source(sub, o.bounds);
}

Case read_design_case(const DesignCommandOptions& o, TuneOptions& to) {
  check_output_directory(o.out);
  Case c = read_case(o.case_file.empty() ? default_case() : o.case_file);
  CertifyOptions co;
  apply_bounds_source(o.bounds, c, o.quiet, co);
  to.bounds = co.bounds;
  to.form = co.form;
  to.given_bounds = co.given_bounds;
  to.bounds_file = co.bounds_file;
  to.margin = o.margin;
  to.torque_margin = o.torque_margin;
  to.constants = o.constants == "reported" ? ConstantsSource::Reported : ConstantsSource::Certified;
  return c;
}

namespace {
RobotReadOptions g_robot_read_options;  // the parsed --strict; one parse per process
}  // namespace

const RobotReadOptions& robot_read_options() { return g_robot_read_options; }

void add_rate_option(CLI::App* sub, double& rate) {
  sub->add_option("--rate", rate,
                  "controller sample rate, Hz, torque held between samples (0: continuous; default: the case's control.rate, "
                  "else continuous)")
      ->check(in_range(0.0, 1e6));
}

void add_strict_flag(CLI::App& app) {
  app.add_flag("--strict", g_robot_read_options.strict,
               "Refuse what the robot reader otherwise accepts with a warning (an inertia that violates the triangle "
               "inequality)");
  // the flag may follow the subcommand: "rcgain bounds --robot r.json --strict"
  for (CLI::App* sub : app.get_subcommands({})) sub->fallthrough();
}

void print_warnings(const Robot& robot) {
  for (const InputWarning& w : robot.warnings) std::cerr << "rcgain: warning: " << w.message() << "\n";
}

Robot read_robot(const std::string& path) {
  Robot r = load_robot(path, robot_read_options());
  print_warnings(r);
  return r;
}

Case read_case(const std::string& path) {
  Case c = load_case(path, robot_read_options());
  print_warnings(c.robot);
  return c;
}

void forbid_non_finite(CLI::App& app) {
  static const std::set<std::string> files{"--json", "--csv", "--robot", "--out", "--bounds"};
  const CLI::Validator finite(
      [](std::string& text) -> std::string {
        std::size_t start = 0;
        while (start <= text.size()) {
          std::size_t end = text.find_first_of(",:", start);
          if (end == std::string::npos) end = text.size();
          const std::string tok = text.substr(start, end - start);
          char* stop = nullptr;
          const double v = std::strtod(tok.c_str(), &stop);
          if (!tok.empty() && stop == tok.c_str() + tok.size() && !std::isfinite(v))
            return "'" + tok.substr(0, 40) + "' is not a finite number";
          start = end + 1;
        }
        return {};
      },
      "");  // no description: "FINITE" after every option's type in --help said nothing a user needs
  for (CLI::App* sub : app.get_subcommands({}))
    for (CLI::Option* opt : sub->get_options()) {
      bool file = false;
      for (const auto& l : opt->get_lnames()) file = file || files.count("--" + l) > 0;
      if (opt->get_positional() || opt->get_type_size() == 0 || file) continue;
      opt->check(finite);
    }
}

bool run_program(const std::vector<std::string>& args, bool silent) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  if (silent) {
    posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
  }
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) return false;
  int status = 0;
  while (waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) return false;
  return WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

bool have_matplotlib() { return run_program({"/usr/bin/python3", "-c", "import matplotlib"}, true); }

}  // namespace rcgain::cli
