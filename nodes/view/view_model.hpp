#pragma once
// What the browser view shows, kept apart from DDS and HTTP: the objects of the memory as the
// owner published them, the camera trajectory and the latest keyframe from the frame records,
// the owner's presence, the memory's history (libmemory's History) for the time slider, and a
// numbered log of changes that the event stream sends (Server-Sent Events, view_http.hpp).
//
// The bus thread (the node) writes; any number of HTTP threads read. Every method is safe to
// call from any thread.

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "pom/memory/history.hpp"
#include "pom/memory/memory.hpp"

namespace pom::view {

struct ViewModelConfig {
  //! Camera poses kept for the trajectory (the oldest go first), one per frame record.
  std::size_t max_trajectory = 20000;
  //! Changes kept for stream clients that fell behind; a client further behind gets a new
  //! snapshot.
  std::size_t max_events = 2000;
};

//! One message of the event stream: an SSE event name and its JSON data.
struct ViewEvent {
  std::uint64_t seq = 0;
  std::string name;  //!< "objects", "frame", "keyframe", "owner", "reset"
  std::string data;  //!< one line of JSON
};

class ViewModel {
 public:
  explicit ViewModel(ViewModelConfig config = {});

  // --- the bus side -------------------------------------------------------------------------

  //! The owner published `entry` at memory version `version`, at `published_ns` (its source
  //! timestamp, ns since the epoch). Queued until flush().
  void upsert(const ObjectEntry& entry, std::uint64_t version, std::int64_t published_ns);
  //! The owner disposed object `id`. Queued until flush().
  void remove(ObjectId id, std::uint64_t version, std::int64_t published_ns);
  //! A frame record: a pose of the trajectory, and the keyframe when it has one. The keyframe
  //! JPEG is kept (the latest only) for GET /api/keyframe.
  void add_frame(const FrameRecord& record);
  //! Only the keyframe of `record` (a store's latest, for a view started late).
  void set_keyframe(const FrameRecord& record);
  //! The memory as a store holds it (the history before this view started, the trajectory of
  //! its frames); entries are not shown until the bus brings them.
  void load_history(const MemorySnapshot& snapshot);
  //! The owner this view follows is alive (`alive`), described as `who`. An owner that is not
  //! the one before (`changed`) drops every object shown: its own entries follow.
  void set_owner(bool alive, const std::string& who, bool changed);
  //! Sends the queued object changes as one "objects" event.
  void flush();
  //! Wakes every stream client: the server is stopping.
  void close();

  // --- the HTTP side ------------------------------------------------------------------------

  //! Everything the page needs to draw the memory now, with the sequence number of the last
  //! event it includes.
  nlohmann::json snapshot(std::uint64_t* seq) const;
  //! Events with seq > `after`, waiting up to `timeout` for one. Returns false when `after` is
  //! older than the events kept (the client needs a new snapshot) or the model is closed.
  bool events_after(std::uint64_t after, std::vector<ViewEvent>& out,
                    std::chrono::milliseconds timeout) const;
  bool closed() const;
  //! The latest keyframe (JPEG bytes) and its frame id; nullopt before the first.
  std::optional<std::pair<FrameId, std::string>> keyframe() const;
  //! The memory at `stamp` (ns) from the history: every object that was there then, with its
  //! box, STATE, relations, presence and dynamic flag of that time, and the trajectory up to it.
  nlohmann::json at(StampNs stamp) const;
  std::size_t object_count() const;
  //! {"alive": bool, "who": "pid ... on host ..."}
  nlohmann::json owner() const;
  std::uint64_t memory_version() const;

 private:
  void push_locked(const std::string& name, const nlohmann::json& data);
  void set_keyframe_locked(const FrameRecord& record);
  void record_history_locked(const ObjectEntry* before, const ObjectEntry* after);
  nlohmann::json owner_json_locked() const;
  nlohmann::json pose_json(const FrameRecord& r) const;

  ViewModelConfig config_;
  mutable std::mutex mu_;
  mutable std::condition_variable changed_;
  bool closed_ = false;
  std::map<ObjectId, ObjectEntry> entries_;  //!< shown: from the owner followed now
  //! The last entry known of every object (from the bus or the store), also across a change of
  //! owner: what the next sample is compared with for the history.
  std::map<ObjectId, ObjectEntry> last_known_;
  std::map<ObjectId, std::int64_t> published_ns_;  //!< of each entry shown
  //! Categories of every object ever seen (the history does not keep them): what the time
  //! slider labels an object with that is gone now.
  std::map<ObjectId, std::string> categories_;
  std::uint64_t version_ = 0;
  nlohmann::json pending_upserts_ = nlohmann::json::array();
  nlohmann::json pending_removals_ = nlohmann::json::array();
  std::deque<FrameRecord> trajectory_;  //!< poses only (no features, no observations)
  std::optional<FrameRecord> last_keyframe_;
  std::string keyframe_jpeg_;
  History history_;
  FrameId clock_frame_ = -1;  //!< the latest frame known: when a change happened
  StampNs clock_stamp_ = 0;
  bool owner_alive_ = false;
  std::string owner_;
  std::deque<ViewEvent> events_;
  std::uint64_t seq_ = 0;
};

}  // namespace pom::view
