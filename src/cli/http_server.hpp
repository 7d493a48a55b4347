// The interface between `rcgain serve` and the HTTP transport it loads at run time
// (http_server.cpp, Boost.Beast, built as the module rcgain_http.so).
//
// Why a module: only `serve` needs a network server, its I/O thread and its thread pool; the other
// commands neither link nor load any of it, and the transport can be rebuilt or replaced without
// touching the CLI (it was Debian's cpp-httplib, which links OpenSSL, zlib and Brotli: about 5 ms
// of start-up for every rcgain process when linked in).
//
// The module is pure transport: it knows nothing of rcgain's types. Routes are std::functions
// returning a status and a JSON body; exceptions are turned into replies on rcgain's side.
#pragma once

#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace rcgain::cli {

struct HttpAsset {
  std::string path, type, body;
};

struct HttpReply {
  int status = 200;
  std::string json;
};

/// What `rcgain serve` serves, and where.
struct HttpSite {
  std::vector<HttpAsset> assets;
  std::vector<std::pair<std::string, std::function<HttpReply()>>> gets;
  /// POST routes: called with the request body (already checked to be application/json).
  std::vector<std::pair<std::string, std::function<HttpReply(const std::string&)>>> posts;
  int port = 8050;  ///< 0: any free port
  /// Called once bound, with the port, before the server starts listening.
  std::function<void(int)> on_bound;
};

/// The module's entry point: binds 127.0.0.1 and serves until SIGINT or SIGTERM, which end it
/// within a second whatever the clients do. Returns 0 when stopped, 1 when the port cannot be
/// bound. A route still computing at the stop is not waited for beyond half a second: the process
/// then ends there (exit status 0), since the route holds the caller's objects.
using HttpServeFn = int (*)(const HttpSite*);
inline constexpr const char* kHttpServeSymbol = "rcgain_http_serve";

/// Loads rcgain_http.so from beside the executable or from its install directory
/// (module_loader.hpp) and returns its entry point; throws std::runtime_error naming the paths
/// tried when it cannot.
HttpServeFn load_http_server();

}  // namespace rcgain::cli
