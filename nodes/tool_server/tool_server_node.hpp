#pragma once
// pom_tool_server: the perception tools of Appendix F as a node (docs/tools.md). It reads the
// memory from the bus (pom/object of the owner it follows, pom/frame_record) and the owner's
// store read-only, never
// writes either, and answers over HTTP/JSON (http_front.hpp) and over DDS
// (pom/tool_request -> pom/tool_reply).

#include <cstdlib>
#include <fstream>

#include "convert.hpp"
#include "http_front.hpp"
#include "pipeline.hpp"
#include "pom/llm/openai_chat_client.hpp"
#include "pom/memory/config.hpp"
#include "pom/memory/errors.hpp"
#include "pom/memory/text_encoder.hpp"
#include "runner.hpp"
#include "tool_service.hpp"

namespace pom::node {

class ToolServer : public Node {
 public:
  struct Options {
    std::string store;  //!< the owner's memory.db (read-only); "" = none
    HttpConfig http;
    std::string token_env;  //!< environment variable holding the bearer token
    std::string port_file;  //!< written with the bound port (for port 0)
    tools::ToolboxConfig toolbox;
    TextEncoderConfig text;
    llm::ChatConfig vlm;
    double store_poll_s = 1.0;
  };
  static void declare(options::OptionSet& set, Options& o) {
    set.add("store", o.store, "the memory owner's SQLite file, opened read-only");
    set.add("bind", o.http.bind, "HTTP bind address");
    set.add("port", o.http.port, "HTTP port (0 = any free port)", options::Range::closed(0, 65535));
    set.add("token_env", o.token_env,
            "environment variable with the bearer token HTTP clients must send");
    set.add("port_file", o.port_file, "file to write the bound HTTP port to");
    set.add("http_threads", o.http.threads, "concurrent HTTP requests",
            options::Range::closed(1, 256));
    set.add("max_body_bytes", o.http.max_body_bytes, "largest HTTP request body",
            options::Range::closed(64, 64 << 20));
    set.add("max_rows", o.toolbox.max_rows, "query_db: rows returned at most",
            options::Range::closed(1, 100000));
    set.add("max_query_seconds", o.toolbox.max_query_seconds, "query_db: time limit",
            options::Range::closed(0.01, 60));
    set.add("include_tentative", o.toolbox.include_tentative,
            "tools also list tentative (unconfirmed) objects");
    set.config_extra([&o](options::YamlSection& root) {
      read_text_encoder(root.child("text"), o.text);
      options::YamlSection v = root.child("vlm");
      llm::read_chat_config(v, o.vlm);
    });
  }

  ToolServer(NodeContext& ctx, const Options& o)
      : ctx_(ctx),
        options_(o),
        service_(make_toolbox(ctx, o), ctx.options().resolve(o.store)),
        objects_(ctx),
        records_(ctx.reader<pom_msgs_FrameRecord>(topics::kFrameRecord)),
        requests_(ctx.reader<pom_msgs_ToolRequest>(topics::kToolRequest)),
        replies_(ctx.writer<pom_msgs_ToolReply>(topics::kToolReply)) {
    catch_up_from_store();
    HttpConfig http = o.http;
    if (!o.token_env.empty()) {
      const char* t = std::getenv(o.token_env.c_str());
      if (!t || !*t) {
        throw options::OptionError("token_env: environment variable " + o.token_env +
                                   " is not set (or empty)");
      }
      http.token = t;
    }
    http_ = std::make_unique<HttpFront>(service_, http);
    if (!o.port_file.empty()) std::ofstream(o.port_file) << http_->port() << "\n";
    ctx.log("serving " + std::to_string(tools::Toolbox::specs().size()) + " tools on http://" +
            http.bind + ":" + std::to_string(http_->port()) +
            (http.token.empty() ? "" : " (bearer token required)") + " and " +
            topics::kToolRequest + "; store " +
            (service_.store_path().empty() ? std::string("none") : service_.store_path()));
  }

  std::chrono::milliseconds period() const override { return std::chrono::milliseconds(100); }

  void spin_once() override {
    std::vector<FrameRecord> fresh;
    records_.take([&](const pom_msgs_FrameRecord& m, const dds_sample_info_t&) {
      fresh.push_back(from_msg(m));
    });
    std::uint64_t version = 0;
    service_.update([&](Memory& memory, std::vector<FrameRecord>& frames) {
      const int objects = objects_.take(
          [&](const ObjectEntry& e, std::uint64_t version) { memory.replicate(e, version); },
          [&](ObjectId id, std::uint64_t version) { memory.replicate_removal(id, version); });
      ToolService::add_frames(frames, std::move(fresh));
      version = memory.version();
      return objects > 0;
    });
    ctx_.health().set_memory_version(version);
    // The frame-record topic is volatile: what was published before this node started, or
    // while it was down, comes from the store.
    if (std::chrono::steady_clock::now() - last_store_poll_ >
        std::chrono::duration<double>(options_.store_poll_s)) {
      catch_up_from_store();
    }
    serve_dds_requests();
  }

