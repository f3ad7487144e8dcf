// The IDL conversions of the node graph (nodes/common/convert.cpp) hold messages to the bounds
// of pom/memory/limits.hpp, with the dataset reader's words: detections per frame, category
// bytes, image size, pose. Masks travel and stay box-sized. No DDS domain is joined.
#include "convert.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "pom/memory/errors.hpp"

namespace pom::node {
namespace {

constexpr int kW = 64, kH = 48;

FrameInput small_frame() {
  FrameInput f;
  f.frame_id = 7;
  f.stamp = 1000;
  f.intrinsics = Intrinsics::from_hfov(kW, kH, M_PI / 2);
  f.depth = cv::Mat(kH, kW, CV_32FC1, cv::Scalar(1.5f));
  f.rgb = cv::Mat(kH, kW, CV_8UC3, cv::Scalar(10, 20, 30));
  Detection d;
  d.category = "mug";
  d.box = cv::Rect(10, 5, 8, 4);
  d.mask = cv::Mat::zeros(kH, kW, CV_8UC1);  // image-sized, as the simulator makes them
  d.mask(cv::Rect(12, 6, 3, 2)).setTo(1);
  f.detections.push_back(d);
  return f;
}

template <class Fn>
std::string error_of(Fn fn) {
  try {
    fn();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Convert, MasksTravelAndStayBoxSized) {
  const FrameInput f = small_frame();
  Msg<pom_msgs_Frame> m(&pom_msgs_Frame_desc);
  to_msg(f, *m);
  ASSERT_EQ(m->detections._length, 1u);
  EXPECT_EQ(m->detections._buffer[0].mask.width, 8u);
  EXPECT_EQ(m->detections._buffer[0].mask.height, 4u);
  const FrameInput back = from_msg(*m);
  ASSERT_EQ(back.detections.size(), 1u);
  const Detection& d = back.detections[0];
  EXPECT_EQ(d.box, cv::Rect(10, 5, 8, 4));
  ASSERT_EQ(d.mask.size(), cv::Size(8, 4));  // not 64x48
  EXPECT_EQ(cv::countNonZero(d.mask), 6);
  EXPECT_EQ(d.mask.at<std::uint8_t>(6 - 5, 12 - 10), 255);
  // A box-sized mask goes out as the same message as the image-sized one.
  Msg<pom_msgs_Frame> again(&pom_msgs_Frame_desc);
  to_msg(back, *again);
  const pom_msgs_Mask& a = m->detections._buffer[0].mask;
  const pom_msgs_Mask& b = again->detections._buffer[0].mask;
  ASSERT_EQ(a.data._length, b.data._length);
  EXPECT_EQ(std::string(a.data._buffer, a.data._buffer + a.data._length),
            std::string(b.data._buffer, b.data._buffer + b.data._length));
}

// A box at the edge of int from the bus is out of the image, not an overflow (found by
// fuzz_idl: x + width wrapped).
TEST(Convert, AMaskBoxAtTheEndOfIntIsOutOfTheImage) {
  Detection d;
  d.category = "mug";
  d.box = cv::Rect(2147483647, 0, 9, 2);
  d.mask = cv::Mat(2, 9, CV_8UC1, cv::Scalar(255));
  EXPECT_THROW(check_mask_boxes({d}, 64, 48), InputError);
  d.box = cv::Rect(0, 2147483646, 9, 2);
  EXPECT_THROW(check_mask_boxes({d}, 64, 48), InputError);
  d.box = cv::Rect(1, 1, 9, 2);
  EXPECT_NO_THROW(check_mask_boxes({d}, 64, 48));
}

TEST(Convert, MoreDetectionsThanTheBoundRefuseTheFrameAsTheDatasetReaderDoes) {
  FrameInput f = small_frame();
  f.detections.assign(5000, Detection{"mug", 1.0, cv::Rect(1, 1, 4, 4), cv::Mat()});
  Msg<pom_msgs_Frame> m(&pom_msgs_Frame_desc);
  to_msg(f, *m);
  EXPECT_EQ(error_of([&] { from_msg(*m); }),
            "frame 7: 5000 detections in one frame (at most 4096)");
  f.detections.resize(kMaxDetectionsPerFrame);
  Msg<pom_msgs_Frame> ok(&pom_msgs_Frame_desc);
  to_msg(f, *ok);
  EXPECT_EQ(from_msg(*ok).detections.size(), kMaxDetectionsPerFrame);
}

TEST(Convert, ACategoryLongerThan128BytesIsRefusedWhereverItComesIn) {
  const std::string huge(10 << 20, 'x');
  FrameInput f = small_frame();
  f.detections[0].category = huge;
  Msg<pom_msgs_Frame> m(&pom_msgs_Frame_desc);
  to_msg(f, *m);
  const std::string e = error_of([&] { from_msg(*m); });
  EXPECT_NE(e.find("frame 7: detection 0: category 'xxxx"), std::string::npos) << e.substr(0, 200);
  EXPECT_NE(e.find("has 10485760 bytes (at most 128)"), std::string::npos);
  EXPECT_LT(e.size(), 200u);
  // An entry of a memory update, and a vote of one.
  ObjectEntry entry;
  entry.category = huge;
  MemoryUpdate u;
  u.update_id = "reid:1";
  MemoryOp op;
  op.kind = OpKind::kCreate;
  op.entry = entry;
  u.ops.push_back(op);
  Msg<pom_msgs_MemoryUpdate> um(&pom_msgs_MemoryUpdate_desc);
  to_msg(u, 1, 1, *um);
  EXPECT_NE(error_of([&] { from_msg(*um); }).find("op 0: entry fields: category 'xxxx"),
            std::string::npos);
  u.ops[0].entry.category = "mug";
  u.ops[0].entry.category_votes = {{"mug", 2}, {huge, 1}};
  Msg<pom_msgs_MemoryUpdate> vm(&pom_msgs_MemoryUpdate_desc);
  to_msg(u, 1, 1, *vm);
  EXPECT_NE(error_of([&] { from_msg(*vm); }).find("entry fields: vote: category"),
            std::string::npos);
  // The owner holds what it applies to the same bound, whoever sent it.
  Memory memory;
  u.ops[0].entry.category = huge;
  u.ops[0].entry.category_votes.clear();
  u.ops[0].object_id = -1;
  u.ops[0].entry.box = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones()};
  EXPECT_NE(error_of([&] { memory.prepare(u); }).find("has 10485760 bytes (at most 128)"),
            std::string::npos);
  u.ops[0].entry.category = std::string(128, 'y');
  EXPECT_NO_THROW(memory.prepare(u));
}

TEST(Convert, AFarOrNonRotationPoseIsRefused) {
  const FrameInput f = small_frame();
  {
    Msg<pom_msgs_Frame> m(&pom_msgs_Frame_desc);
    to_msg(f, *m);
    m->pose.tx = 1e300;
    const std::string e = error_of([&] { from_msg(*m); });
    EXPECT_NE(e.find("frame 7: pose: translation (1e+300, 0, 0) is 1e+300 m from the origin "
                     "(at most 10000 m)"),
              std::string::npos)
        << e;
  }
  {
    Msg<pom_msgs_Frame> m(&pom_msgs_Frame_desc);
    to_msg(f, *m);
    m->pose.tx = 9999;  // inside the bound
    EXPECT_NO_THROW(from_msg(*m));
    for (double& r : m->pose.r) r *= 1.002;  // a scaled rotation: |RᵀR − I| = 4e-3
    EXPECT_NE(error_of([&] { from_msg(*m); }).find("not a proper rotation"), std::string::npos);
  }
}

TEST(Convert, ImagesPastTheSizeBoundAreRefusedBeforeTheyAreRead) {
  Msg<pom_msgs_Frame> m(&pom_msgs_Frame_desc);
  to_msg(small_frame(), *m);
  m->intrinsics.width = m->intrinsics.height = 16000;
  EXPECT_NE(error_of([&] { from_msg(*m); })
                .find("intrinsics: the image is 16000x16000 (at most 8192 per side and 16777216 "
                      "pixels)"),
            std::string::npos);
  Msg<pom_msgs_Frame> d(&pom_msgs_Frame_desc);
  to_msg(small_frame(), *d);
  d->depth.width = 8192;
  d->depth.height = 4096;  // each side is fine, the pixels are not
  EXPECT_NE(error_of([&] { from_msg(*d); }).find("depth image is 8192x4096"), std::string::npos);
}

// Depth travels as the sensor gives it (16UC1 + scale, half the bytes of 32FC1), and a reader
// gets back exactly the metres a 16-bit source decodes to: every raw value, at the two scales
// of the datasets (1000 for the simulator, 5000 for TUM).
TEST(Convert, DepthAs16UC1RoundTripsEveryRawValueExactly) {
  for (const double scale : {1000.0, 5000.0}) {
    cv::Mat raw(256, 256, CV_16UC1);
    for (int i = 0; i < raw.rows * raw.cols; ++i) raw.at<std::uint16_t>(i) = std::uint16_t(i);
    FrameInput f = small_frame();
    f.intrinsics = Intrinsics::from_hfov(256, 256, M_PI / 2);
    f.rgb = cv::Mat(256, 256, CV_8UC3, cv::Scalar(1, 2, 3));
    f.detections.clear();
    f.depth = depth_to_metres(raw, scale);  // what Dataset::load gives
    Msg<pom_msgs_Frame> m(&pom_msgs_Frame_desc);
    to_msg(f, *m, scale);
    EXPECT_STREQ(m->depth.encoding, "16UC1");
    EXPECT_EQ(m->depth.depth_scale, scale);
    EXPECT_EQ(m->depth.data._length, 256u * 256u * 2u);
    const FrameInput back = from_msg(*m);
    ASSERT_EQ(back.depth.type(), CV_32FC1);
    EXPECT_EQ(cv::norm(back.depth, f.depth, cv::NORM_INF), 0.0) << "scale " << scale;
    // Raw 16-bit depth is sent as it is.
    FrameInput r = f;
    r.depth = raw;
    Msg<pom_msgs_Frame> m2(&pom_msgs_Frame_desc);
    to_msg(r, *m2, scale);
    EXPECT_EQ(std::memcmp(m2->depth.data._buffer, m->depth.data._buffer, m->depth.data._length), 0);
  }
  // A hole stays a hole; 32FC1 is still what a writer without a scale sends.
  FrameInput f = small_frame();
  f.depth.at<float>(0, 0) = std::nanf("");
  EXPECT_EQ(depth_to_raw(f.depth, 1000).at<std::uint16_t>(0, 0), 0);
  EXPECT_EQ(depth_to_raw(f.depth, 1000).at<std::uint16_t>(0, 1), 1500);
  Msg<pom_msgs_Frame> m(&pom_msgs_Frame_desc);
  to_msg(f, *m);
  EXPECT_STREQ(m->depth.encoding, "32FC1");
  EXPECT_NE(error_of([&] { depth_to_raw(f.depth, 0); }).find("depth scale"), std::string::npos);
}

}  // namespace
}  // namespace pom::node
