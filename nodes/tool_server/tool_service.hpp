#pragma once
// The transport-free core of pom_tool_server: the memory it serves (objects replicated from the
// bus, the temporal memory from frame records and the store), a pool of read-only store
// connections, and one call = one tool run under a reader lock. The HTTP front (http_front.cpp)
// and the DDS request/reply loop (tool_server_node.hpp) both call ToolService::call.

#include <condition_variable>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <shared_mutex>
#include <string>
#include <type_traits>
#include <vector>

#include "pom/memory/memory.hpp"
#include "pom/memory/store_reader.hpp"
#include "pom/tools/toolbox.hpp"

namespace pom::node {

struct ToolReplyData {
  int status = 200;
  std::string text;
  nlohmann::json result;
  std::string error;
  std::uint64_t memory_version = 0;
  double seconds = 0;
};

class ToolService {
 public:
  //! `store_path` "" = no store (query_db, keyframes and history answer 503).
  ToolService(std::shared_ptr<tools::Toolbox> toolbox, std::string store_path);

  //! Runs one tool; never throws (errors become a status and a message).
  ToolReplyData call(const std::string& tool, const nlohmann::json& args);
  //! GET /v1/tools: the specs, the memory's categories and version.
  nlohmann::json describe();
  nlohmann::json health();

  //! Writer side (the node's loop): `f` changes the memory or the frames under the write lock.
  //! An `f` that returns bool says whether it changed the objects (false: frames only or
  //! nothing), so the tools keep their object index; any other `f` is taken to change them.
  template <typename F>
  void update(F&& f) {
    std::unique_lock<std::shared_mutex> lock(mu_);
    if constexpr (std::is_same_v<std::invoke_result_t<F, Memory&, std::vector<FrameRecord>&>,
                                 bool>) {
      bool changed;
      try {
        changed = f(memory_, frames_);
      } catch (...) {
        ++generation_;  // a throwing f may have changed part of the memory
        throw;
      }
      if (changed) ++generation_;
    } else {
      ++generation_;
      f(memory_, frames_);
    }
  }
  //! Adds frame records (kept sorted by frame id; known ids are skipped). Caller holds no lock.
  static void add_frames(std::vector<FrameRecord>& frames, std::vector<FrameRecord> fresh);
  const std::string& store_path() const { return store_path_; }

 private:
  struct Lease;
  std::unique_ptr<StoreReader> acquire();
  void release(std::unique_ptr<StoreReader> r);

  std::shared_ptr<tools::Toolbox> toolbox_;
  std::string store_path_;
  std::shared_mutex mu_;
  Memory memory_;
  std::vector<FrameRecord> frames_;
  std::uint64_t generation_ = 1;  // of memory_, for the tools' object index (never 0)
  std::mutex pool_mu_;
  std::vector<std::unique_ptr<StoreReader>> pool_;
};

}  // namespace pom::node
