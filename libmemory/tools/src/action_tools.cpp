#include "action_tools.hpp"

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "pom/memory/errors.hpp"

namespace pom::tools {

using nlohmann::json;

namespace {

constexpr std::size_t kMaxStoreActions = 100000;  // read from the store at most
constexpr double kStoreQuerySeconds = 2.0;

// The action buffer as the store has it (what a replica of the memory does not hold).
std::vector<ActionRecord> store_actions(const StoreReader& store) {
  const auto rows = store.query(
      "SELECT stamp_ns, frame_id, verb, state, object_ids, narration, decided_by, state_by, "
      "success FROM actions ORDER BY rowid",
      kMaxStoreActions, kStoreQuerySeconds);
  std::vector<ActionRecord> out;
  for (std::size_t i = 1; i < rows.size(); ++i) {  // row 0: the column names
    const std::vector<std::string>& r = rows[i];
    if (r.size() != 9) continue;  // the note of a cut
    ActionRecord a;
    try {
      a.stamp = std::stoll(r[0]);
      a.frame = std::stoll(r[1]);
      a.verb = r[2];
      a.state = object_state_from_string(r[3]);
      for (const json& id : json::parse(r[4])) a.object_ids.push_back(id.get<ObjectId>());
      a.narration = r[5];
      a.decided_by = action_source_from_string(r[6]);
      a.state_by = action_source_from_string(r[7]);
      a.success = action_success_from_string(r[8]);
    } catch (const std::exception& e) {
      throw StoreError("list_actions: row " + std::to_string(i) +
                       " of the actions table: " + e.what());
    }
    out.push_back(std::move(a));
  }
  return out;
}

std::string seconds_text(StampNs stamp) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", double(stamp) * 1e-9);
  return buf;
}

// "mug 3" when the memory knows the object, else "object 3".
std::string object_name(ObjectId id, const Memory* memory) {
  const ObjectEntry* e = memory ? memory->find(id) : nullptr;
  return (e ? e->category : std::string("object")) + " " + std::to_string(id);
}

// "At 12.40 s (frame 186): pick -> mug 3 in hand (rules)".
std::string action_line(const ActionRecord& a, const Memory* memory) {
  std::string line = "At " + seconds_text(a.stamp) + " s (frame " + std::to_string(a.frame) +
                     "): " + a.verb + " -> " + object_name(a.object_ids.front(), memory) + " " +
                     std::string(to_string(a.state));
  std::string by = std::string(to_string(a.decided_by));
  if (a.state_by != a.decided_by) by += ", state by " + std::string(to_string(a.state_by));
  if (a.success == ActionSuccess::kYes) by += ", succeeded";
  if (a.success == ActionSuccess::kNo) by += ", failed";
  if (a.success == ActionSuccess::kAssumed) by += ", assumed successful";
  line += " (" + by + ")";
  if (a.object_ids.size() > 1) {
    line += ", with";
    for (std::size_t i = 1; i < a.object_ids.size(); ++i) {
      line += (i > 1 ? ", " : " ") + object_name(a.object_ids[i], memory);
    }
  }
  return line;
}

}  // namespace

ToolResult list_actions(const json& args, const ToolSources& sources) {
  const std::int64_t object_id = args.at("object_id").get<std::int64_t>();
  const double since_s = args.at("since_s").get<double>();
  const std::int64_t limit = args.at("limit").get<std::int64_t>();
  if (limit < 1 || limit > 10000) {
    throw ToolError(400, "list_actions: argument 'limit' must be 1..10000");
  }
  if (!sources.objects && !sources.store) {
    throw ToolError(503, "the memory is not available yet");
  }
  const Memory* memory = sources.objects;
  std::vector<ActionRecord> from_store;
  const std::vector<ActionRecord>* all = memory ? &memory->actions() : nullptr;
  std::string source = "memory";
  if ((!all || all->empty()) && sources.store) {
    from_store = store_actions(*sources.store);
    all = &from_store;
    source = "store";
  }
  std::vector<const ActionRecord*> hits;
  for (const ActionRecord& a : *all) {
    if (object_id >= 0 &&
        std::find(a.object_ids.begin(), a.object_ids.end(), object_id) == a.object_ids.end()) {
      continue;
    }
    if (since_s >= 0 && double(a.stamp) * 1e-9 < since_s) continue;
    hits.push_back(&a);
  }
  const std::size_t total = hits.size();
  // The newest `limit`, still oldest first: what happened last matters most to an agent.
  if (hits.size() > std::size_t(limit)) hits.erase(hits.begin(), hits.end() - limit);
  json out = json::array();
  std::string text;
  for (const ActionRecord* a : hits) {
    out.push_back({{"stamp_s", double(a->stamp) * 1e-9},
                   {"frame_id", a->frame},
                   {"verb", a->verb},
                   {"state", to_string(a->state)},
                   {"object_ids", a->object_ids},
                   {"narration", a->narration},
                   {"decided_by", to_string(a->decided_by)},
                   {"state_by", to_string(a->state_by)},
                   {"success", to_string(a->success)}});
    text += (text.empty() ? "" : "\n") + action_line(*a, memory);
  }
  if (text.empty()) text = "No action recorded.";
  return {{{"actions", out}, {"total", total}, {"source", source}}, text};
}

}  // namespace pom::tools
