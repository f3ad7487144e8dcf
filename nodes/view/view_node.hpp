#pragma once
// pom_view: a live 3D view of the memory in the browser. It reads the memory from the bus only
// (pom/object of the owner it follows, pom/frame_record for the trajectory and the keyframes,
// pom/owner for the owner's presence), never writes it, and serves one page on 127.0.0.1 with
// the changes as Server-Sent Events (view_http.hpp). With --store it also reads the owner's
// SQLite file once, read-only, for the history from before it started (the time slider).
//   pom_view [--domain N] [--host 127.0.0.1] [--port 8780] [--port-file F] [--store memory.db]

#include <fstream>

#include "convert.hpp"
#include "pipeline.hpp"
#include "pom/memory/errors.hpp"
#include "pom/memory/store_reader.hpp"
#include "pom/options/install_paths.hpp"
#include "runner.hpp"
#include "view_http.hpp"
#include "view_model.hpp"

namespace pom::node {

class View : public Node {
 public:
  struct Options {
    view::HttpOptions http;
    std::string port_file;  //!< written with the bound port (for port 0)
    std::string store;      //!< the owner's memory.db, read once for the history; "" = none
  };
  static void declare(options::OptionSet& set, Options& o) {
    set.add("host", o.http.host, "address to serve the page on");
    set.add("port", o.http.port, "HTTP port (0 = any free port)", options::Range::closed(0, 65535));
    set.add("port_file", o.port_file, "file to write the bound HTTP port to");
    set.add("assets", o.http.assets, "the page's folder (default: <data dir>/view)");
    set.add("three", o.http.three, "three.js's folder (Debian's libjs-three)");
    set.add("store", o.store, "the owner's SQLite file, read once (read-only) for the history");
    set.add("http_threads", o.http.threads, "concurrent HTTP requests (each page holds one)",
            options::Range::closed(2, 256));
  }

  View(NodeContext& ctx, const Options& o)
      : ctx_(ctx),
        store_(o.store.empty() ? "" : ctx.options().resolve(o.store)),
        objects_(ctx),
        owners_(ctx.owners()),
        records_(ctx.reader<pom_msgs_FrameRecord>(topics::kFrameRecord)) {
    view::HttpOptions http = o.http;
    if (http.assets.empty()) http.assets = options::data_dir() + "/view";
    if (http.three.empty()) http.three = "/usr/share/javascript/three";
    load_store();
    http_ = std::make_unique<view::HttpServer>(model_, http);
    if (!o.port_file.empty()) std::ofstream(o.port_file) << http_->port() << "\n";
    ctx.log("serving the view on http://" + http.host + ":" + std::to_string(http_->port()) +
            "/ (assets " + http.assets + ", three.js " + http.three + ")");
  }

  std::chrono::milliseconds period() const override { return std::chrono::milliseconds(50); }

  void spin_once() override {
    if (!store_.empty() && !loaded_) load_store();
    std::int64_t oldest_ns = 0;  // the earliest publication taken now: the bus's delay
    const auto note = [&](std::int64_t published_ns) {
      if (oldest_ns == 0 || published_ns < oldest_ns) oldest_ns = published_ns;
    };
    int n = 0;
    try {
      n = objects_.take_stamped(
          [&](const ObjectEntry& e, std::uint64_t version, std::int64_t published_ns) {
            follow_owner();
            model_.upsert(e, version, published_ns);
            note(published_ns);
          },
          [&](ObjectId id, std::uint64_t version, std::int64_t published_ns) {
            follow_owner();
            model_.remove(id, version, published_ns);
            note(published_ns);
          });
    } catch (const InputError& e) {
      // A malformed entry is not shown; the samples after it are taken on the next turn.
      ctx_.health().rejected(std::string("object entry: ") + e.what());
      ctx_.log(std::string("refused an object entry: ") + e.what());
    }
    if (n > 0) loaded_ = true;  // the history goes on from the bus now
    follow_owner();
    model_.flush();
    records_.take([&](const pom_msgs_FrameRecord& m, const dds_sample_info_t&) {
      try {
        model_.add_frame(from_msg(m));
      } catch (const InputError& e) {
        ctx_.health().rejected(std::string("frame record: ") + e.what());
      }
    });
    // Health's latency: the owner's publication to this view (one host, one clock).
    if (n > 0) ctx_.health().processed(double(now_ns() - oldest_ns) / 1e6);
    ctx_.health().set_memory_version(model_.memory_version());
  }

 private:
  //! The owner this view follows: alive or not, and whether it is another one than before.
  void follow_owner() {
    const ClaimInfo* followed = owners_.roster().followed();
    const std::uint64_t token = followed ? followed->token : 0;
    const bool alive = followed && owners_.roster().alive().count(token) > 0;
    const bool changed = token != 0 && followed_ != 0 && token != followed_;
    if (token != 0) followed_ = token;
    model_.set_owner(alive, followed ? describe(*followed) : "none", changed);
    if (changed) ctx_.log("following another memory owner: " + describe(*followed));
  }

  //! The owner's store, once: the history from before this view started and the trajectory.
  void load_store() {
    if (store_.empty()) return;
    try {
      StoreReader store(store_);
      MemorySnapshot snapshot = store.load();
      const std::vector<FrameId> keyframes = store.keyframe_ids();
      if (!keyframes.empty()) show_keyframe(store, snapshot, keyframes.back());
      model_.load_history(snapshot);
      loaded_ = true;
      ctx_.log("history loaded from " + store_);
    } catch (const StoreCorrupt& e) {
      // A store that breaks its rules gives no history; the bus still gives the memory.
      ctx_.log(std::string("history not loaded: ") + e.what());
      loaded_ = true;
    } catch (const StoreError& e) {
      if (!store_warned_) ctx_.log(std::string("store not readable yet: ") + e.what());
      store_warned_ = true;
    }
  }

  //! The store's keyframe of `frame`, with the pose of that frame.
  void show_keyframe(const StoreReader& store, const MemorySnapshot& snapshot, FrameId frame) {
    std::optional<Keyframe> k = store.keyframe(frame);
    if (!k) return;
    for (const FrameRecord& f : snapshot.frames) {
      if (f.frame_id != frame) continue;
      FrameRecord r;
      r.frame_id = f.frame_id;
      r.stamp = f.stamp;
      r.pose = f.pose;
      r.keyframe = std::make_shared<Keyframe>(std::move(*k));
      model_.set_keyframe(r);
      return;
    }
  }

  NodeContext& ctx_;
  std::string store_;
  view::ViewModel model_;
  OwnerObjects objects_;  //!< pom/object of the owner followed (claim.hpp)
  ClaimWatcher& owners_;
  Reader<pom_msgs_FrameRecord> records_;
  std::unique_ptr<view::HttpServer> http_;
  std::uint64_t followed_ = 0;
  bool loaded_ = false;  //!< the store was read, or the bus brought the memory first
  bool store_warned_ = false;
};

}  // namespace pom::node
