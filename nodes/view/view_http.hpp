#pragma once
// The browser view's HTTP server (cpp-httplib, kept in its own translation unit). GET only:
//   GET /                   the page (index.html of the asset folder)
//   GET /assets/<file>      the page's scripts and styles, from the asset folder only
//   GET /three/<file>       three.js (Debian's libjs-three folder), from that folder only
//   GET /api/snapshot       the memory as the view holds it (ViewModel::snapshot)
//   GET /api/events         Server-Sent Events: a "snapshot", then every change
//   GET /api/keyframe.jpg   the latest keyframe
//   GET /api/at?stamp=NS    the memory at a time, from the history (the time slider)
//   GET /api/health         object count, memory version, owner, stream clients
// Any other method is refused with 405, any other path with 404; a file path that leaves its
// folder (.., a symlink out of it, an encoded slash) is 404 too. A request whose Host header
// names another server than this one (DNS rebinding) is refused with 403.

#include <atomic>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "view_model.hpp"

namespace pom::view {

struct HttpOptions {
  std::string host = "127.0.0.1";  //!< loopback only unless told otherwise
  int port = 8780;                 //!< 0 = any free port (the log and the port file say which)
  std::string assets;              //!< the page's folder (index.html, view.js, view.css)
  std::string three;               //!< three.js's folder (build/three.module.js, examples/jsm)
  int threads = 16;                //!< concurrent requests, each event stream holds one
};

//! The regular file `relative` names under `root`, if it is one and stays inside `root` once
//! every symlink is resolved; nullopt otherwise (absent, a folder, or outside).
std::optional<std::filesystem::path> contained_file(const std::filesystem::path& root,
                                                    const std::string& relative);

class HttpServer {
 public:
  //! Binds and starts serving on its own threads. Throws std::runtime_error naming the address
  //! when it cannot bind, or the folder when an asset folder is missing.
  HttpServer(ViewModel& model, HttpOptions options);
  ~HttpServer();  //!< closes the event streams, stops and joins
  int port() const { return port_; }
  //! Event streams open now.
  int clients() const { return clients_->load(); }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::shared_ptr<std::atomic<int>> clients_ = std::make_shared<std::atomic<int>>(0);
  int port_ = 0;
};

}  // namespace pom::view
