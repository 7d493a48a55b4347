// rcgain serve [CASE] [--port P] [--out DIR] [--pareto FILE | --no-pareto] [--margin M]
//   [--torque-margin M] [--constants certified|reported] [--bounds FILE | --tol T --max-seconds S]
//   [--quiet]
// The design page: an HTTP server (Boost.Beast, in the module rcgain_http.so loaded at run time:
// http_server.hpp) bound to 127.0.0.1 serving the page (src/web/), its charting library (Plotly,
// installed from npm into tools/web/ by tools/setup.sh: no CDN, works offline) and the JSON API of
// DesignSession::answer (design_session.hpp):
//   GET  /api/info, GET /api/pareto, POST /api/contour, /api/certify, /api/simulate, /api/save.
// The transport refuses what is not for this page (http_server.cpp: other hosts and origins,
// non-JSON POSTs, heads over 16 KiB, bodies over 64 KiB, requests slower than 5 s); the API answers
// bad fields 400 with the JSON pointer.
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <pthread.h>
#include <stdexcept>

#include "cli_common.hpp"
#include "rcgain/json_field.hpp"
#include "http_server.hpp"
#include "module_loader.hpp"
#include "rcgain/design_session.hpp"
#include "rcgain/error.hpp"
#include "rcgain/io.hpp"

namespace rcgain::cli {

HttpServeFn load_http_server() {
  return reinterpret_cast<HttpServeFn>(detail::load_module_symbol(
      detail::module_candidates("rcgain_http.so", reinterpret_cast<const void*>(&load_http_server)), kHttpServeSymbol,
      "rcgain serve's HTTP module rcgain_http.so"));
}

namespace {

struct ServeCliOptions : DesignCommandOptions {
  std::string pareto;
  int port = 8050;
  bool no_pareto = false;
};

}  // namespace

void add_serve(CLI::App& app, int& exit_code) {
  auto o = std::make_shared<ServeCliOptions>();
  CLI::App* sub = app.add_subcommand("serve", "the design page: a local web server (127.0.0.1) for the design loop");
  sub->add_option("--port", o->port, "TCP port on 127.0.0.1 (default 8050; 0: any free port, printed)")->check(CLI::Range(0, 65535));
  add_design_command_options(sub, *o, "where the page's Save button writes gain sets (default out/)");
  CLI::Option* front = sub->add_option("--pareto", o->pareto, "show this front (rcgain pareto's pareto.json) instead of computing one");
  sub->add_flag("--no-pareto", o->no_pareto, "no front")->excludes(front);  // one or the other, never both
  sub->callback([o, &exit_code] {
    DesignSessionOptions so;
    Case c = read_design_case(*o, so.tune);
    // the page and its library, read before anything is served
    const std::string src = RCGAIN_SOURCE_DIR;
    std::vector<HttpAsset> assets{{"/", "text/html; charset=utf-8", src + "/src/web/index.html"},
                              {"/app.js", "application/javascript; charset=utf-8", src + "/src/web/app.js"},
                              {"/style.css", "text/css; charset=utf-8", src + "/src/web/style.css"},
                              {"/vendor/plotly.min.js", "application/javascript; charset=utf-8",
                               src + "/tools/web/node_modules/plotly.js-dist-min/plotly.min.js"}};
    for (HttpAsset& a : assets) {
      if (!std::filesystem::exists(a.body))
        throw InputError(a.body, "", "missing: the page's files come with the source tree; its library from npm (run tools/setup.sh)");
      a.body = read_file(a.body);
    }
    so.out_dir = o->out;
    so.pareto_file = o->pareto;
    so.compute_pareto = !o->no_pareto;
    so.pareto.verify_agreement = false;  // the page's front; Save verifies in full
    const HttpServeFn serve = load_http_server();  // before the front is computed: a broken install fails at once

    // SIGINT and SIGTERM are blocked in every thread before any starts (the session's workers
    // inherit the mask); the module waits for them on one thread that stops the server
    sigset_t stop_signals;
    sigemptyset(&stop_signals);
    sigaddset(&stop_signals, SIGINT);
    sigaddset(&stop_signals, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

    DesignSession session(std::move(c), so);
    end_progress(so.tune.bounds);
    HttpSite site;
    site.port = o->port;
    site.assets = std::move(assets);
    // the JSON API (DesignSession::answer: 400 with the JSON pointer for a bad field, 409 when
    // --out cannot be written, 500 only for rcgain's own faults)
    for (const std::string& r : DesignSession::get_routes())
      site.gets.emplace_back("/api/" + r, [&session, r] {
        const DesignSession::Reply a = session.answer(r, "");
        return HttpReply{a.status, a.json};
      });
    for (const std::string& r : DesignSession::post_routes())
      site.posts.emplace_back("/api/" + r, [&session, r](const std::string& body) {
        const DesignSession::Reply a = session.answer(r, body);
        return HttpReply{a.status, a.json};
      });
    const std::string name = session.info()["case"].get<std::string>();
    site.on_bound = [&name](int port) {
      std::printf("rcgain serve: http://127.0.0.1:%d/ (%s; Ctrl-C stops)\n", port, name.c_str());
      std::fflush(stdout);
    };
    if (serve(&site) != 0) throw InputError("", "--port", std::to_string(o->port) + " cannot be bound on 127.0.0.1 (in use?)");
    exit_code = kOk;
  });
}

}  // namespace rcgain::cli
