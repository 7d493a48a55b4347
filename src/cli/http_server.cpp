// The HTTP transport of `rcgain serve` (http_server.hpp), built as the module rcgain_http.so:
// Debian's cpp-httplib, bound to 127.0.0.1.
// Requests from anything but the loopback interface are refused (403), as are requests whose Host
// or Origin is not this server (DNS rebinding, cross-site pages) and POSTs that are not JSON
// (415: a cross-site form cannot send application/json without a preflight this server never
// answers). Bodies are limited to 64 KiB.
#include <algorithm>
#include <csignal>
#include <pthread.h>
#include <string>
#include <thread>

#include <httplib.h>

#include "http_server.hpp"

namespace {

using rcgain::cli::HttpReply;
using rcgain::cli::HttpSite;

/// 127.0.0.0/8, ::1 and ::ffff:127.x (an IPv4 loopback peer seen on an IPv6 socket).
bool is_loopback(const std::string& addr) {
  return addr.rfind("127.", 0) == 0 || addr == "::1" || addr.rfind("::ffff:127.", 0) == 0;
}

// Debian's httplib compresses "text/*", "application/javascript" and "application/json" bodies with
// Brotli at its slowest quality when the browser accepts it: 13 s for Plotly's 4.8 MB, 1 s for a
// contour grid, on this loopback-only server where compression saves nothing. A charset parameter
// keeps the types standard and, not being an exact match, leaves the bodies as they are.
void reply(httplib::Response& res, const HttpReply& r) {
  res.status = r.status;
  res.set_content(r.json, "application/json; charset=utf-8");
}

/// A JSON string literal of s (for the few replies made here; RFC 8259 section 7).
std::string json_string(const std::string& s) {
  std::string out = "\"";
  for (unsigned char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += static_cast<char>(c);
    } else if (c < 0x20) {
      static const char* hex = "0123456789abcdef";
      out += "\\u00";
      out += hex[c >> 4];
      out += hex[c & 15];
    } else {
      out += static_cast<char>(c);
    }
  }
  return out + "\"";
}

}  // namespace

extern "C" __attribute__((visibility("default"))) int rcgain_http_serve(const HttpSite* site) {
  // SIGINT and SIGTERM go to one thread that stops the server (no work in a signal handler)
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  httplib::Server svr;
  svr.set_payload_max_length(64 * 1024);
  const int port = site->port == 0 ? svr.bind_to_any_port("127.0.0.1")
                                   : (svr.bind_to_port("127.0.0.1", site->port) ? site->port : -1);
  if (port < 0) return 1;
  const std::string p = std::to_string(port);
  const std::vector<std::string> hosts{"127.0.0.1:" + p, "localhost:" + p};
  svr.set_pre_routing_handler([hosts](const httplib::Request& req, httplib::Response& res) {
    const std::string host = req.get_header_value("Host"), origin = req.get_header_value("Origin");
    const bool host_ok = std::find(hosts.begin(), hosts.end(), host) != hosts.end();
    const bool origin_ok = origin.empty() || std::find_if(hosts.begin(), hosts.end(), [&](const std::string& h) {
                                               return origin == "http://" + h;
                                             }) != hosts.end();
    if (!is_loopback(req.remote_addr) || !host_ok || !origin_ok) {
      reply(res, {403, "{\"error\": " +
                           json_string("refused: rcgain serve answers only this machine's loopback interface, addressed as " +
                                       hosts.front()) +
                           "}"});
      return httplib::Server::HandlerResponse::Handled;
    }
    if (req.method == "POST" && req.get_header_value("Content-Type").rfind("application/json", 0) != 0) {
      reply(res, {415, "{\"error\": \"POST bodies must be application/json\"}"});
      return httplib::Server::HandlerResponse::Handled;
    }
    return httplib::Server::HandlerResponse::Unhandled;
  });
  // the routes turn rcgain's exceptions into replies; anything that still escapes is a 500
  svr.set_exception_handler([](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
    try {
      std::rethrow_exception(ep);
    } catch (const std::exception& e) {
      reply(res, {500, "{\"error\": " + json_string(std::string("internal error: ") + e.what()) + "}"});
    } catch (...) {
      reply(res, {500, "{\"error\": \"internal error\"}"});
    }
  });
  for (const auto& a : site->assets)
    svr.Get(a.path, [&a](const httplib::Request&, httplib::Response& res) {
      res.set_header("Cache-Control", "no-store");
      res.set_header("X-Content-Type-Options", "nosniff");
      res.set_content(a.body, a.type);
    });
  svr.Get("/favicon.ico", [](const httplib::Request&, httplib::Response& res) { res.status = 204; });
  for (const auto& g : site->gets)
    svr.Get(g.first, [&g](const httplib::Request&, httplib::Response& res) { reply(res, g.second()); });
  for (const auto& q : site->posts)
    svr.Post(q.first, [&q](const httplib::Request& req, httplib::Response& res) { reply(res, q.second(req.body)); });

  std::thread stopper([&svr, stop_signals] {
    int sig = 0;
    sigwait(&stop_signals, &sig);
    svr.stop();
  });
  if (site->on_bound) site->on_bound(port);
  svr.listen_after_bind();
  pthread_kill(stopper.native_handle(), SIGTERM);  // when the server stopped by itself
  stopper.join();
  return 0;
}
