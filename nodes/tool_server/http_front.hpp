#pragma once
// The HTTP/JSON front of the tool server (cpp-httplib, kept in its own translation unit):
//   GET  /v1/health          status, memory version, object and frame counts
//   GET  /v1/tools           the tool specs, the memory's categories
//   POST /v1/tools/<name>    named arguments as a JSON object -> {tool, text, result,
//   memory_version}
// Errors are JSON {"error", "tool"} with 400 / 401 / 404 / 405 / 413 / 422 / 503 / 504.

#include <atomic>
#include <memory>
#include <string>
#include <thread>

#include "tool_service.hpp"

namespace pom::node {

struct HttpConfig {
  std::string bind = "127.0.0.1";  //!< loopback only unless the config says otherwise
  int port = 8765;                 //!< 0 = any free port (the log and the port file say which)
  std::string token;               //!< "" = no authentication; else "Authorization: Bearer <token>"
  std::size_t max_body_bytes = 1 << 20;  //!< larger requests get 413
  int threads = 8;                       //!< concurrent requests served
  double read_timeout_s = 5;             //!< a client that sends slower than this is dropped
  double write_timeout_s = 5;
};

class HttpFront {
 public:
  //! Binds and starts serving on its own threads. Throws std::runtime_error naming the address
  //! when it cannot bind.
  HttpFront(ToolService& service, HttpConfig config);
  ~HttpFront();  //!< stops and joins
  int port() const { return port_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int port_ = 0;
};

}  // namespace pom::node
