// Track life (tentative -> confirmed -> dropped), carried objects, absence: docs/algorithms.md,
// Tracks.
#include "pom/memory/tracks.hpp"

#include <gtest/gtest.h>

#include <map>

#include "demo_scene.hpp"
#include "pom/memory/memory_updater.hpp"

namespace pom {
namespace {

constexpr StampNs kFrameNs = 66'666'667;  // 15 Hz

// A room with a table and a red mug on it, seen by a 320x240 camera.
struct Room {
  Intrinsics K = Intrinsics::from_hfov(320, 240, 70.0 * M_PI / 180.0);
  std::vector<test::SceneBox> shell = test::room(0, 0, 6, 5);
  test::SceneBox table{1, "table", {{2.0, 1.5, 0.0}, {3.2, 2.5, 0.75}}, {60, 90, 140}};
  test::SceneBox mug{2, "mug", {{2.5, 1.9, 0.75}, {2.6, 2.0, 0.87}}, {30, 30, 200}};
  std::map<int, std::string> categories{{1, "table"}, {2, "mug"}};

  FrameInput frame(FrameId id, const Pose& pose, bool with_mug = true,
                   const std::optional<Aabb>& mug_box = std::nullopt) const {
    std::vector<test::SceneBox> scene = shell;
    scene.push_back(table);
    if (with_mug) {
      test::SceneBox m = mug;
      if (mug_box) m.box = *mug_box;
      scene.push_back(m);
    }
    const test::Render r = test::render(scene, K, pose);
    FrameInput f;
    f.frame_id = id;
    f.stamp = 1'000'000'000 + id * kFrameNs;
    f.intrinsics = K;
    f.pose = pose;
    f.rgb = r.rgb;
    f.depth = r.depth;
    f.detections = test::oracle_detections(r, categories, 30);
    return f;
  }
};

Pose view_of_table(double x_offset = 0.0) {
  return look_at({2.6 + x_offset, 0.2, 1.6}, {2.6, 2.0, 0.6});
}

std::vector<const ObjectEntry*> of_category(const Memory& m, const std::string& c) {
  std::vector<const ObjectEntry*> out;
  for (const auto& [id, e] : m.entries()) {
    if (e.category == c) out.push_back(&e);
  }
  return out;
}

TEST(Tracks, NoteObservationConfirmsAfterKObservations) {
  TrackConfig config;  // k = 3
  ObjectEntry e;
  e.status = TrackStatus::kTentative;
  Observation o;
  o.box = {{1, 1, 1}, {1.2, 1.2, 1.2}};
  const Pose pose = look_at({0, 0, 1}, {1, 1, 1});
  for (std::uint32_t n = 1; n <= 3; ++n) {
    e.observation_count = n;
    note_observation(e, o, pose, n * kFrameNs, (n - 1) * kFrameNs, config);
    EXPECT_EQ(e.status, n < 3 ? TrackStatus::kTentative : TrackStatus::kConfirmed) << n;
  }
  // Where it is in the camera, and it does not move there.
  EXPECT_NEAR((pose.to_world(e.seen_from_camera) - o.box.center()).norm(), 0.0, 1e-12);
  EXPECT_NEAR(e.camera_velocity.norm(), 0.0, 1e-9);
}

TEST(Tracks, TentativeExpiresAfterItsWindowOnly) {
  TrackConfig config;
  config.confirm_window_s = 2.0;
  ObjectEntry e;
  e.status = TrackStatus::kTentative;
  e.first_seen_stamp = 1'000'000'000;
  EXPECT_FALSE(tentative_expired(e, 2'900'000'000, config));
  EXPECT_TRUE(tentative_expired(e, 3'100'000'000, config));
  e.status = TrackStatus::kConfirmed;
  EXPECT_FALSE(tentative_expired(e, 9'000'000'000, config));
}

TEST(Tracks, CarryGateFollowsTheCameraAndTheVelocity) {
  TrackConfig config;
  ObjectEntry e;
  e.category_votes = {{"mug", 3}};
  e.box = {{0.9, -0.05, -0.05}, {1.0, 0.05, 0.07}};
  e.seen_from_camera = {0.1, 0.1, 0.5};
  e.last_seen_stamp = 0;
  const Pose moved = look_at({3, 3, 1.5}, {4, 3, 1.5});
  Observation o;
  o.category = "mug";
  const Eigen::Vector3d where = moved.to_world(e.seen_from_camera);
  const Eigen::Vector3d half = e.box.extent() / 2;
  o.box = {where - half, where + half};
  // 3 m away in the world, at the same place in the camera: followed.
  ASSERT_TRUE(carry_edge_weight(o, e, moved, kFrameNs, config, {}).has_value());
  // 30 cm off in the camera: not followed...
  const Eigen::Vector3d off = moved.R * Eigen::Vector3d(0.3, 0, 0);
  Observation far = o;
  far.box = {o.box.min + off, o.box.max + off};
  EXPECT_FALSE(carry_edge_weight(far, e, moved, kFrameNs, config, {}).has_value());
  // ... unless the object was moving that way (a pick: it travels to the hand).
  e.camera_velocity = Eigen::Vector3d(0.3, 0, 0) * 15.0;
  EXPECT_TRUE(carry_edge_weight(far, e, moved, kFrameNs, config, {}).has_value());
  // A book is not a mug.
  far.category = "book";
  EXPECT_FALSE(carry_edge_weight(far, e, moved, kFrameNs, config, {}).has_value());
}

TEST(Tracks, NewObjectsAreTentativeUntilSeenThreeTimes) {
  const Room room;
  Memory memory;
  MemoryUpdater updater({});
  for (FrameId f = 0; f < 3; ++f) {
    const FrameReport r = updater.process(room.frame(f, view_of_table(0.02 * f)), memory);
    const auto mugs = of_category(memory, "mug");
    ASSERT_EQ(mugs.size(), 1u) << "frame " << f;
    EXPECT_EQ(mugs[0]->status, f < 2 ? TrackStatus::kTentative : TrackStatus::kConfirmed) << f;
    EXPECT_EQ(r.confirmed, f == 2 ? 2 : 0) << "table and mug are confirmed at frame 2";
  }
  EXPECT_TRUE(memory.tentative_ids().empty());
}

TEST(Tracks, WithKOneEveryNewObjectIsConfirmedAtOnce) {
  const Room room;
  Memory memory;
  UpdaterConfig config;
  config.tracks.confirm_observations = 1;  // the paper
  MemoryUpdater updater(config);
  updater.process(room.frame(0, view_of_table()), memory);
  ASSERT_EQ(memory.size(), 2u);
  for (const auto& [id, e] : memory.entries()) {
    EXPECT_EQ(e.status, TrackStatus::kConfirmed);
  }
}

TEST(Tracks, ASpuriousDetectionIsDroppedUnconfirmed) {
  const Room room;
  Memory memory;
  MemoryUpdater updater({});
  int dropped = 0;
  for (FrameId f = 0; f < 40; ++f) {
    FrameInput frame = room.frame(f, view_of_table());
    if (f == 5) {
      // A "vase" on the wall behind the table, in this frame only.
      Detection d;
      d.category = "vase";
      d.box = cv::Rect(40, 20, 24, 30);
      d.mask = cv::Mat::zeros(frame.depth.size(), CV_8UC1);
      d.mask(d.box).setTo(255);
      frame.detections.push_back(d);
    }
    dropped += updater.process(frame, memory).dropped_tentative;
    if (f == 5) {
      EXPECT_EQ(of_category(memory, "vase").size(), 1u);
    }
  }
  EXPECT_EQ(dropped, 1);
  EXPECT_TRUE(of_category(memory, "vase").empty());
  EXPECT_EQ(memory.size(), 2u);
}

TEST(Tracks, ACarriedMugKeepsOneIdWhileTheCameraWalks) {
  const Room room;
  Memory memory;
  MemoryUpdater updater({});
  FrameId f = 0;
  for (; f < 6; ++f) updater.process(room.frame(f, view_of_table()), memory);
  ASSERT_EQ(of_category(memory, "mug").size(), 1u);
  const ObjectId mug = of_category(memory, "mug")[0]->id;
  // Picked up: it travels 1.5 m to the hand over 8 frames (accelerating, then slowing down)
  // while the camera holds still...
  const Pose hold = view_of_table();
  const Eigen::Vector3d hand_in_camera(0.12, 0.13, 0.55);
  const Eigen::Vector3d rest = room.mug.box.center(), half = room.mug.box.extent() / 2;
  for (int k = 1; k <= 8; ++k, ++f) {
    const double x = k / 8.0, s = x * x * (3 - 2 * x);
    const Eigen::Vector3d c = rest + (hold.to_world(hand_in_camera) - rest) * s;
    updater.process(room.frame(f, hold, true, Aabb{c - half, c + half}), memory);
    ASSERT_EQ(of_category(memory, "mug").size(), 1u) << "frame " << f;
  }
  // ... then the wearer turns and walks away with it in hand.
  for (int k = 1; k <= 20; ++k, ++f) {
    const Pose p =
        look_at({2.6 - 0.08 * k, 0.2 + 0.05 * k, 1.6}, {2.6 - 0.25 * k, 2.0 - 0.02 * k, 0.6});
    const Eigen::Vector3d c = p.to_world(hand_in_camera);
    const FrameReport r = updater.process(room.frame(f, p, true, Aabb{c - half, c + half}), memory);
    const auto mugs = of_category(memory, "mug");
    ASSERT_EQ(mugs.size(), 1u) << "frame " << f << ": the carried mug was duplicated";
    EXPECT_EQ(mugs[0]->id, mug) << "frame " << f;
    EXPECT_EQ(r.created, 0) << "frame " << f;
    EXPECT_TRUE(mugs[0]->carried) << "frame " << f;
    EXPECT_LT((mugs[0]->box.center() - c).norm(), 0.03) << "frame " << f;
  }
  // A carried object rests on nothing.
  EXPECT_TRUE(memory.find(mug)->related.empty());
}

TEST(Tracks, AnObjectTakenAwayBecomesAbsentAndNeverWhileInView) {
  const Room room;
  Memory memory;
  MemoryUpdater updater({});
  FrameId f = 0;
  for (; f < 10; ++f) {
    updater.process(room.frame(f, view_of_table(0.01 * (f % 3))), memory);
    for (const auto& [id, e] : memory.entries()) {
      EXPECT_NE(e.status, TrackStatus::kAbsent) << "frame " << f << ": " << e.category;
    }
  }
  const ObjectId mug = of_category(memory, "mug")[0]->id;
  int absent_at = -1;
  for (int k = 0; k < 10; ++k, ++f) {
    updater.process(room.frame(f, view_of_table(0.01 * (f % 3)), false), memory);
    if (absent_at < 0 && memory.find(mug)->status == TrackStatus::kAbsent) absent_at = k;
  }
  // Seen empty in 3 frames (0.2 s at 15 Hz): absent, kept with its history.
  EXPECT_EQ(absent_at, 2);
  ASSERT_NE(memory.find(mug), nullptr);
  EXPECT_GE(memory.find(mug)->observation_count, 10u);
  // It rests on nothing any more, and the table holds nothing.
  EXPECT_TRUE(memory.find(mug)->related.empty());
  EXPECT_TRUE(of_category(memory, "table")[0]->related.empty());
  // Put back: seen again, confirmed again under its old id.
  for (int k = 0; k < 3; ++k, ++f) updater.process(room.frame(f, view_of_table()), memory);
  EXPECT_EQ(memory.find(mug)->status, TrackStatus::kConfirmed);
  EXPECT_EQ(of_category(memory, "mug").size(), 1u);
}

}  // namespace
}  // namespace pom
