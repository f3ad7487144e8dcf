#include "tool_service.hpp"

#include <algorithm>
#include <chrono>

#include "pom/memory/errors.hpp"

namespace pom::node {

// Store connections are opened on demand and kept, one per concurrent call.
ToolService::ToolService(std::shared_ptr<tools::Toolbox> toolbox, std::string store_path)
    : toolbox_(std::move(toolbox)), store_path_(std::move(store_path)) {}

std::unique_ptr<StoreReader> ToolService::acquire() {
  if (store_path_.empty()) return nullptr;
  {
    std::lock_guard<std::mutex> lock(pool_mu_);
    if (!pool_.empty()) {
      auto r = std::move(pool_.back());
      pool_.pop_back();
      return r;
    }
  }
  return std::make_unique<StoreReader>(store_path_);  // throws StoreError
}

void ToolService::release(std::unique_ptr<StoreReader> r) {
  if (!r) return;
  std::lock_guard<std::mutex> lock(pool_mu_);
  pool_.push_back(std::move(r));
}

void ToolService::add_frames(std::vector<FrameRecord>& frames, std::vector<FrameRecord> fresh) {
  for (FrameRecord& f : fresh) {
    f.keyframe.reset();  // the store keeps the images
    f.observations.clear();
    auto it = std::lower_bound(frames.begin(), frames.end(), f.frame_id,
                               [](const FrameRecord& a, FrameId id) { return a.frame_id < id; });
    if (it != frames.end() && it->frame_id == f.frame_id) continue;
    frames.insert(it, std::move(f));
  }
}

ToolReplyData ToolService::call(const std::string& tool, const nlohmann::json& args) {
  const auto t0 = std::chrono::steady_clock::now();
  ToolReplyData out;
  std::unique_ptr<StoreReader> store;
  try {
    store = acquire();
  } catch (const StoreError& e) {
    // Served without the store: the tools that need it say so.
    out.error = e.what();
  }
  {
    std::shared_lock<std::shared_mutex> lock(mu_);
    tools::ToolSources src;
    src.objects = &memory_;
    src.frames = &frames_;
    src.store = store.get();
    src.memory_version = memory_.version();
    src.generation = generation_;
    src.release_before_vlm = [&lock] { lock.unlock(); };
    out.memory_version = memory_.version();
    try {
      tools::ToolResult r = toolbox_->call(tool, args, src);
      out.text = std::move(r.text);
      out.result = std::move(r.result);
      out.error.clear();
    } catch (const tools::ToolError& e) {
      out.status = e.status();
      out.error = e.what();
    } catch (const std::exception& e) {
      out.status = 500;
      out.error = tool + ": internal error: " + e.what();
    }
  }
  release(std::move(store));
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

nlohmann::json ToolService::describe() {
  nlohmann::json tools = nlohmann::json::array();
  for (const tools::ToolSpec& s : tools::Toolbox::specs()) {
    nlohmann::json params = nlohmann::json::array();
    for (const tools::ParamSpec& p : s.params) {
      nlohmann::json j = {{"name", p.name}, {"type", p.type}, {"description", p.description}};
      if (!p.default_value.is_null()) j["default"] = p.default_value;
      params.push_back(j);
    }
    tools.push_back({{"name", s.name},
                     {"description", s.description},
                     {"params", params},
                     {"uses_vlm", s.uses_vlm}});
  }
  std::shared_lock<std::shared_mutex> lock(mu_);
  return {{"tools", tools},
          {"categories", toolbox_->categories(memory_)},
          {"memory_version", memory_.version()}};
}

nlohmann::json ToolService::health() {
  std::shared_lock<std::shared_mutex> lock(mu_);
  return {{"status", "ok"},
          {"memory_version", memory_.version()},
          {"objects", memory_.size()},
          {"frames", frames_.size()},
          {"store", store_path_.empty() ? nlohmann::json() : nlohmann::json(store_path_)},
          {"text_model", toolbox_->has_text_model()},
          {"vlm", toolbox_->has_vlm()}};
}

}  // namespace pom::node
