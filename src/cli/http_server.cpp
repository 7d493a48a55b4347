// The HTTP transport of `rcgain serve` (http_server.hpp), built as the module rcgain_http.so:
// Boost.Beast over Boost.Asio, bound to 127.0.0.1.
//
// Why Beast and not cpp-httplib, which served the page before: httplib gives every connection a
// worker thread for its whole life (8 of them), so eight idle or slow clients left the page
// unanswered; its only deadline is a per-read timeout that a client sending a header line every
// two seconds never trips; it buffered a chunked body whole whatever its size; and a stop() that
// came before listen() was lost. Here one thread does all the I/O asynchronously, so a connection
// costs a file descriptor and a buffer, never a thread; a request must arrive whole (head and
// body) within kRequestDeadline of its first read; the parser's limits apply to the body whatever
// its encoding; only complete, accepted requests reach the small pool of threads that compute; and
// a stop is a message posted to the I/O thread, which cannot be lost.
//
// Requests from anything but the loopback interface are refused (403), as are requests whose Host
// or Origin is not this server (DNS rebinding, cross-site pages), requests with more than one Host
// or Origin (400), and POSTs that are not JSON (415: a cross-site form cannot send
// application/json without a preflight this server never answers). Heads are limited to 16 KiB
// (431) and bodies to 64 KiB, declared or chunked (413).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <pthread.h>
#include <string>
#include <thread>
#include <unordered_set>
#include <vector>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

#include "http_server.hpp"

namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = asio::ip::tcp;
using rcgain::cli::HttpReply;
using rcgain::cli::HttpSite;

constexpr std::size_t kMaxHead = 16 * 1024;
constexpr std::size_t kMaxBody = 64 * 1024;
constexpr std::size_t kMaxConnections = 512;  ///< beyond this a new connection is closed at once
constexpr auto kRequestDeadline = std::chrono::seconds(5);  ///< one request, head and body, or an idle keep-alive
constexpr auto kWriteDeadline = std::chrono::seconds(30);   ///< a reply to a client that does not read it
constexpr auto kDrain = std::chrono::seconds(1);            ///< reading what a refused client still sends
constexpr std::size_t kDrainChunk = 64 * 1024;               ///< per read while draining (few reads for a large upload)
constexpr auto kStopGrace = std::chrono::milliseconds(500);  ///< for computations still running at a stop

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

HttpReply error_reply(int status, const std::string& message) { return {status, "{\"error\": " + json_string(message) + "}"}; }

/// The threads that run the routes. Hand-made rather than asio::thread_pool because a stop must
/// not wait for a long computation (a simulation can take a minute): stop_within() waits a grace
/// period and then says whether every thread finished, where thread_pool::join() would block.
class WorkerPool {
 public:
  explicit WorkerPool(unsigned n) {
    for (unsigned i = 0; i < n; ++i) threads_.emplace_back([this] { run(); });
  }
  ~WorkerPool() {
    for (std::thread& t : threads_)
      if (t.joinable()) t.detach();
  }
  void post(std::function<void()> task) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      tasks_.push_back(std::move(task));
    }
    wake_.notify_one();
  }
  /// Drops the queued tasks and waits up to `grace` for the running ones; true when all threads ended.
  bool stop_within(std::chrono::milliseconds grace) {
    std::unique_lock<std::mutex> lock(mutex_);
    stopping_ = true;
    tasks_.clear();
    wake_.notify_all();
    const bool idle = done_.wait_for(lock, grace, [this] { return finished_ == threads_.size(); });
    lock.unlock();
    if (idle)
      for (std::thread& t : threads_) t.join();
    return idle;
  }

 private:
  void run() {
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
      wake_.wait(lock, [this] { return stopping_ || !tasks_.empty(); });
      if (stopping_) break;
      std::function<void()> task = std::move(tasks_.front());
      tasks_.pop_front();
      lock.unlock();
      task();
      lock.lock();
    }
    ++finished_;
    done_.notify_all();
  }
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  std::deque<std::function<void()>> tasks_;
  std::vector<std::thread> threads_;
  std::size_t finished_ = 0;
  bool stopping_ = false;
};

class Server;

/// One client connection, driven by the I/O thread: read a head, check it, read the body, answer
/// (at once, or from the pool), and read the next request on a keep-alive connection.
class Connection : public std::enable_shared_from_this<Connection> {
 public:
  Connection(tcp::socket socket, Server& server);
  ~Connection();
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;
  void start() { read_head(); }
  void close() { beast::get_lowest_layer(stream_).socket().close(ignored_); }

 private:
  void read_head();
  void on_head(beast::error_code ec);
  void on_body(beast::error_code ec);
  void route();
  void answer(const HttpReply& r, const char* content_type = "application/json; charset=utf-8", bool close_after = false);
  void refuse(const HttpReply& r) { answer(r, "application/json; charset=utf-8", true); }
  void drain_and_close();
  void drain();

