// rcgain serve [CASE] [--port P] [--out DIR] [--pareto FILE | --no-pareto] [--margin M]
//   [--torque-margin M] [--constants certified|reported] [--bounds FILE | --tol T --max-seconds S]
//   [--quiet]
// The design page: an HTTP server (Debian's cpp-httplib) bound to 127.0.0.1 serving the page
// (src/web/), its charting library (Plotly, installed from npm into tools/web/ by tools/setup.sh:
// no CDN, works offline) and a JSON API over DesignSession (design_session.hpp):
//   GET  /api/info, GET /api/pareto, POST /api/contour, /api/certify, /api/simulate, /api/save.
// Requests from anything but the loopback interface are refused (403), as are requests whose Host
// or Origin is not this server (DNS rebinding, cross-site pages) and POSTs that are not JSON
// (415: a cross-site form cannot send application/json without a preflight this server never
// answers). Bodies are limited to 64 KiB; bad fields are 400 with the JSON pointer.
#include <algorithm>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <pthread.h>
#include <thread>

#include <httplib.h>

#include "cli_common.hpp"
#include "rcgain/design_session.hpp"
#include "rcgain/error.hpp"
#include "rcgain/io.hpp"

namespace rcgain::cli {

namespace {

struct ServeCliOptions : DesignCommandOptions {
  std::string pareto;
  int port = 8050;
  bool no_pareto = false;
};

/// 127.0.0.0/8, ::1 and ::ffff:127.x (an IPv4 loopback peer seen on an IPv6 socket).
bool is_loopback(const std::string& addr) {
  return addr.rfind("127.", 0) == 0 || addr == "::1" || addr.rfind("::ffff:127.", 0) == 0;
}

struct Asset {
  std::string path, type, body;
};

// Debian's httplib compresses "text/*", "application/javascript" and "application/json" bodies with
// Brotli at its slowest quality when the browser accepts it: 13 s for Plotly's 4.8 MB, 1 s for a
// contour grid, on this loopback-only server where compression saves nothing. A charset parameter
// keeps the types standard and, not being an exact match, leaves the bodies as they are.
void reply_json(httplib::Response& res, int status, const nlohmann::json& j) {
  res.status = status;
  res.set_content(j.dump(), "application/json; charset=utf-8");
}

}  // namespace

void add_serve(CLI::App& app, int& exit_code) {
  auto o = std::make_shared<ServeCliOptions>();
  CLI::App* sub = app.add_subcommand("serve", "the design page: a local web server (127.0.0.1) for the design loop");
  sub->add_option("--port", o->port, "TCP port on 127.0.0.1 (default 8050; 0: any free port, printed)")->check(CLI::Range(0, 65535));
  add_design_command_options(sub, *o, "where the page's Save button writes gain sets (default out/)");
  sub->add_option("--pareto", o->pareto, "show this front (rcgain pareto's pareto.json) instead of computing one");
  sub->add_flag("--no-pareto", o->no_pareto, "no front");
  sub->callback([o, &exit_code] {
    DesignSessionOptions so;
    Case c = read_design_case(*o, so.tune);
    // the page and its library, read before anything is served
    const std::string src = RCGAIN_SOURCE_DIR;
    std::vector<Asset> assets{{"/", "text/html; charset=utf-8", src + "/src/web/index.html"},
                              {"/app.js", "application/javascript; charset=utf-8", src + "/src/web/app.js"},
                              {"/style.css", "text/css; charset=utf-8", src + "/src/web/style.css"},
                              {"/vendor/plotly.min.js", "application/javascript; charset=utf-8",
                               src + "/tools/web/node_modules/plotly.js-dist-min/plotly.min.js"}};
    for (Asset& a : assets) {
      if (!std::filesystem::exists(a.body))
        throw InputError(a.body, "", "missing: the page's files come with the source tree; its library from npm (run tools/setup.sh)");
      a.body = read_file(a.body);
    }
    so.out_dir = o->out;
    so.pareto_file = o->pareto;
    so.compute_pareto = !o->no_pareto;
    so.pareto.verify_agreement = false;  // the page's front; Save verifies in full

    // SIGINT and SIGTERM go to one thread that stops the server (no work in a signal handler)
    sigset_t stop_signals;
    sigemptyset(&stop_signals);
    sigaddset(&stop_signals, SIGINT);
    sigaddset(&stop_signals, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

    DesignSession session(std::move(c), so);
    end_progress(so.tune.bounds);
    httplib::Server svr;
    svr.set_payload_max_length(64 * 1024);
    const int port = o->port == 0 ? svr.bind_to_any_port("127.0.0.1") : (svr.bind_to_port("127.0.0.1", o->port) ? o->port : -1);
    if (port < 0) throw InputError("", "--port", std::to_string(o->port) + " cannot be bound on 127.0.0.1 (in use?)");
    const std::string p = std::to_string(port);
    const std::vector<std::string> hosts{"127.0.0.1:" + p, "localhost:" + p};
    svr.set_pre_routing_handler([hosts](const httplib::Request& req, httplib::Response& res) {
      const std::string host = req.get_header_value("Host"), origin = req.get_header_value("Origin");
      const bool host_ok = std::find(hosts.begin(), hosts.end(), host) != hosts.end();
      const bool origin_ok = origin.empty() || std::find_if(hosts.begin(), hosts.end(), [&](const std::string& h) {
                                                 return origin == "http://" + h;
                                               }) != hosts.end();
      if (!is_loopback(req.remote_addr) || !host_ok || !origin_ok) {
        reply_json(res, 403, {{"error", "refused: rcgain serve answers only this machine's loopback interface, addressed as " + hosts.front()}});
        return httplib::Server::HandlerResponse::Handled;
      }
      if (req.method == "POST" && req.get_header_value("Content-Type").rfind("application/json", 0) != 0) {
        reply_json(res, 415, {{"error", "POST bodies must be application/json"}});
        return httplib::Server::HandlerResponse::Handled;
      }
      return httplib::Server::HandlerResponse::Unhandled;
    });
    svr.set_exception_handler([](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
      try {
        std::rethrow_exception(ep);
      } catch (const InputError& e) {
        reply_json(res, 400, {{"error", e.what()}});
      } catch (const std::exception& e) {
        reply_json(res, 500, {{"error", std::string("internal error: ") + e.what()}});
      } catch (...) {
        reply_json(res, 500, {{"error", "internal error"}});
      }
    });
    for (const Asset& a : assets)
      svr.Get(a.path, [&a](const httplib::Request&, httplib::Response& res) {
        res.set_header("Cache-Control", "no-store");
        res.set_header("X-Content-Type-Options", "nosniff");
        res.set_content(a.body, a.type);
      });
    svr.Get("/favicon.ico", [](const httplib::Request&, httplib::Response& res) { res.status = 204; });
    svr.Get("/api/info", [&](const httplib::Request&, httplib::Response& res) { reply_json(res, 200, session.info()); });
    svr.Get("/api/pareto", [&](const httplib::Request&, httplib::Response& res) { reply_json(res, 200, session.pareto()); });
    auto post = [&](const std::string& path, nlohmann::json (DesignSession::*fn)(const nlohmann::json&) const) {
      svr.Post(path, [&session, fn, path](const httplib::Request& req, httplib::Response& res) {
        const nlohmann::json body = parse_json(req.body, "<" + path.substr(5) + " request>");
        reply_json(res, 200, (session.*fn)(body));
      });
    };
    post("/api/contour", &DesignSession::contour);
    post("/api/certify", &DesignSession::certify);
    post("/api/simulate", &DesignSession::simulate);
    post("/api/save", &DesignSession::save);

    std::thread stopper([&svr, stop_signals] {
      int sig = 0;
      sigwait(&stop_signals, &sig);
      svr.stop();
    });
    std::printf("rcgain serve: http://127.0.0.1:%d/ (%s; Ctrl-C stops)\n", port, session.info()["case"].get<std::string>().c_str());
    std::fflush(stdout);
    svr.listen_after_bind();
    pthread_kill(stopper.native_handle(), SIGTERM);  // when the server stopped by itself
    stopper.join();
    exit_code = kOk;
  });
}

}  // namespace rcgain::cli
