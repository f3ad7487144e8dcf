#pragma once
// The perception tools of Appendix F over the persistent object memory, the temporal memory and
// the store: query_db, retrieve_objects_by_appearance / _by_environment, temporal_loc,
// spatial_loc, frame_vqa / object_vqa, listings, and the embodied-action preconditions of
// Appendix G answered from the memory. Each tool returns structured JSON and the paper's text
// format (what an LLM agent reads). docs/tools.md documents every tool with examples.
//
// Not a node: the tool server (nodes/tool_server) feeds it the memory it replicates from the bus
// and a read-only store connection; tests and the offline runner feed it a loaded memory.

#include <functional>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "pom/memory/memory.hpp"
#include "pom/memory/store_reader.hpp"
#include "pom/memory/text_encoder.hpp"
#include "pom/tools/text_match.hpp"

namespace pom::llm {
class ChatBackend;
}

namespace pom::tools {

//! A call that cannot be answered. `status` is HTTP-style: 400 bad arguments, 404 unknown tool
//! or object/frame, 422 a valid call the memory cannot answer (no keyframe), 503 a backend the
//! tool needs is not configured or failed, 504 a time limit.
class ToolError : public std::runtime_error {
 public:
  ToolError(int status, const std::string& message)
      : std::runtime_error(message), status_(status) {}
  int status() const { return status_; }

 private:
  int status_;
};

struct ToolResult {
  nlohmann::json result;  //!< structured (docs/tools.md)
  std::string text;       //!< the paper's text format
};

struct ParamSpec {
  std::string name;
  std::string type;  //!< "string", "integer", "number", "boolean", "array"
  std::string description;
  nlohmann::json default_value;  //!< null = required
};

struct ToolSpec {
  std::string name;
  std::string description;  //!< what the LLM reads in the prompt's {tools}
  std::vector<ParamSpec> params;
  bool uses_vlm = false;  //!< calls the VLM when one is configured
};

struct ToolboxConfig {
  std::size_t max_rows = 1000;     //!< query_db: rows returned at most (a note marks the cut)
  double max_query_seconds = 2.0;  //!< query_db: the statement is interrupted after this
  int default_k = 5;               //!< retrieval: results when k is not given
  int max_k = 100;
  //! CLIP text-vs-image cosine a retrieved object must reach (VideoAgent's 0.26).
  double clip_threshold = 0.26;
  //! Built-in environment score: exp(-d^2 / 2 sigma^2) of the distance to an object the query
  //! names (or that makes the room it names), metres.
  double environment_sigma_m = 1.5;
  double environment_min_score = 0.1;  //!< below this an object is not "in the environment"
  //! spatial_loc: the objects that score best for the text (this many at most) are clustered
  //! by DBSCAN with this radius and one point per cluster (as the authors cluster waypoints).
  int spatial_top_objects = 30;
  double spatial_strong_fraction = 0.5;  //!< clustered: objects scoring >= this x the best
  double cluster_eps_m = 0.5;
  int spatial_results = 3;   //!< Appendix F: the top-3 positions
  int temporal_results = 5;  //!< Appendix F: the top-5 frames
  //! temporal_loc returns frames this far apart (s) while the video has enough such moments.
  double temporal_min_gap_s = 1;
  double reach_m = 2.0;  //!< Appendix G: PICK / PLACE / OPEN / CLOSE within 2.0 m
  //! PICK: objects up to this volume (m^3) and longest side (m) are taken to be pickable.
  double pickable_max_volume = 0.03, pickable_max_side = 0.8;
  int max_vlm_image_width = 640;
  bool include_tentative = false;  //!< tentative entries are left out unless asked
};

//! What a call reads. The caller keeps them unchanged during the call (the tool server holds
//! its reader lock).
struct ToolSources {
  const Memory* objects = nullptr;                   //!< entries (a replica is fine)
  const std::vector<FrameRecord>* frames = nullptr;  //!< temporal memory, by frame id
  const StoreReader* store = nullptr;  //!< SQL, keyframes, history (nullptr: not available)
  std::uint64_t memory_version = 0;
  //! Bumped by the owner of `objects` on every change to it: the retrieval tools keep a flat
  //! index of the objects per generation. 0: unknown, the index is made for each call.
  std::uint64_t generation = 0;
  //! Called by the VQA tools once they have taken what they need and before they wait for the
  //! VLM (seconds): the caller's lock on the sources can be released there. May be empty.
  std::function<void()> release_before_vlm;
};

struct ObjectIndex;

class Toolbox {
 public:
  //! `text` (nullable): a text model in the space of the OBJ / CTX features (CLIP); without it
  //! retrieval uses the built-in matcher. `vlm` (nullable): the VQA backend; without it the
  //! VQA tools answer from the memory what they can and say when a question needs a VLM.
  Toolbox(ToolboxConfig config, std::shared_ptr<const TextEncoder> text,
          std::shared_ptr<llm::ChatBackend> vlm);
  ~Toolbox();

  static const std::vector<ToolSpec>& specs();
  //! Runs tool `name` with named arguments `args` (a JSON object; unknown or mistyped
  //! arguments are a 400). Throws ToolError.
  ToolResult call(const std::string& name, const nlohmann::json& args,
                  const ToolSources& sources) const;

  //! The categories of the memory's (non-tentative) objects, sorted (the prompt's
  //! {categories_list}).
  std::vector<std::string> categories(const Memory& memory) const;
  const ToolboxConfig& config() const { return config_; }
  bool has_text_model() const { return text_ != nullptr; }
  bool has_vlm() const { return vlm_ != nullptr; }

 private:
  struct Call;
  std::shared_ptr<const ObjectIndex> index_of(const ToolSources& sources) const;

  ToolboxConfig config_;
  std::shared_ptr<const TextEncoder> text_;
  std::shared_ptr<llm::ChatBackend> vlm_;
  TextMatcher matcher_;
  mutable std::mutex index_mu_;
  mutable std::shared_ptr<const ObjectIndex> index_;  // of index_memory_ at index_generation_
  mutable const Memory* index_memory_ = nullptr;
  mutable std::uint64_t index_generation_ = 0;
};

}  // namespace pom::tools
