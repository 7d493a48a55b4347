// rcgain certify CASE [--constants certified|reported] [--json OUT] [--quiet]
// rcgain contour CASE --alpha LO:HI:N --kd LO:HI:N [--kp V] [--constants ...] [--csv OUT] [--json OUT]
#include <cmath>
#include <cstdio>
#include <iostream>
#include <sstream>

#include "cli_common.hpp"
#include "rcgain/json_field.hpp"
#include "rcgain/case.hpp"
#include "rcgain/certificate.hpp"
#include "rcgain/contour.hpp"
#include "rcgain/error.hpp"
#include "rcgain/io.hpp"

namespace rcgain::cli {

namespace {

struct CertifyCliOptions {
  std::string case_file, constants = "certified", json;
  BoundsSource bounds;
  bool quiet = false;
};

struct ContourCliOptions {
  std::string case_file, constants = "certified", alpha, kd, csv, json;
  BoundsSource bounds;
  double kp = 0;
  bool quiet = false;
};

ConstantsSource parse_source(const std::string& s) {
  if (s == "certified") return ConstantsSource::Certified;
  if (s == "reported") return ConstantsSource::Reported;
  throw InputError("", "--constants", "must be \"certified\" or \"reported\", got \"" + s + "\"");
}

GridAxis parse_axis(const std::string& text, const std::string& option) {
  std::vector<double> v;
  std::stringstream s(text);
  std::string item;
  while (std::getline(s, item, ':')) {
    char* end = nullptr;
    double x = std::strtod(item.c_str(), &end);
    if (item.empty() || *end != '\0' || !std::isfinite(x))
      throw InputError("", option, "expected LO:HI:N, got \"" + text + "\"");
    v.push_back(x);
  }
  if (v.size() != 3 || !(v[0] < v[1]) || v[2] < 2 || v[2] != std::floor(v[2]) || v[2] > 1e5)
    throw InputError("", option, "expected LO:HI:N with LO < HI and 2 <= N <= 100000, got \"" + text + "\"");
  return {v[0], v[1], static_cast<int>(v[2])};
}

/// Loads a case and certifies its gains, with bounds progress on stderr when wanted.
struct CertifiedCase {
  Case c;
  Certificate cert;
};
CertifiedCase certify_case(const std::string& file, const std::string& constants, const BoundsSource& bs, bool quiet) {
  CertifyOptions co;
  co.source = parse_source(constants);
  Case c = read_case(file);
  apply_bounds_source(bs, c, quiet, co);
  Certificate cert = certify(c, co);
  end_progress(co.bounds);
  return {std::move(c), std::move(cert)};
}

}  // namespace

void add_certify(CLI::App& app, int& exit_code) {
  auto o = std::make_shared<CertifyCliOptions>();
  CLI::App* sub = app.add_subcommand("certify", "stability certificate and L2 gain of a case's gains");
  sub->add_option("case", o->case_file, "case file (JSON)")->required();
  sub->add_option("--constants", o->constants, "certified (interval bounds, default) or reported (the case's values)");
  sub->add_option("--json", o->json, "write the certificate JSON here ('-' for stdout)");
  sub->add_flag("--quiet", o->quiet, "no progress on stderr");
  add_bounds_source(sub, o->bounds);
  sub->callback([o, &exit_code] {
    if (!o->json.empty()) check_writable(o->json);
    auto [c, cert] = certify_case(o->case_file, o->constants, o->bounds, o->quiet);
    if (!o->json.empty()) write_json(o->json, certificate_json(c, cert));
    if (o->json != "-") std::cout << certificate_text(c, cert);
    exit_code = cert.certified ? kOk : kNegative;
  });
}

void add_contour(CLI::App& app, int& exit_code) {
  auto o = std::make_shared<ContourCliOptions>();
  CLI::App* sub = app.add_subcommand("contour", "gamma(alpha, lambda_min(Kd)) on a grid (the paper's Fig. 1)");
  sub->add_option("case", o->case_file, "case file (JSON)")->required();
  sub->add_option("--alpha", o->alpha, "alpha grid LO:HI:N")->required();
  sub->add_option("--kd", o->kd, "lambda_min(Kd) grid LO:HI:N")->required();
  sub->add_option("--kp", o->kp, "lambda_min(Kp) (default: the case's)")->check(positive_number());
  sub->add_option("--constants", o->constants, "certified (default) or reported");
  sub->add_option("--csv", o->csv, "write alpha,kd,gamma,certified rows here (gamma empty where not certified)");
  sub->add_option("--json", o->json, "write the grid as JSON here ('-' for stdout)");
  sub->add_flag("--quiet", o->quiet, "no progress on stderr");
  add_bounds_source(sub, o->bounds);
  sub->callback([o, &exit_code] {
    check_outputs({o->csv, o->json});
    if (o->csv == "-" && o->json == "-") throw InputError("-", "--csv", "--csv and --json cannot both go to stdout");
    parse_source(o->constants);
    GridAxis ax = parse_axis(o->alpha, "--alpha"), kx = parse_axis(o->kd, "--kd");
    constexpr double kMaxCells = 1e7;  // 80 MB of gamma values
    if (double(ax.n) * kx.n > kMaxCells)
      throw InputError("", "--alpha", "a " + std::to_string(ax.n) + " x " + std::to_string(kx.n) +
                                          " grid has more than 1e7 cells; use fewer points");
    auto [c, design] = certify_case(o->case_file, o->constants, o->bounds, o->quiet);
    GainScalars g = design.gains;
    if (o->kp > 0) g.kp = o->kp;
    ContourGrid grid = gamma_grid(design.design(), g, ax, kx);
    nlohmann::json j = contour_json(c, design, grid);
    std::vector<std::pair<std::string, std::string>> out;
    if (!o->csv.empty()) out.emplace_back(o->csv, contour_csv(grid));
    if (!o->json.empty()) out.emplace_back(o->json, dump_json(j, 2) + "\n");
    write_files_atomic(out);
    if (o->json != "-" && o->csv != "-") {
      std::printf("gamma on %d x %d grid, alpha in [%g, %g], lambda_min(Kd) in [%g, %g], lambda_min(Kp) = %g\n", ax.n, kx.n,
                  ax.lo, ax.hi, kx.lo, kx.hi, g.kp);
      std::printf("certified points: %ld of %ld; smallest gamma %.6g at alpha %.6g, Kd %.6g\n", grid.certified_points,
                  static_cast<long>(ax.n) * kx.n, grid.min_gamma, grid.min_alpha, grid.min_kd);
      std::printf("design point alpha %g, Kd %g: gamma %s\n", design.gains.alpha, design.gains.kd,
                  design.gamma ? std::to_string(*design.gamma).c_str() : "not certified");
    }
    exit_code = kOk;
  });
}

}  // namespace rcgain::cli
