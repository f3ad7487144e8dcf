// The whole pipeline on real data: 58 TUM fr3 keyframes circling one cabinet, with a YOLOv2
// box per frame and no masks (the box is segmented from depth). One object must come out, and
// its box is compared with the ground-truth cuboid.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "pom/io/dataset.hpp"
#include "pom/memory/memory_updater.hpp"
#include "pom/memory/spatial.hpp"

namespace pom {
namespace {

const std::string kDir = std::string(POM_SHARED_DATA_DIR) + "/tum_fr3_cabinet_kf58_bbox";

// The world AABB of the ground-truth cuboid `x y z yaw hx hy hz` (half extents, yaw about z).
Aabb truth_box() {
  std::ifstream in(kDir + "/truth_objects.txt");
  double x, y, z, yaw, hx, hy, hz;
  in >> x >> y >> z >> yaw >> hx >> hy >> hz;
  const Eigen::Matrix3d R = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  Aabb b{Eigen::Vector3d::Constant(1e9), Eigen::Vector3d::Constant(-1e9)};
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d c =
        R * Eigen::Vector3d((i & 1) ? hx : -hx, (i & 2) ? hy : -hy, (i & 4) ? hz : -hz) +
        Eigen::Vector3d(x, y, z);
    b.min = b.min.cwiseMin(c);
    b.max = b.max.cwiseMax(c);
  }
  return b;
}

TEST(Cabinet, FiftyEightKeyframesGiveOneCabinetOnItsGroundTruth) {
  if (!std::filesystem::exists(kDir + "/truth_objects.txt")) {
    GTEST_SKIP() << "real data not found at " << kDir << " (set POM_SHARED_DATA_DIR)";
  }
  const Dataset ds = Dataset::open(kDir);
  ASSERT_EQ(ds.size(), 58u);
  Memory memory;
  MemoryUpdater updater({});  // the paper's values
  int lifted = 0;
  for (std::size_t i = 0; i < ds.size(); ++i) lifted += updater.process(ds.load(i), memory).lifted;
  ASSERT_EQ(memory.size(), 1u) << "the static cabinet was split into several objects";
  const ObjectEntry& cabinet = memory.entries().begin()->second;
  EXPECT_EQ(cabinet.category, "cabinet");
  EXPECT_FALSE(cabinet.dynamic);
  const Aabb gt = truth_box();
  const double box_iou = iou(cabinet.box, gt);
  const double centre_error = (cabinet.box.center() - gt.center()).norm();
  std::printf("cabinet: %d/58 keyframes lifted, 3D IoU %.3f, centre error %.3f m\n", lifted,
              box_iou, centre_error);
  RecordProperty("iou", std::to_string(box_iou));
  RecordProperty("centre_error_m", std::to_string(centre_error));
  EXPECT_GE(box_iou, 0.6);
  EXPECT_LE(centre_error, 0.10);
  EXPECT_EQ(cabinet.observation_count, std::uint32_t(lifted));
  // The paper's border rule for comparison: the keyframes whose box reaches the border dropped.
  UpdaterConfig paper;
  paper.lifting.border_policy = "drop";
  Memory paper_memory;
  MemoryUpdater paper_updater(paper);
  int paper_lifted = 0;
  for (std::size_t i = 0; i < ds.size(); ++i) {
    paper_lifted += paper_updater.process(ds.load(i), paper_memory).lifted;
  }
  ASSERT_EQ(paper_memory.size(), 1u);
  const Aabb& pb = paper_memory.entries().begin()->second.box;
  std::printf(
      "cabinet, border_policy drop: %d/58 keyframes lifted, 3D IoU %.3f, centre error %.3f m\n",
      paper_lifted, iou(pb, gt), (pb.center() - gt.center()).norm());
}

}  // namespace
}  // namespace pom