  beast::tcp_stream stream_;
  beast::flat_buffer buffer_{kMaxHead};
  std::optional<http::request_parser<http::string_body>> parser_;
  http::response<http::empty_body> continue_{http::status::continue_, 11};
  http::response<http::string_body> response_;
  std::unique_ptr<char[]> drain_buffer_;  ///< kDrainChunk bytes, made only for a connection being drained
  beast::error_code ignored_;
  Server& server_;
};

class Server {
 public:
  Server(const HttpSite& site, tcp::endpoint where)
      : site_(site), acceptor_(io_, where), pool_(std::max(2u, std::thread::hardware_concurrency())) {
    const std::string p = std::to_string(port());
    hosts_ = {"127.0.0.1:" + p, "localhost:" + p};
  }
  int port() const { return acceptor_.local_endpoint().port(); }
  const HttpSite& site() const { return site_; }
  const std::vector<std::string>& hosts() const { return hosts_; }
  WorkerPool& pool() { return pool_; }

  /// Serves until stop() is posted; true when every route's computation ended within the grace.
  bool run() {
    accept();
    io_.run();
    return pool_.stop_within(kStopGrace);
  }
  /// Safe from any thread, before or during run(): the stop is queued on the I/O thread.
  void stop() {
    asio::post(io_, [this] {
      acceptor_.close(ignored_);
      std::lock_guard<std::mutex> lock(live_mutex_);
      for (Connection* c : live_) c->close();
      io_.stop();
    });
  }
  void enter(Connection* c) {
    std::lock_guard<std::mutex> lock(live_mutex_);
    live_.insert(c);
  }
  void leave(Connection* c) {
    std::lock_guard<std::mutex> lock(live_mutex_);
    live_.erase(c);
  }

 private:
  void accept() {
    acceptor_.async_accept(asio::make_strand(io_), [this](beast::error_code ec, tcp::socket s) {
      if (ec == asio::error::operation_aborted) return;  // stopped
      if (ec) {
        // out of file descriptors, for instance: try again shortly rather than spin
        auto t = std::make_shared<asio::steady_timer>(io_, std::chrono::milliseconds(50));
        t->async_wait([this, t](beast::error_code) { accept(); });
        return;
      }
      std::size_t n;
      {
        std::lock_guard<std::mutex> lock(live_mutex_);
        n = live_.size();
      }
      if (n >= kMaxConnections) s.close(ec);
      else std::make_shared<Connection>(std::move(s), *this)->start();
      accept();
    });
  }

  // the connections' registry outlives the loop, whose pending handlers still own connections
  // when it is destroyed
  const HttpSite& site_;
  std::mutex live_mutex_;
  std::unordered_set<Connection*> live_;
  std::vector<std::string> hosts_;
  beast::error_code ignored_;
  asio::io_context io_{1};
  tcp::acceptor acceptor_;
  WorkerPool pool_;
};

Connection::Connection(tcp::socket socket, Server& server) : stream_(std::move(socket)), server_(server) { server_.enter(this); }
Connection::~Connection() { server_.leave(this); }

void Connection::read_head() {
  parser_.emplace();
  parser_->header_limit(kMaxHead);
  parser_->body_limit(kMaxBody);
  stream_.expires_after(kRequestDeadline);
  http::async_read_header(stream_, buffer_, *parser_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
    self->on_head(ec);
  });
}

/// A request the parser could not read (as opposed to a closed, silent or slow connection).
bool is_malformed(const beast::error_code& ec) {
  return ec.category() == http::make_error_code(http::error::bad_target).category() && ec != http::error::end_of_stream &&
         ec != http::error::partial_message;
}

void Connection::on_head(beast::error_code ec) {
  if (ec == http::error::header_limit) return refuse(error_reply(431, "request head larger than 16 KiB"));
  if (ec == http::error::body_limit) return refuse(error_reply(413, "request body larger than 64 KiB"));  // as declared
  if (is_malformed(ec)) return refuse(error_reply(400, "malformed request: " + ec.message()));
  if (ec) return close();  // closed, silent past the deadline, or stopped: nothing to answer
  const auto& req = parser_->get();
  beast::error_code peer_ec;
  const auto peer = beast::get_lowest_layer(stream_).socket().remote_endpoint(peer_ec);
  const auto& hosts = server_.hosts();
  if (req.count(http::field::host) != 1 || req.count(http::field::origin) > 1)
    return refuse(error_reply(400, "a request must carry exactly one Host header and at most one Origin"));
  const std::string host(req[http::field::host]), origin(req[http::field::origin]);
  const bool host_ok = std::find(hosts.begin(), hosts.end(), host) != hosts.end();
  const bool origin_ok = origin.empty() || std::any_of(hosts.begin(), hosts.end(), [&](const std::string& h) { return origin == "http://" + h; });
  if (peer_ec || !peer.address().is_loopback() || !host_ok || !origin_ok)
    return refuse(error_reply(403, "refused: rcgain serve answers only this machine's loopback interface, addressed as " + hosts.front()));
  if (req.method() != http::verb::get && req.method() != http::verb::post)
    return refuse(error_reply(405, "only GET and POST are served"));
  if (req.method() == http::verb::post) {
    if (std::string(req[http::field::content_type]).rfind("application/json", 0) != 0)
      return refuse(error_reply(415, "POST bodies must be application/json"));
  }
  auto self = shared_from_this();
  auto read_body = [self] {
    http::async_read(self->stream_, self->buffer_, *self->parser_, [self](beast::error_code e, std::size_t) { self->on_body(e); });
  };
  if (beast::iequals(req[http::field::expect], "100-continue")) {
    http::async_write(stream_, continue_, [self, read_body](beast::error_code e, std::size_t) {
      if (e) return self->close();
      read_body();
    });
  } else {
    read_body();
  }
}

