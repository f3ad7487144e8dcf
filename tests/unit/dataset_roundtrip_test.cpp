// The demo scene written as a dataset folder reads back as the same frames.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "demo_scene.hpp"
#include "pom/io/dataset.hpp"
#include "pom/io/dataset_writer.hpp"
#include "temp_dir.hpp"

namespace pom {
namespace {

TEST(DatasetRoundTrip, WrittenSceneReadsBackFrameForFrame) {
  const auto seq = test::make_demo_sequence(160, 120, 20);
  const test::TempDir tmp("roundtrip");
  const std::string dir = tmp / "dataset";
  write_dataset(dir, seq.intrinsics, seq.frames);
  const Dataset ds = Dataset::open(dir);
  EXPECT_EQ(ds.layout(), "pom");
  ASSERT_EQ(ds.size(), seq.frames.size());
  EXPECT_NEAR(ds.intrinsics().fx, seq.intrinsics.fx, 1e-9);
  EXPECT_EQ(ds.intrinsics().width, 160);
  for (std::size_t i = 0; i < ds.size(); ++i) {
    const FrameInput a = ds.load(i);
    const FrameInput& b = seq.frames[i];
    EXPECT_EQ(a.frame_id, b.frame_id);
    EXPECT_EQ(a.stamp, b.stamp);
    EXPECT_LT((a.pose.t - b.pose.t).norm(), 1e-9);
    EXPECT_LT((a.pose.R - b.pose.R).norm(), 1e-9);
    double max_err = 0;
    cv::Mat diff;
    cv::absdiff(a.depth, b.depth, diff);
    cv::minMaxLoc(diff, nullptr, &max_err);
    EXPECT_LE(max_err, 0.0006);  // millimetre quantisation
    EXPECT_EQ(cv::norm(a.rgb, b.rgb, cv::NORM_INF), 0.0);
    ASSERT_EQ(a.detections.size(), b.detections.size());
    for (std::size_t k = 0; k < a.detections.size(); ++k) {
      EXPECT_EQ(a.detections[k].category, b.detections[k].category);
      EXPECT_EQ(a.detections[k].box, b.detections[k].box);
      // Read back box-sized (Detection::mask): the written mask's box.
      const cv::Mat written = b.detections[k].mask(b.detections[k].box);
      ASSERT_EQ(a.detections[k].mask.size(), written.size());
      EXPECT_EQ(cv::norm(a.detections[k].mask, written, cv::NORM_INF), 0.0);
    }
  }
}

}  // namespace
}  // namespace pom
