#pragma once
// The memory's history (ours; docs/algorithms.md, History): per object, time-indexed change
// points of its location (box), STATE, relations, presence (tentative / confirmed / absent /
// removed) and dynamic flag. A change point says "from this frame on, the field has this value";
// the segments of a field run from one change point to the next. The memory computes them while
// it applies batches, the store keeps them in SQLite (object_history), and they answer "where
// was the mug at t" and "when was the fridge last open".

#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "pom/memory/object_entry.hpp"

namespace pom {

enum class HistoryField : std::uint8_t {
  kBox = 0,        //!< "x0 y0 z0 x1 y1 z1" (metres)
  kState = 1,      //!< to_string(ObjectState)
  kRelations = 2,  //!< "on 3, in 5" (sorted), "" for none
  kPresence = 3,   //!< to_string(TrackStatus), "removed", or "merged into N"
  kDynamic = 4,    //!< "true" / "false"
};
std::string_view to_string(HistoryField f);
//! "box", "state", "relations", "presence", "dynamic". Throws InputError.
HistoryField history_field_from_string(std::string_view s);

struct HistoryEvent {
  ObjectId object_id = -1;
  HistoryField field = HistoryField::kBox;
  FrameId frame = -1;  //!< the frame of the batch that made the change (or the latest one)
  StampNs stamp = 0;
  std::string value;
  bool operator==(const HistoryEvent& o) const {
    return object_id == o.object_id && field == o.field && frame == o.frame && stamp == o.stamp &&
           value == o.value;
  }
};

struct HistorySegment {
  FrameId from_frame = -1, to_frame = -1;  //!< to: the next change's frame; -1 while open
  StampNs from_stamp = 0, to_stamp = 0;    //!< to_stamp 0 while open
  std::string value;
};

//! The value an entry's field is recorded as.
std::string history_value(const ObjectEntry& e, HistoryField field);
//! Parses a kBox value. Throws InputError.
Aabb box_from_history_value(const std::string& value);

struct HistoryConfig {
  //! A new location change point is recorded when the box's centre or size changed by more
  //! than this since the last recorded one, metres (so that the running average of a static
  //! object does not write one every frame).
  double box_step_m = 0.05;
};

class History {
 public:
  //! Change points of `after` against `before` (nullptr: created; `after` nullptr: removed, with
  //! presence `removed_as`), at (frame, stamp).
  std::vector<HistoryEvent> changes(const ObjectEntry* before, const ObjectEntry* after,
                                    FrameId frame, StampNs stamp,
                                    const std::string& removed_as = "removed") const;
  void add(const HistoryEvent& e);
  const std::vector<HistoryEvent>& events() const { return events_; }
  void clear();

  //! Segments of one field of one object, oldest first.
  std::vector<HistorySegment> segments(ObjectId id, HistoryField field) const;
  //! The value the field had at `stamp` (nullopt: before its first change point).
  std::optional<std::string> value_at(ObjectId id, HistoryField field, StampNs stamp) const;
  //! The latest segment in which the field had `value` ("when was the fridge last open").
  std::optional<HistorySegment> last_time(ObjectId id, HistoryField field,
                                          const std::string& value) const;

  HistoryConfig config;

 private:
  std::vector<HistoryEvent> events_;
  //! (object, field) -> indices into events_, in order
  std::map<std::pair<ObjectId, HistoryField>, std::vector<std::size_t>> by_key_;
  //! The last recorded box of each object, parsed once (compared with every update's box).
  std::map<ObjectId, Aabb> last_box_;
  const HistoryEvent* last(ObjectId id, HistoryField field) const;
};

}  // namespace pom
