// list_actions (pom::tools): the action buffer as an agent reads it, from the memory it is given
// or, for a replica that keeps none, from the store's actions table.

#include <gtest/gtest.h>

#include "pom/memory/object_store.hpp"
#include "pom/memory/state_rules.hpp"
#include "pom/tools/toolbox.hpp"
#include "temp_dir.hpp"

namespace pom {
namespace {

using nlohmann::json;

// A mug on a counter and a fridge; the mug is picked at 12.40 s (frame 186), the fridge opened
// at 20 s (frame 300), both decided by the rules.
struct Kitchen {
  test::TempDir dir{"action_tools"};
  std::string db = (dir.path / "memory.db").string();
  Memory memory;
  Kitchen() {
    ObjectStore store(db);
    auto apply = [&](const MemoryUpdate& u) {
      const PreparedUpdate p = memory.prepare(u);
      store.commit(p);
      memory.commit(p);
    };
    MemoryUpdate u;
    u.update_id = "reid/0/0";
    for (auto [ph, cat] : {std::pair<ObjectId, const char*>{-1, "counter"},
                           {-2, "fridge"},
                           {-3, "mug"},
                           {-4, "mug"}}) {
      MemoryOp op;
      op.kind = OpKind::kCreate;
      op.object_id = ph;
      op.entry.category = cat;
      op.entry.box = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.1, 0.1, 0.1)};
      op.entry.last_seen_frame = ph == -4 ? 100 : 1;  // mug 3 was seen last
      u.ops.push_back(op);
    }
    apply(u);
    for (auto [frame, stamp, text] :
         {std::tuple<FrameId, StampNs, const char*>{186, 12'400'000'000, "#C C picks the mug"},
          {300, 20'000'000'000, "#C C opens the fridge"}}) {
      Narration n = parse_narration(text);
      n.frame = frame;
      n.stamp = stamp;
      apply(state_update_from_narration(n, memory));
    }
  }
};

tools::ToolResult call(const tools::ToolSources& src, const json& args) {
  const tools::Toolbox box(tools::ToolboxConfig{}, nullptr, nullptr);
  return box.call("list_actions", args, src);
}

TEST(ListActions, ListsTheBufferWithATextLinePerAction) {
  Kitchen k;
  tools::ToolSources src;
  src.objects = &k.memory;
  const tools::ToolResult all = call(src, json::object());
  EXPECT_EQ(all.text,
            "At 12.40 s (frame 186): pick -> mug 3 in hand (rules)\n"
            "At 20.00 s (frame 300): open -> fridge 1 open (rules)");
  ASSERT_EQ(all.result["actions"].size(), 2u);
  const json& a = all.result["actions"][0];
  EXPECT_EQ(a["frame_id"], 186);
  EXPECT_DOUBLE_EQ(a["stamp_s"].get<double>(), 12.4);
  EXPECT_EQ(a["verb"], "pick");
  EXPECT_EQ(a["state"], "in hand");
  EXPECT_EQ(a["object_ids"], json::array({3}));
  EXPECT_EQ(a["narration"], "#C C picks the mug");
  EXPECT_EQ(a["decided_by"], "rules");
  EXPECT_EQ(a["success"], "unchecked");
  EXPECT_EQ(all.result["source"], "memory");

  EXPECT_EQ(call(src, {{"object_id", 1}}).result["actions"].size(), 1u);
  EXPECT_EQ(call(src, {{"object_id", 2}}).text, "No action recorded.");
  EXPECT_EQ(call(src, {{"since_s", 15.0}}).result["actions"][0]["verb"], "open");
  const tools::ToolResult last = call(src, {{"limit", 1}});
  EXPECT_EQ(last.result["total"], 2);
  EXPECT_EQ(last.result["actions"][0]["verb"], "open");  // the newest
  EXPECT_THROW(call(src, {{"limit", 0}}), tools::ToolError);
  EXPECT_THROW(call(src, {{"object_id", "mug"}}), tools::ToolError);
}

TEST(ListActions, AReplicaWithoutTheBufferReadsTheStore) {
  Kitchen k;
  Memory replica;
  for (const auto& [id, e] : k.memory.entries()) replica.replicate(e, k.memory.version());
  StoreReader reader(k.db);
  tools::ToolSources src;
  src.objects = &replica;
  src.store = &reader;
  const tools::ToolResult r = call(src, json::object());
  EXPECT_EQ(r.result["source"], "store");
  EXPECT_EQ(r.result["actions"].size(), 2u);
  EXPECT_EQ(r.text.substr(0, r.text.find('\n')),
            "At 12.40 s (frame 186): pick -> mug 3 in hand (rules)");
}

}  // namespace
}  // namespace pom
