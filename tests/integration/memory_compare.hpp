#pragma once
// Comparing two memories object for object, field for field, frame records included (the
// equivalence and restart tests).

#include <gtest/gtest.h>

#include <string>

#include "pom/memory/memory.hpp"

namespace pom::test {

//! Object for object, field for field; frame records too.
inline void expect_same_memory(const MemorySnapshot& a, const MemorySnapshot& b) {
  EXPECT_EQ(a.version, b.version);
  EXPECT_EQ(a.next_id, b.next_id);
  ASSERT_EQ(a.entries.size(), b.entries.size());
  for (std::size_t i = 0; i < a.entries.size(); ++i) {
    const ObjectEntry& x = a.entries[i];
    const ObjectEntry& y = b.entries[i];
    SCOPED_TRACE("object " + std::to_string(x.id) + " (" + x.category + ")");
    EXPECT_EQ(x.id, y.id);
    EXPECT_EQ(x.category, y.category);
    EXPECT_EQ(x.category_votes, y.category_votes);
    EXPECT_EQ(x.state, y.state);
    EXPECT_EQ(x.related, y.related);
    EXPECT_EQ(x.box, y.box);
    EXPECT_EQ(x.obj_feat, y.obj_feat);
    EXPECT_EQ(x.dino_feat, y.dino_feat);
    EXPECT_EQ(x.ctx_feat, y.ctx_feat);
    EXPECT_EQ(x.dynamic, y.dynamic);
    EXPECT_EQ(x.observation_count, y.observation_count);
    EXPECT_EQ(x.box_observation_count, y.box_observation_count);
    EXPECT_EQ(x.first_seen_frame, y.first_seen_frame);
    EXPECT_EQ(x.last_seen_frame, y.last_seen_frame);
    EXPECT_EQ(x.first_seen_stamp, y.first_seen_stamp);
    EXPECT_EQ(x.last_seen_stamp, y.last_seen_stamp);
    EXPECT_EQ(x.revision, y.revision);
    EXPECT_EQ(x.reid_revision, y.reid_revision);
  }
  ASSERT_EQ(a.frames.size(), b.frames.size());
  for (std::size_t i = 0; i < a.frames.size(); ++i) {
    SCOPED_TRACE("frame record " + std::to_string(a.frames[i].frame_id));
    EXPECT_EQ(a.frames[i].frame_id, b.frames[i].frame_id);
    EXPECT_EQ(a.frames[i].stamp, b.frames[i].stamp);
    EXPECT_TRUE(a.frames[i].pose.R == b.frames[i].pose.R &&
                a.frames[i].pose.t == b.frames[i].pose.t);
    EXPECT_EQ(a.frames[i].ctx_feat, b.frames[i].ctx_feat);
    EXPECT_EQ(a.frames[i].visible_ids, b.frames[i].visible_ids);
    EXPECT_EQ(a.frames[i].observations, b.frames[i].observations);
  }
}

}  // namespace pom::test