 private:
  static std::shared_ptr<tools::Toolbox> make_toolbox(NodeContext& ctx, const Options& o) {
    TextEncoderConfig text = o.text;
    for (std::string* p : {&text.model_path, &text.token_embedding_path, &text.vocab_path}) {
      if (!p->empty()) *p = ctx.options().resolve(*p);
    }
    std::shared_ptr<const TextEncoder> encoder = make_text_encoder(text);
    std::shared_ptr<llm::ChatBackend> vlm;
    if (!o.vlm.base_url.empty()) vlm = std::make_shared<llm::OpenAiChatClient>(o.vlm);
    ctx.log(std::string("text: ") + (encoder ? encoder->model_name() : "built-in matcher") +
            "; vlm: " + (vlm ? vlm->name() : "none (answers from the memory)"));
    return std::make_shared<tools::Toolbox>(o.toolbox, encoder, vlm);
  }

  void catch_up_from_store() {
    last_store_poll_ = std::chrono::steady_clock::now();
    if (service_.store_path().empty()) return;
    try {
      StoreReader store(service_.store_path());
      if (!loaded_) {
        // The memory as the store has it, once; the bus (readers made before this) brings
        // every change after it. A store written offline (pom_offline) is served this way.
        MemorySnapshot snap = store.load();
        std::vector<FrameRecord> frames = std::move(snap.frames);
        snap.frames.clear();
        snap.history.clear();
        snap.applied_update_ids.clear();
        const std::size_t n = snap.entries.size();
        service_.update([&](Memory& memory, std::vector<FrameRecord>& kept) {
          if (memory.size() == 0) memory.load(std::move(snap));
          ToolService::add_frames(kept, std::move(frames));
        });
        loaded_ = true;
        ctx_.log("loaded " + std::to_string(n) + " objects from " + service_.store_path());
        return;
      }
      FrameId last = -1;
      service_.update([&](Memory&, std::vector<FrameRecord>& frames) {
        if (!frames.empty()) last = frames.back().frame_id;
        return false;
      });
      std::vector<FrameRecord> fresh = store.frames_after(last);
      if (fresh.empty()) return;
      service_.update([&](Memory&, std::vector<FrameRecord>& frames) {
        ToolService::add_frames(frames, std::move(fresh));
        return false;
      });
    } catch (const StoreCorrupt&) {
      // A store that breaks its rules (docs/protocol.md, What the store checks on load) is not
      // served at all: the node ends with the error, as the memory owner does.
      throw;
    } catch (const StoreError& e) {
      if (!store_warned_) ctx_.log(std::string("store not readable yet: ") + e.what());
      store_warned_ = true;
    }
  }

  void serve_dds_requests() {
    std::vector<std::pair<std::string, std::string>> ids;  // request id, tool
    std::vector<nlohmann::json> args;
    requests_.take([&](const pom_msgs_ToolRequest& m, const dds_sample_info_t&) {
      const auto t0 = std::chrono::steady_clock::now();
      Msg<pom_msgs_ToolReply> reply(&pom_msgs_ToolReply_desc);
      reply->request_id = dup(str(m.request_id));
      reply->tool = dup(str(m.tool));
      ToolReplyData r;
      try {
        const std::string a = str(m.args_json);
        r = service_.call(str(m.tool),
                          a.empty() ? nlohmann::json::object() : nlohmann::json::parse(a));
      } catch (const nlohmann::json::exception& e) {
        r.status = 400;
        r.error = "args_json is not valid JSON: " + std::string(e.what());
      }
      if (r.status != 200) ctx_.health().rejected(r.error);
      reply->status = std::uint16_t(r.status);
      reply->text = dup(r.text);
      reply->result_json = dup(r.result.is_null() ? "" : r.result.dump());
      reply->error = dup(r.error);
      reply->memory_version = r.memory_version;
      replies_.write(*reply);
      ctx_.health().processed(since_ms(t0));
    });
  }

  NodeContext& ctx_;
  Options options_;
  ToolService service_;
  OwnerObjects objects_;  //!< pom/object of the owner this server follows (claim.hpp)
  Reader<pom_msgs_FrameRecord> records_;
  Reader<pom_msgs_ToolRequest> requests_;
  Writer<pom_msgs_ToolReply> replies_;
  std::unique_ptr<HttpFront> http_;
  std::chrono::steady_clock::time_point last_store_poll_{};
  bool store_warned_ = false;
  bool loaded_ = false;  //!< the store's snapshot was read
};

}  // namespace pom::node
