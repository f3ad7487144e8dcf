#include "view_http.hpp"

#include <httplib.h>

#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace pom::view {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// Debian's cpp-httplib compresses a response whose type starts with text/ or is exactly
// application/json or application/javascript, with brotli when the client accepts it, as
// browsers do: three.js (1.1 MB) then took 2.3 to 6 s to send here, 0.04 s uncompressed. The
// types below say the same with a charset parameter, which it leaves alone (loopback needs no
// compression).
constexpr const char* kJson = "application/json; charset=utf-8";

void send_json(httplib::Response& res, int status, const json& body) {
  res.status = status;
  res.set_header("Cache-Control", "no-store");
  res.set_content(body.dump(), kJson);
}

void send_error(httplib::Response& res, int status, const std::string& message) {
  send_json(res, status, {{"error", message}});
}

const char* content_type(const fs::path& p) {
  const std::string ext = p.extension().string();
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "application/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".json") return kJson;
  if (ext == ".png") return "image/png";
  if (ext == ".jpg" || ext == ".jpeg") return "image/jpeg";
  if (ext == ".svg") return "image/svg+xml";
  return "application/octet-stream";
}

//! Serves `relative` from `root`, or a 404 that does not say why (inside or not).
void send_file(httplib::Response& res, const fs::path& root, const std::string& relative) {
  const std::optional<fs::path> file = contained_file(root, relative);
  if (!file) {
    send_error(res, 404, "no such file");
    return;
  }
  std::ifstream in(*file, std::ios::binary);
  std::ostringstream body;
  body << in.rdbuf();
  res.status = 200;
  res.set_content(body.str(), content_type(*file));
}

fs::path folder(const std::string& path, const char* what) {
  std::error_code ec;
  const fs::path p = fs::canonical(path, ec);
  if (ec || !fs::is_directory(p)) {
    throw std::runtime_error(std::string("view: the ") + what + " folder '" + path +
                             "' does not exist (--" + what + ")");
  }
  return p;
}

//! The Host header names this server: its bind address, or a loopback name when it serves on
//! loopback, or anything when it serves on every interface (the user chose to).
bool known_host(const std::string& header, const std::string& bound) {
  if (bound == "0.0.0.0" || bound == "::") return true;
  std::string name = header;
  if (!name.empty() && name.front() == '[') {
    name = name.substr(0, name.find(']') + 1);  // [::1]:8780
  } else {
    name = name.substr(0, name.find(':'));
  }
  if (name == bound) return true;
  const bool loopback = bound == "127.0.0.1" || bound == "localhost" || bound == "::1";
  return loopback && (name == "127.0.0.1" || name == "localhost" || name == "[::1]");
}

std::string sse(const ViewEvent& e) {
  return "id: " + std::to_string(e.seq) + "\nevent: " + e.name + "\ndata: " + e.data + "\n\n";
}

//! One event stream: a snapshot first (again whenever the client fell too far behind), then
//! the changes after it, a comment line as keep-alive every second of silence.
class Stream {
 public:
  Stream(ViewModel& model, std::shared_ptr<std::atomic<int>> clients)
      : model_(model), clients_(std::move(clients)) {
    ++*clients_;
  }
  ~Stream() { --*clients_; }
  bool next(httplib::DataSink& sink) {
    if (model_.closed()) {
      sink.done();
      return true;
    }
    if (!started_) return snapshot(sink, "retry: 1000\n");
    std::vector<ViewEvent> events;
    if (!model_.events_after(seq_, events, std::chrono::milliseconds(1000))) {
      if (model_.closed()) {
        sink.done();
        return true;
      }
      return snapshot(sink, "");
    }
    std::string out;
    for (const ViewEvent& e : events) {
      out += sse(e);
      seq_ = e.seq;
    }
    if (out.empty()) out = ": keep-alive\n\n";
    return sink.write(out.data(), out.size());
  }

 private:
  bool snapshot(httplib::DataSink& sink, const std::string& prefix) {
    const json s = model_.snapshot(&seq_);
    started_ = true;
    const std::string out = prefix + sse({seq_, "snapshot", s.dump()});
    return sink.write(out.data(), out.size());
  }
  ViewModel& model_;
  std::shared_ptr<std::atomic<int>> clients_;
  bool started_ = false;
  std::uint64_t seq_ = 0;
};

}  // namespace

std::optional<fs::path> contained_file(const fs::path& root, const std::string& relative) {
  if (relative.empty() || relative.find('\0') != std::string::npos) return std::nullopt;
  std::error_code ec;
  const fs::path base = fs::canonical(root, ec);
  if (ec) return std::nullopt;
  const fs::path file = fs::canonical(base / fs::path(relative).relative_path(), ec);
  if (ec || !fs::is_regular_file(file, ec)) return std::nullopt;
  // Inside: every component of the base is a prefix of the file's (after symlinks).
  auto b = base.begin();
  auto f = file.begin();
  for (; b != base.end(); ++b, ++f) {
    if (f == file.end() || *b != *f) return std::nullopt;
  }
  return file;
}

