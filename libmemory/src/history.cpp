#include "pom/memory/history.hpp"

#include <cstdio>
#include <sstream>

#include "pom/memory/errors.hpp"

namespace pom {

std::string_view to_string(HistoryField f) {
  switch (f) {
    case HistoryField::kBox:
      return "box";
    case HistoryField::kState:
      return "state";
    case HistoryField::kRelations:
      return "relations";
    case HistoryField::kPresence:
      return "presence";
    case HistoryField::kDynamic:
      return "dynamic";
  }
  return "box";
}

HistoryField history_field_from_string(std::string_view s) {
  if (s == "box") return HistoryField::kBox;
  if (s == "state") return HistoryField::kState;
  if (s == "relations") return HistoryField::kRelations;
  if (s == "presence") return HistoryField::kPresence;
  if (s == "dynamic") return HistoryField::kDynamic;
  throw InputError("unknown history field '" + std::string(s) +
                   "' (expected box, state, relations, presence or dynamic)");
}

std::string history_value(const ObjectEntry& e, HistoryField field) {
  switch (field) {
    case HistoryField::kBox: {
      char buf[160];
      std::snprintf(buf, sizeof buf, "%.4f %.4f %.4f %.4f %.4f %.4f", e.box.min.x(), e.box.min.y(),
                    e.box.min.z(), e.box.max.x(), e.box.max.y(), e.box.max.z());
      return buf;
    }
    case HistoryField::kState:
      return std::string(to_string(e.state));
    case HistoryField::kRelations: {
      std::string out;
      for (const RelatedObject& r : e.related) {
        if (!out.empty()) out += ", ";
        out += std::string(to_string(r.relation)) + " " + std::to_string(r.other_id);
      }
      return out;
    }
    case HistoryField::kPresence:
      return std::string(to_string(e.status));
    case HistoryField::kDynamic:
      return e.dynamic ? "true" : "false";
  }
  return {};
}

Aabb box_from_history_value(const std::string& value) {
  std::istringstream in(value);
  Aabb b;
  in >> b.min.x() >> b.min.y() >> b.min.z() >> b.max.x() >> b.max.y() >> b.max.z();
  if (!in || !b.valid()) throw InputError("history: not a box value '" + value + "'");
  return b;
}

const HistoryEvent* History::last(ObjectId id, HistoryField field) const {
  const auto it = by_key_.find({id, field});
  return it == by_key_.end() ? nullptr : &events_[it->second.back()];
}

std::vector<HistoryEvent> History::changes(const ObjectEntry* before, const ObjectEntry* after,
                                           FrameId frame, StampNs stamp,
                                           const std::string& removed_as) const {
  std::vector<HistoryEvent> out;
  if (!after) {
    if (before) out.push_back({before->id, HistoryField::kPresence, frame, stamp, removed_as});
    return out;
  }
  for (HistoryField f : {HistoryField::kBox, HistoryField::kState, HistoryField::kRelations,
                         HistoryField::kPresence, HistoryField::kDynamic}) {
    const HistoryEvent* prev = last(after->id, f);
    if (prev && f == HistoryField::kBox) {
      // Within the step of the last recorded box: nothing to format or record.
      const Aabb& was = last_box_.at(after->id);
      if ((was.center() - after->box.center()).norm() <= config.box_step_m &&
          (was.extent() - after->box.extent()).norm() <= config.box_step_m) {
        continue;
      }
    }
    std::string v = history_value(*after, f);
    if (prev && prev->value == v) continue;
    out.push_back({after->id, f, frame, stamp, std::move(v)});
  }
  return out;
}

void History::add(const HistoryEvent& e) {
  if (e.field == HistoryField::kBox) last_box_[e.object_id] = box_from_history_value(e.value);
  by_key_[{e.object_id, e.field}].push_back(events_.size());
  events_.push_back(e);
}

void History::clear() {
  events_.clear();
  by_key_.clear();
  last_box_.clear();
}

std::vector<HistorySegment> History::segments(ObjectId id, HistoryField field) const {
  std::vector<HistorySegment> out;
  const auto it = by_key_.find({id, field});
  if (it == by_key_.end()) return out;
  for (std::size_t k : it->second) {
    const HistoryEvent& e = events_[k];
    if (!out.empty()) {
      out.back().to_frame = e.frame;
      out.back().to_stamp = e.stamp;
    }
    out.push_back({e.frame, -1, e.stamp, 0, e.value});
  }
  // A removal ends every field.
  const HistoryEvent* gone = last(id, HistoryField::kPresence);
  if (field != HistoryField::kPresence && gone &&
      (gone->value == "removed" || gone->value.rfind("merged into", 0) == 0) && !out.empty()) {
    out.back().to_frame = gone->frame;
    out.back().to_stamp = gone->stamp;
  }
  return out;
}

std::optional<std::string> History::value_at(ObjectId id, HistoryField field, StampNs stamp) const {
  std::optional<std::string> v;
  for (const HistorySegment& s : segments(id, field)) {
    if (s.from_stamp > stamp) break;
    v = s.value;
  }
  return v;
}

std::optional<HistorySegment> History::last_time(ObjectId id, HistoryField field,
                                                 const std::string& value) const {
  std::optional<HistorySegment> out;
  for (const HistorySegment& s : segments(id, field)) {
    if (s.value == value) out = s;
  }
  return out;
}

}  // namespace pom
