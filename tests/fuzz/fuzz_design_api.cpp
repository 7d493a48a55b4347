// Fuzzes the design server's JSON API behind the HTTP layer (DesignSession::answer, which
// rcgain serve calls for every request that passed the transport's checks): the first byte picks
// the route, the rest is the request body. Accepted: 200, 400 (bad JSON or field), 409 (--out not
// writable); anything else, a 500 included, is a finding, as is a reply that is not JSON.
#include <cstdint>
#include <cstdlib>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "rcgain/case.hpp"
#include "rcgain/design_session.hpp"
#include "rcgain/json_field.hpp"

namespace {

const rcgain::DesignSession& session() {
  static std::unique_ptr<rcgain::DesignSession> s = [] {
    rcgain::DesignSessionOptions o;
    o.compute_pareto = false;
    o.sim_max_seconds = 0.5;           // a request's simulation stays short, as executions must;
    o.tune.verify_agreement = false;   // save verifies every scenario but runs no RK4 agreement or L2 sweep
    o.out_dir = (std::filesystem::temp_directory_path() / "rcgain_fuzz_design_api").string();
    return std::make_unique<rcgain::DesignSession>(rcgain::load_case(std::string(RCGAIN_DATA_DIR) + "/cases/paper.json"), o);
  }();
  return *s;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  // the session's own routes (posts first, as the seeds in tools/fuzz.sh number them) and one it lacks
  static const std::vector<std::string> routes = [] {
    std::vector<std::string> r = rcgain::DesignSession::post_routes();
    for (const std::string& g : rcgain::DesignSession::get_routes()) r.push_back(g);
    r.push_back("bogus");
    return r;
  }();
  const std::string route = routes[data[0] % routes.size()];
  const std::string body(reinterpret_cast<const char*>(data + 1), size - 1);
  const rcgain::DesignSession::Reply r = session().answer(route, body);
  const bool expected = r.status == 200 || r.status == 400 || r.status == 409 || (r.status == 404 && route == "bogus");
  if (!expected) {
    std::fprintf(stderr, "route %s: status %d: %s\n", route.c_str(), r.status, r.json.c_str());
    std::abort();
  }
  (void)rcgain::parse_json(r.json, "reply");  // throws (a finding) when the reply is not JSON
  return 0;
}