void Connection::on_body(beast::error_code ec) {
  if (ec == http::error::body_limit) return refuse(error_reply(413, "request body larger than 64 KiB"));
  if (is_malformed(ec)) return refuse(error_reply(400, "malformed request: " + ec.message()));
  if (ec) return close();
  route();
}

void Connection::route() {
  const auto& req = parser_->get();
  std::string path(req.target());
  path = path.substr(0, path.find('?'));
  const HttpSite& site = server_.site();
  const bool get = req.method() == http::verb::get;
  if (get) {
    for (const auto& a : site.assets)
      if (a.path == path) return answer({200, a.body}, a.type.c_str());
    if (path == "/favicon.ico") return answer({204, ""});
  }
  auto run = [self = shared_from_this()](std::function<HttpReply()> compute) {
    self->server_.pool().post([self, compute = std::move(compute)]() mutable {
      HttpReply r;
      try {
        r = compute();
      } catch (const std::exception& e) {
        r = error_reply(500, std::string("internal error: ") + e.what());
      } catch (...) {
        r = error_reply(500, "internal error");
      }
      asio::post(self->stream_.get_executor(), [self, r = std::move(r)] { self->answer(r); });
    });
  };
  bool known = false;
  for (const auto& g : site.gets)
    if (g.first == path) {
      if (get) return run(g.second);
      known = true;
    }
  for (const auto& q : site.posts)
    if (q.first == path) {
      if (!get) return run([&q, body = req.body()] { return q.second(body); });
      known = true;
    }
  if (known) return answer(error_reply(405, "method not allowed for " + path));
  answer(error_reply(404, "no such page or API route: " + path));
}

void Connection::answer(const HttpReply& r, const char* content_type, bool close_after) {
  const bool keep_alive = !close_after && parser_ && parser_->is_done() && parser_->get().keep_alive();
  response_ = {};
  response_.version(11);
  response_.result(static_cast<unsigned>(r.status));
  response_.set(http::field::server, "rcgain");
  response_.set(http::field::cache_control, "no-store");
  response_.set("X-Content-Type-Options", "nosniff");
  if (r.status != 204) {
    response_.set(http::field::content_type, content_type);
    response_.body() = r.json;
  }
  response_.keep_alive(keep_alive);
  response_.prepare_payload();
  stream_.expires_after(kWriteDeadline);
  http::async_write(stream_, response_, [self = shared_from_this(), keep_alive](beast::error_code ec, std::size_t) {
    if (ec) return self->close();
    if (keep_alive) return self->read_head();
    self->drain_and_close();
  });
}

/// Ends a connection gracefully: no more to send, then up to kDrain of reading and discarding what
/// the client still sends (a refused upload), so that it sees the reply rather than a reset.
void Connection::drain_and_close() {
  beast::get_lowest_layer(stream_).socket().shutdown(tcp::socket::shutdown_send, ignored_);
  stream_.expires_after(kDrain);
  if (!drain_buffer_) drain_buffer_.reset(new char[kDrainChunk]);
  drain();
}

void Connection::drain() {
  stream_.async_read_some(asio::buffer(drain_buffer_.get(), kDrainChunk), [self = shared_from_this()](beast::error_code ec, std::size_t) {
    if (!ec) return self->drain();
    self->close();
  });
}

}  // namespace

extern "C" __attribute__((visibility("default"))) int rcgain_http_serve(const HttpSite* site) {
  // SIGINT and SIGTERM go to one thread that posts the stop (no work in a signal handler); a
  // signal that comes before the loop runs waits in the loop's queue
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  std::unique_ptr<Server> server;
  try {
    server = std::make_unique<Server>(*site, tcp::endpoint(asio::ip::make_address("127.0.0.1"), static_cast<unsigned short>(site->port)));
  } catch (const boost::system::system_error&) {
    return 1;
  }
  std::atomic<bool> done{false};
  std::thread stopper([&server, &done, stop_signals] {
    int sig = 0;
    sigwait(&stop_signals, &sig);
    if (!done) server->stop();
  });
  if (site->on_bound) site->on_bound(server->port());
  const bool finished = server->run();
  done = true;
  pthread_kill(stopper.native_handle(), SIGTERM);  // wakes the stopper when the server stopped by itself
  stopper.join();
  if (!finished) {
    // a route still computing holds the caller's session; the process ends here instead of waiting
    std::fprintf(stderr, "rcgain serve: stopped; a computation still running was abandoned\n");
    std::fflush(nullptr);
    std::_Exit(0);
  }
  return 0;
}