struct HttpServer::Impl {
  httplib::Server server;
  std::thread thread;
  ViewModel* model = nullptr;
};

HttpServer::HttpServer(ViewModel& model, HttpOptions options) : impl_(std::make_unique<Impl>()) {
  impl_->model = &model;
  const fs::path assets = folder(options.assets, "assets");
  const fs::path three = folder(options.three, "three");
  httplib::Server& s = impl_->server;
  const int threads = std::max(2, options.threads);
  s.new_task_queue = [threads] { return new httplib::ThreadPool(std::size_t(threads)); };
  s.set_payload_max_length(1 << 16);
  s.set_read_timeout(std::chrono::seconds(5));
  s.set_write_timeout(std::chrono::seconds(5));
  const std::string host = options.host;
  s.set_pre_routing_handler([host](const httplib::Request& req, httplib::Response& res) {
    if (req.method != "GET") {
      res.set_header("Allow", "GET");
      send_error(res, 405, "method " + req.method + " is not allowed: the view answers GET only");
      return httplib::Server::HandlerResponse::Handled;
    }
    if (!known_host(req.get_header_value("Host"), host)) {
      // A page of another site whose name was pointed at 127.0.0.1 (DNS rebinding) names
      // itself in Host: it does not get the memory.
      send_error(res, 403, "Host '" + req.get_header_value("Host") + "' is not this server's");
      return httplib::Server::HandlerResponse::Handled;
    }
    return httplib::Server::HandlerResponse::Unhandled;
  });
  s.Get("/", [assets](const httplib::Request&, httplib::Response& res) {
    send_file(res, assets, "index.html");
  });
  s.Get(R"(/assets/(.+))", [assets](const httplib::Request& req, httplib::Response& res) {
    send_file(res, assets, req.matches[1]);
  });
  s.Get(R"(/three/(.+))", [three](const httplib::Request& req, httplib::Response& res) {
    send_file(res, three, req.matches[1]);
  });
  s.Get("/api/snapshot", [&model](const httplib::Request&, httplib::Response& res) {
    send_json(res, 200, model.snapshot(nullptr));
  });
  s.Get("/api/health",
        [&model, clients = clients_](const httplib::Request&, httplib::Response& res) {
          send_json(res, 200,
                    {{"objects", model.object_count()},
                     {"memory_version", model.memory_version()},
                     {"owner", model.owner()},
                     {"stream_clients", clients->load()}});
        });
  s.Get("/api/keyframe.jpg", [&model](const httplib::Request&, httplib::Response& res) {
    const auto k = model.keyframe();
    if (!k) {
      send_error(res, 404, "no keyframe yet");
      return;
    }
    res.set_header("Cache-Control", "no-store");
    res.set_header("X-Frame-Id", std::to_string(k->first));
    res.set_content(k->second, "image/jpeg");
  });
  s.Get("/api/at", [&model](const httplib::Request& req, httplib::Response& res) {
    const std::string v = req.get_param_value("stamp");
    std::size_t used = 0;
    long long stamp = 0;
    try {
      stamp = std::stoll(v, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (v.empty() || used != v.size()) {
      send_error(res, 400, "stamp: expected an integer time in nanoseconds, got '" + v + "'");
      return;
    }
    send_json(res, 200, model.at(stamp));
  });
  s.Get("/api/events",
        [&model, clients = clients_](const httplib::Request&, httplib::Response& res) {
          res.set_header("Cache-Control", "no-store");
          auto stream = std::make_shared<Stream>(model, clients);
          res.set_chunked_content_provider(
              "text/event-stream",
              [stream](std::size_t, httplib::DataSink& sink) { return stream->next(sink); });
        });
  s.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
    if (!res.body.empty()) return;  // a handler's own error
    if (res.status == 404) {
      send_error(res, 404, "no such path: " + req.path);
    } else {
      send_error(res, res.status, "request refused");
    }
  });
  if (options.port == 0) {
    port_ = s.bind_to_any_port(options.host);
    if (port_ <= 0) throw std::runtime_error("view: cannot bind to " + options.host);
  } else {
    if (!s.bind_to_port(options.host, options.port)) {
      throw std::runtime_error("view: cannot bind to " + options.host + ":" +
                               std::to_string(options.port) + " (in use?)");
    }
    port_ = options.port;
  }
  impl_->thread = std::thread([this] { impl_->server.listen_after_bind(); });
}

HttpServer::~HttpServer() {
  impl_->model->close();
  impl_->server.stop();
  if (impl_->thread.joinable()) impl_->thread.join();
}

}  // namespace pom::view
