#include "cli_common.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>

#include <unistd.h>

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

void write_json(const std::string& path, const nlohmann::json& j) { write_file_atomic(path, j.dump(2) + "\n"); }

bool progress_enabled(bool quiet) { return !quiet && ::isatty(STDERR_FILENO); }

BoundsOptions bounds_progress(bool quiet) {
  BoundsOptions bo;
  if (progress_enabled(quiet))
    bo.progress = [](const std::string& name, double u, double a, std::size_t open) {
      std::fprintf(stderr, "\rbounds: %-13s %.9g (attained %.9g, %zu open boxes)   ", name.c_str(), u, a, open);
    };
  return bo;
}

void end_progress(const BoundsOptions& o) {
  if (o.progress) std::fprintf(stderr, "\r%90s\r", "");
}

}  // namespace rcgain::cli
