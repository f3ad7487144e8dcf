#include "http_front.hpp"

#include <arpa/inet.h>
#include <httplib.h>
#include <sys/resource.h>
#include <sys/socket.h>

#include <stdexcept>

namespace pom::node {
namespace {

void send_json(httplib::Response& res, int status, const nlohmann::json& body) {
  res.status = status;
  res.set_content(body.dump(), "application/json");
}

void send_error(httplib::Response& res, int status, const std::string& message,
                const std::string& tool = "") {
  nlohmann::json body = {{"error", message}};
  if (!tool.empty()) body["tool"] = tool;
  send_json(res, status, body);
}

// Constant-time comparison: the token check does not tell a guesser how much was right.
bool same(const std::string& a, const std::string& b) {
  if (a.size() != b.size()) return false;
  unsigned char d = 0;
  for (std::size_t i = 0; i < a.size(); ++i) d |= static_cast<unsigned char>(a[i] ^ b[i]);
  return d == 0;
}

// Debian's cpp-httplib is compiled with a listen backlog of 5 (CPPHTTPLIB_LISTEN_BACKLOG), so a
// burst of more simultaneous connections overflows the kernel's accept queue and clients fail.
// httplib does not expose its socket: find the listening socket bound to `port` and listen()
// again with the system's maximum (Linux changes the backlog of a listening socket that way).
void raise_backlog(int port) {
  rlimit limit{};
  getrlimit(RLIMIT_NOFILE, &limit);
  const int max_fd = int(std::min<rlim_t>(limit.rlim_cur, 65536));
  for (int fd = 0; fd < max_fd; ++fd) {
    int listening = 0;
    socklen_t len = sizeof listening;
    if (getsockopt(fd, SOL_SOCKET, SO_ACCEPTCONN, &listening, &len) != 0 || !listening) continue;
    sockaddr_storage addr{};
    socklen_t alen = sizeof addr;
    if (getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &alen) != 0) continue;
    int bound = -1;
    if (addr.ss_family == AF_INET) bound = ntohs(reinterpret_cast<sockaddr_in*>(&addr)->sin_port);
    if (addr.ss_family == AF_INET6)
      bound = ntohs(reinterpret_cast<sockaddr_in6*>(&addr)->sin6_port);
    if (bound == port) ::listen(fd, SOMAXCONN);
  }
}

}  // namespace

struct HttpFront::Impl {
  httplib::Server server;
  std::thread thread;
};

HttpFront::HttpFront(ToolService& service, HttpConfig config) : impl_(std::make_unique<Impl>()) {
  httplib::Server& s = impl_->server;
  const int threads = std::max(1, config.threads);
  s.new_task_queue = [threads] { return new httplib::ThreadPool(std::size_t(threads)); };
  s.set_payload_max_length(config.max_body_bytes);
  s.set_read_timeout(std::chrono::milliseconds(long(config.read_timeout_s * 1000)));
  s.set_write_timeout(std::chrono::milliseconds(long(config.write_timeout_s * 1000)));
  const std::string token = config.token;
  s.set_pre_routing_handler([token](const httplib::Request& req, httplib::Response& res) {
    if (token.empty()) return httplib::Server::HandlerResponse::Unhandled;
    const std::string auth = req.get_header_value("Authorization");
    if (!same(auth, "Bearer " + token)) {
      res.set_header("WWW-Authenticate", "Bearer");
      send_error(res, 401, "a bearer token is required (Authorization: Bearer <token>)");
      return httplib::Server::HandlerResponse::Handled;
    }
    return httplib::Server::HandlerResponse::Unhandled;
  });
  s.Get("/v1/health", [&service](const httplib::Request&, httplib::Response& res) {
    send_json(res, 200, service.health());
  });
  s.Get("/v1/tools", [&service](const httplib::Request&, httplib::Response& res) {
    send_json(res, 200, service.describe());
  });
  s.Post(R"(/v1/tools/([A-Za-z_]+))",
         [&service](const httplib::Request& req, httplib::Response& res) {
           const std::string tool = req.matches[1];
           nlohmann::json args = nlohmann::json::object();
           if (!req.body.empty()) {
             try {
               args = nlohmann::json::parse(req.body);
             } catch (const nlohmann::json::exception& e) {
               send_error(res, 400, "the body is not valid JSON: " + std::string(e.what()), tool);
               return;
             }
           }
           const ToolReplyData r = service.call(tool, args);
           if (r.status != 200) {
             send_error(res, r.status, r.error, tool);
             return;
           }
           send_json(res, 200,
                     {{"tool", tool},
                      {"text", r.text},
                      {"result", r.result},
                      {"memory_version", r.memory_version},
                      {"seconds", r.seconds}});
         });
  // Anything else: a JSON 404 (and 405 for a known path with the wrong method).
  s.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
    if (!res.body.empty()) return;  // a handler's own JSON error
    if (res.status == 413) {
      send_error(res, 413, "the request body is larger than the server accepts");
    } else if (res.status == 404 && (req.path == "/v1/health" || req.path == "/v1/tools" ||
                                     req.path.rfind("/v1/tools/", 0) == 0)) {
      send_error(res, 405, "method " + req.method + " is not allowed on " + req.path);
    } else if (res.status == 404) {
      send_error(res, 404, "no such path: " + req.path + " (see GET /v1/tools)");
    } else {
      send_error(res, res.status, "request refused");
    }
  });
  if (config.port == 0) {
    port_ = s.bind_to_any_port(config.bind);
    if (port_ <= 0) throw std::runtime_error("tool server: cannot bind to " + config.bind);
  } else {
    if (!s.bind_to_port(config.bind, config.port)) {
      throw std::runtime_error("tool server: cannot bind to " + config.bind + ":" +
                               std::to_string(config.port) + " (in use?)");
    }
    port_ = config.port;
  }
  raise_backlog(port_);
  impl_->thread = std::thread([this] { impl_->server.listen_after_bind(); });
}

HttpFront::~HttpFront() {
  impl_->server.stop();
  if (impl_->thread.joinable()) impl_->thread.join();
}

}  // namespace pom::node
