// Dataset folder reader: the three layouts on tiny generated folders, the malformed inputs, and
// the two real TUM folders under POM_SHARED_DATA_DIR (skipped when absent).

#include "pom/io/dataset.hpp"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>
#include <zlib.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "pom/memory/errors.hpp"
#include "temp_dir.hpp"

namespace fs = std::filesystem;

namespace {

// A folder named `name` (the dataset reader looks at the name) in a fresh temporary folder.
class TempDir {
 public:
  explicit TempDir(const std::string& name) : path_(root_.path / name) {
    fs::create_directories(path_);
  }
  std::string str() const { return path_.string(); }
  std::string operator/(const std::string& f) const { return (path_ / f).string(); }

 private:
  pom::test::TempDir root_{"dataset"};
  fs::path path_;
};

void write(const std::string& path, const std::string& text) {
  fs::create_directories(fs::path(path).parent_path());
  std::ofstream(path) << text;
}

// Synthetic images: rgb pixel (0,0) encodes the frame, depth is constant `raw`.
void write_rgb(const std::string& path, int w, int h, int value) {
  fs::create_directories(fs::path(path).parent_path());
  cv::Mat m(h, w, CV_8UC3, cv::Scalar(value, 2 * value % 256, 3 * value % 256));
  ASSERT_TRUE(cv::imwrite(path, m));
}
void write_depth(const std::string& path, int w, int h, std::uint16_t raw) {
  fs::create_directories(fs::path(path).parent_path());
  cv::Mat m(h, w, CV_16UC1, cv::Scalar(raw));
  m.at<std::uint16_t>(0, 0) = 0;  // one hole
  ASSERT_TRUE(cv::imwrite(path, m));
}

//! Expects `fn` to throw InputError whose message contains every one of `parts`.
template <class Fn>
void expect_input_error(Fn fn, std::initializer_list<std::string> parts) {
  try {
    fn();
    ADD_FAILURE() << "no InputError thrown";
  } catch (const pom::InputError& e) {
    const std::string msg = e.what();
    for (const auto& p : parts) EXPECT_NE(msg.find(p), std::string::npos) << msg;
  }
}

double angle_deg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle() * 180.0 / M_PI;
}

constexpr int kW = 64, kH = 48;

//! A valid "pom" folder with 3 frames; frame 1 has two detections, one with a mask.
void make_pom(const TempDir& d) {
  write(d / "intrinsics.yaml",
        "fx: 50.0\nfy: 51.0\ncx: 31.5\ncy: 23.5\nwidth: 64\nheight: 48\ndepth_scale: 1000\n");
  std::string rgb = "# timestamp path\n", depth = "# depth\n", poses = "# poses\n";
  const char* stamps[] = {"1305031229.528748", "1305031229.628748", "1305031229.728748"};
  for (int i = 0; i < 3; ++i) {
    const std::string n = std::to_string(i);
    write_rgb(d / ("rgb/" + n + ".png"), kW, kH, 10 + i);
    write_depth(d / ("depth/" + n + ".png"), kW, kH, std::uint16_t(1000 + 500 * i));
    rgb += std::string(stamps[i]) + " rgb/" + n + ".png\n";
    depth += std::string(stamps[i]) + " depth/" + n + ".png\n";
    // Frame i: position (i, 2i, 3i), rotated i·90° about z.
    const double a = i * M_PI / 4;  // half angle
    poses += std::string(stamps[i]) + " " + std::to_string(i) + " " + std::to_string(2 * i) + " " +
             std::to_string(3 * i) + " 0 0 " + std::to_string(std::sin(a)) + " " +
             std::to_string(std::cos(a)) + "\n";
  }
  write(d / "rgb.txt", rgb);
  write(d / "depth.txt", depth);
  write(d / "poses.txt", poses);
  cv::Mat mask = cv::Mat::zeros(kH, kW, CV_8UC1);
  mask(cv::Rect(10, 5, 8, 4)).setTo(1);  // non-zero = object: 1 must become 255
  fs::create_directories(d / "masks");
  ASSERT_TRUE(cv::imwrite(d / "masks/000001_00.png", mask));
  write(d / "detections.jsonl",
        "{\"frame\": 1, \"detections\": [{\"category\": \"mug\", \"score\": 0.9, "
        "\"box\": [10, 5, 8, 4], \"mask\": \"masks/000001_00.png\"}, "
        "{\"category\": \"cup\", \"box\": [20.4, 30.6, 10.2, 5.1]}]}\n"
        "\n"
        "{\"frame\": 2, \"detections\": [], \"note\": \"unknown keys are ignored\"}\n");
}

}  // namespace

TEST(DatasetPom, ReadsFramesPosesIntrinsicsAndDetections) {
  TempDir d("seq");
  make_pom(d);
  const pom::Dataset ds = pom::Dataset::open(d.str());
  EXPECT_EQ(ds.layout(), "pom");
  ASSERT_EQ(ds.size(), 3u);
  EXPECT_EQ(ds.skipped(), 0u);
  EXPECT_DOUBLE_EQ(ds.intrinsics().fx, 50.0);
  EXPECT_DOUBLE_EQ(ds.intrinsics().fy, 51.0);
  EXPECT_DOUBLE_EQ(ds.intrinsics().cx, 31.5);
  EXPECT_DOUBLE_EQ(ds.intrinsics().cy, 23.5);
  EXPECT_EQ(ds.intrinsics().width, 64);
  EXPECT_EQ(ds.intrinsics().height, 48);
  EXPECT_DOUBLE_EQ(ds.depth_scale(), 1000.0);
  // Decimal seconds are parsed exactly (a double would lose the last digits).
  EXPECT_EQ(ds.spec(0).stamp, 1305031229528748000LL);
  EXPECT_EQ(ds.spec(2).stamp, 1305031229728748000LL);

  const pom::FrameInput f = ds.load(1);
  EXPECT_EQ(f.frame_id, 1);
  EXPECT_EQ(f.stamp, 1305031229628748000LL);
  EXPECT_EQ(f.intrinsics, ds.intrinsics());
  EXPECT_EQ(f.rgb.type(), CV_8UC3);
  EXPECT_EQ(f.rgb.at<cv::Vec3b>(5, 5)[0], 11);  // BGR order: the first channel written
  ASSERT_EQ(f.depth.type(), CV_32FC1);
  EXPECT_FLOAT_EQ(f.depth.at<float>(10, 10), 1.5f);  // 1500 / 1000
  EXPECT_FLOAT_EQ(f.depth.at<float>(0, 0), 0.0f);    // hole stays 0
  EXPECT_NEAR((f.pose.t - Eigen::Vector3d(1, 2, 3)).norm(), 0, 1e-9);
  EXPECT_NEAR(
      angle_deg(f.pose.R, Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix()),
      0.0, 1e-3);

  ASSERT_EQ(f.detections.size(), 2u);
  const pom::Detection& mug = f.detections[0];
  EXPECT_EQ(mug.category, "mug");
  EXPECT_DOUBLE_EQ(mug.score, 0.9);
  EXPECT_EQ(mug.box, cv::Rect(10, 5, 8, 4));
  // Masks are kept box-sized (Detection::mask): pixel (0, 0) is the box's corner.
  ASSERT_EQ(mug.mask.type(), CV_8UC1);
  ASSERT_EQ(mug.mask.size(), cv::Size(8, 4));
  EXPECT_EQ(cv::countNonZero(mug.mask), 32);
  EXPECT_EQ(mug.mask.at<std::uint8_t>(6 - 5, 12 - 10), 255);
  const pom::Detection& cup = f.detections[1];
  EXPECT_EQ(cup.category, "cup");
  EXPECT_DOUBLE_EQ(cup.score, 1.0);  // default
  // Corners rounded: x 20.4 → 20, x + w = 30.6 → 31; y 30.6 → 31, y + h = 35.7 → 36.
  EXPECT_EQ(cup.box, cv::Rect(20, 31, 11, 5));
  EXPECT_TRUE(cup.mask.empty());
  EXPECT_TRUE(ds.load(0).detections.empty());
  EXPECT_TRUE(ds.load(2).detections.empty());
}

TEST(DatasetPom, HfovIntrinsicsFollowTheAuthorsConvention) {
  TempDir d("seq");
  make_pom(d);
  write(d / "intrinsics.yaml", "hfov_deg: 90\nwidth: 64\nheight: 48\ndepth_scale: 1000\n");
  const pom::Dataset ds = pom::Dataset::open(d.str());
  EXPECT_NEAR(ds.intrinsics().fx, 32.0, 1e-9);  // (64/2) / tan(45°)
  EXPECT_NEAR(ds.intrinsics().fy, 32.0, 1e-9);
  EXPECT_DOUBLE_EQ(ds.intrinsics().cx, 32.0);
  EXPECT_DOUBLE_EQ(ds.intrinsics().cy, 24.0);
}

TEST(DatasetPom, MalformedInputsNameTheFile) {
  {
    TempDir d("seq");
    make_pom(d);
    fs::remove(d / "poses.txt");  // intrinsics.yaml still says "pom"
    expect_input_error([&] { pom::Dataset::open(d.str()); }, {"poses.txt", "missing"});
  }
  {
    TempDir d("seq");
    make_pom(d);
    write(d / "poses.txt",
          "1305031229.528748 0 0 0 0 0 0 1\n"
          "1305031229.628748 0 0 0 nan 0 0 1\n"
          "1305031229.728748 0 0 0 0 0 0 1\n");
    expect_input_error([&] { pom::Dataset::open(d.str()); }, {"poses.txt:2", "qx", "not finite"});
  }
  {
    TempDir d("seq");
    make_pom(d);
    write(d / "poses.txt",
          "1305031229.528748 0 0 0 0 0 0 1\n"
          "1305031229.628748 0 0 0 0 0 1\n"  // 7 columns
          "1305031229.728748 0 0 0 0 0 0 1\n");
    expect_input_error([&] { pom::Dataset::open(d.str()); }, {"poses.txt:2", "8 columns"});
  }
  {  // A zero quaternion is a bad pose: its frame is refused, the others are read.
    TempDir d("seq");
    make_pom(d);
    write(d / "poses.txt",
          "1305031229.528748 0 0 0 0 0 0 1\n"
          "1305031229.628748 0 0 0 0 0 0 0\n"
          "1305031229.728748 0 0 0 0 0 0 1\n");
    const pom::Dataset ds = pom::Dataset::open(d.str());
    EXPECT_NO_THROW(ds.load(2));
    expect_input_error([&] { ds.load(1); }, {"poses.txt:2", "quaternion", "norm 0"});
  }
  {
    TempDir d("seq");
    make_pom(d);
    write(d / "rgb.txt",
          "1305031229.528748 rgb/0.png\nabc rgb/1.png\n1305031229.728748 rgb/2.png\n");
    expect_input_error([&] { pom::Dataset::open(d.str()); }, {"rgb.txt:2", "timestamp"});
  }
  {
    TempDir d("seq");
    make_pom(d);
    write(d / "rgb.txt",
          "1305031229.528748 rgb/0.png\n1305031229.628748 rgb/missing.png\n"
          "1305031229.728748 rgb/2.png\n");
    expect_input_error([&] { pom::Dataset::open(d.str()); }, {"rgb.txt:2", "missing.png"});
  }
  {
    TempDir d("seq");
    make_pom(d);
    write(d / "depth.txt",
          "1305031229.528748 depth/0.png\n1305031229.638748 depth/1.png\n"
          "1305031229.728748 depth/2.png\n");  // 10 ms off
    expect_input_error([&] { pom::Dataset::open(d.str()); }, {"depth.txt:2", "stamp differs"});
  }
  {
    TempDir d("seq");
    make_pom(d);
    write(d / "detections.jsonl",
          "{\"frame\": 1, \"detections\": []}\n{\"frame\": 2, \"detections\": [\n");
    expect_input_error([&] { pom::Dataset::open(d.str()); },
                       {"detections.jsonl:2", "not valid JSON"});
  }
  {
    TempDir d("seq");
    make_pom(d);
    write(d / "detections.jsonl", "{\"frame\": 7, \"detections\": []}\n");
    expect_input_error([&] { pom::Dataset::open(d.str()); },
                       {"detections.jsonl:1", "out of range"});
  }
  {
    TempDir d("seq");
    make_pom(d);
    write(d / "detections.jsonl",
          "{\"frame\": 0, \"detections\": [{\"category\": \"mug\", \"box\": [1, 2, 0, 4]}]}\n");
    expect_input_error([&] { pom::Dataset::open(d.str()); }, {"detections.jsonl:1", "box"});
  }
  {
    TempDir d("seq");
    make_pom(d);
    write(d / "intrinsics.yaml",
          "fx: 50\nfy: 50\ncx: 32\ncy: 24\nwidth: 64\nheight: 48\ndepth_sacle: 1000\n");
    expect_input_error([&] { pom::Dataset::open(d.str()); }, {"intrinsics.yaml:7", "depth_sacle"});
  }
  {
    TempDir d("seq");
    make_pom(d);
    write(d / "intrinsics.yaml", "fx: 50\nfy: 50\ncx: 32\ncy: 24\nwidth: 64\nheight: 48\n");
    expect_input_error([&] { pom::Dataset::open(d.str()); }, {"intrinsics.yaml", "depth_scale"});
  }
  {
    TempDir d("seq");
    make_pom(d);
    write(d / "intrinsics.yaml",
          "fx: fifty\nfy: 50\ncx: 32\ncy: 24\nwidth: 64\nheight: 48\ndepth_scale: 1000\n");
    expect_input_error([&] { pom::Dataset::open(d.str()); }, {"intrinsics.yaml:1", "'fx'"});
  }
  {  // Mask of the wrong size: caught when the frame is loaded.
    TempDir d("seq");
    make_pom(d);
    ASSERT_TRUE(cv::imwrite(d / "masks/000001_00.png", cv::Mat::zeros(24, 32, CV_8UC1)));
    const pom::Dataset ds = pom::Dataset::open(d.str());
    EXPECT_NO_THROW(ds.load(0));
    expect_input_error([&] { ds.load(1); }, {"000001_00.png", "32x24", "64x48"});
  }
  {  // Depth of the wrong type (8-bit PNG).
    TempDir d("seq");
    make_pom(d);
    ASSERT_TRUE(cv::imwrite(d / "depth/2.png", cv::Mat(kH, kW, CV_8UC1, cv::Scalar(100))));
    const pom::Dataset ds = pom::Dataset::open(d.str());
    expect_input_error([&] { ds.load(2); }, {"depth/2.png", "16-bit"});
  }
  {  // Rgb of the wrong size.
    TempDir d("seq");
    make_pom(d);
    write_rgb(d / "rgb/0.png", 32, 24, 1);
    const pom::Dataset ds = pom::Dataset::open(d.str());
    expect_input_error([&] { ds.load(0); }, {"rgb/0.png", "32x24"});
  }
  {  // Unreadable image.
    TempDir d("seq");
    make_pom(d);
    write(d / "rgb/1.png", "not a png");
    const pom::Dataset ds = pom::Dataset::open(d.str());
    expect_input_error([&] { ds.load(1); }, {"rgb/1.png", "cannot be read"});
  }
  {
    TempDir d("empty");
    expect_input_error([&] { pom::Dataset::open(d.str()); }, {"unknown dataset layout"});
    expect_input_error([&] { pom::Dataset::open(d / "nope"); }, {"nope", "does not exist"});
  }
}

namespace {

//! A "tum" folder: 5 rgb entries of which 3 survive the association rules.
void make_tum(const TempDir& d, bool with_yaml) {
  if (with_yaml)
    write(d / "intrinsics.yaml", "fx: 40\nfy: 40\ncx: 32\ncy: 24\nwidth: 64\nheight: 48\n");
  const char* rgb_t[] = {"10.000", "10.100", "10.200", "10.300", "10.500"};
  const char* dep_t[] = {"10.005", "10.130", "10.195", "10.310", "10.500"};
  std::string rgb = "# color images\n# timestamp filename\n", depth = "# depth maps\n";
  for (int i = 0; i < 5; ++i) {
    const std::string n = std::to_string(i);
    write_rgb(d / ("rgb/" + std::string(rgb_t[i]) + ".png"), kW, kH, 20 + i);
    write_depth(d / ("depth/" + std::string(dep_t[i]) + ".png"), kW, kH, std::uint16_t(5000 + i));
    rgb += std::string(rgb_t[i]) + " rgb/" + rgb_t[i] + ".png\n";
    depth += std::string(dep_t[i]) + " depth/" + dep_t[i] + ".png\n";
  }
  write(d / "rgb.txt", rgb);
  write(d / "depth.txt", depth);
  // gt: identity at 9.96, (1,2,3) rotated 90° about z at 10.04, then samples near 10.2, 10.3.
  const double s45 = std::sin(M_PI / 4), c45 = std::cos(M_PI / 4);
  std::ostringstream gt;
  gt.precision(17);
  gt << "# timestamp tx ty tz qx qy qz qw\n";
  gt << "9.96 0 0 0 0 0 0 1\n";
  gt << "10.04 1 2 3 0 0 " << s45 << " " << c45 << "\n";
  gt << "10.19 1 2 3 0 0 " << s45 << " " << c45 << "\n";
  gt << "10.31 4 2 3 0 0 " << s45 << " " << c45 << "\n";
  write(d / "groundtruth.txt", gt.str());
  // An associations.txt in the 12-column form of our fr1 subset; it is not read.
  write(d / "associations.txt", "garbage that would not parse\n");
}

}  // namespace

TEST(DatasetTum, AssociatesDepthAndInterpolatesPoses) {
  TempDir d("tum_seq");
  make_tum(d, true);
  const pom::Dataset ds = pom::Dataset::open(d.str());
  EXPECT_EQ(ds.layout(), "tum");
  EXPECT_DOUBLE_EQ(ds.depth_scale(), 5000.0);
  EXPECT_DOUBLE_EQ(ds.intrinsics().fx, 40.0);
  // 10.100: nearest depth 10.130 is 30 ms away (> 20 ms) → skipped.
  // 10.500: nearest gt 10.31 is 190 ms away (> 50 ms) → skipped.
  ASSERT_EQ(ds.size(), 3u);
  EXPECT_EQ(ds.skipped(), 2u);
  EXPECT_EQ(ds.spec(0).stamp, 10'000'000'000LL);
  EXPECT_EQ(ds.spec(1).stamp, 10'200'000'000LL);
  EXPECT_EQ(ds.spec(2).stamp, 10'300'000'000LL);
  EXPECT_EQ(fs::path(ds.spec(1).depth_path).filename(), "10.195.png");
  EXPECT_EQ(fs::path(ds.spec(2).depth_path).filename(), "10.310.png");
  for (std::size_t i = 0; i < ds.size(); ++i) EXPECT_EQ(ds.spec(i).frame_id, pom::FrameId(i));

  // Frame 0 at 10.00 lies midway between gt 9.96 (identity) and 10.04 (90° about z):
  // slerp gives 45° about z, the translation is the midpoint.
  const pom::Pose& p0 = ds.spec(0).pose;
  EXPECT_NEAR((p0.t - Eigen::Vector3d(0.5, 1.0, 1.5)).norm(), 0.0, 1e-9);
  const Eigen::Matrix3d r45 =
      Eigen::AngleAxisd(M_PI / 4, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_NEAR(angle_deg(p0.R, r45), 0.0, 1e-6);
  // Frame 1 at 10.20 between 10.19 and 10.31: alpha = 1/12, x = 1 + 3/12.
  EXPECT_NEAR((ds.spec(1).pose.t - Eigen::Vector3d(1.25, 2, 3)).norm(), 0.0, 1e-9);
  // Frame 2 at 10.30: alpha = 11/12, x = 1 + 33/12.
  EXPECT_NEAR(ds.spec(2).pose.t.x(), 1.0 + 33.0 / 12.0, 1e-9);

  const pom::FrameInput f = ds.load(1);
  EXPECT_EQ(f.frame_id, 1);
  EXPECT_FLOAT_EQ(f.depth.at<float>(3, 3), 5002.0f / 5000.0f);  // depth/10.195.png
  EXPECT_EQ(f.rgb.at<cv::Vec3b>(3, 3)[0], 22);                  // rgb/10.200.png
}

TEST(DatasetTum, TighterTolerancesSkipMore) {
  TempDir d("tum_seq");
  make_tum(d, true);
  pom::DatasetConfig cfg;
  cfg.max_depth_dt_ns = 6'000'000;  // 10.195 (5 ms) passes, 10.310 (10 ms) does not
  cfg.max_pose_dt_ns = 30'000'000;  // frame 0 is 40 ms from its gt samples
  const pom::Dataset ds = pom::Dataset::open(d.str(), cfg);
  ASSERT_EQ(ds.size(), 1u);
  EXPECT_EQ(ds.spec(0).stamp, 10'200'000'000LL);
  EXPECT_EQ(ds.skipped(), 4u);
}

TEST(DatasetTum, PresetIntrinsicsFromTheFolderName) {
  {
    TempDir d("rgbd_dataset_freiburg2_desk_tiny");
    make_tum(d, false);
    const pom::Dataset ds = pom::Dataset::open(d.str());
    EXPECT_DOUBLE_EQ(ds.intrinsics().fx, 520.9);
    EXPECT_DOUBLE_EQ(ds.intrinsics().fy, 521.0);
    EXPECT_DOUBLE_EQ(ds.intrinsics().cx, 325.1);
    EXPECT_DOUBLE_EQ(ds.intrinsics().cy, 249.7);
    EXPECT_EQ(ds.intrinsics().width, 640);
    // The tiny images do not match the preset's 640x480.
    expect_input_error([&] { ds.load(0); }, {"rgb/10.000.png", "64x48", "640x480"});
  }
  {
    TempDir d("tum_fr1_tiny");
    make_tum(d, false);
    const pom::Dataset ds = pom::Dataset::open(d.str());
    EXPECT_DOUBLE_EQ(ds.intrinsics().fx, 525.0);
    EXPECT_DOUBLE_EQ(ds.intrinsics().cx, 319.5);
    EXPECT_DOUBLE_EQ(ds.intrinsics().cy, 239.5);
  }
  {
    TempDir d("some_sequence");
    make_tum(d, false);
    expect_input_error([&] { pom::Dataset::open(d.str()); }, {"some_sequence", "TUM camera"});
  }
  {
    TempDir d("tum_fr3_seq");
    make_tum(d, false);
    write(d / "groundtruth.txt", "9.96 0 0 0 0 0 0 1\n9.95 0 0 0 0 0 0 1\n");
    expect_input_error([&] { pom::Dataset::open(d.str()); },
                       {"groundtruth.txt:2", "does not increase"});
  }
}

namespace {

constexpr int kTumW = 640, kTumH = 480;

//! A "tum_keyframes_bbox" folder like the cabinet one: 3 keyframes; keyframe 0 has a box,
//! keyframe 1 has no box file, keyframe 2 an empty one.
void make_keyframes(const TempDir& d) {
  std::string rgb = "# color images\n# file: 'x - key frame'\n# timestamp filename\n";
  std::string depth = rgb;
  std::string poses;
  for (int i = 0; i < 3; ++i) {
    char n[8];
    std::snprintf(n, sizeof n, "%04d", i);
    write_rgb(d / ("raw_imgs/" + std::string(n) + "_rgb_raw.jpg"), kTumW, kTumH, 100);
    write_depth(d / ("depth_imgs/" + std::string(n) + "_depth_raw.png"), kTumW, kTumH,
                std::uint16_t(10000 + i));
    rgb += std::to_string(i) + " raw_imgs/" + n + "_rgb_raw.jpg\n";
    depth += std::to_string(i) + " depth_imgs/" + n + "_depth_raw.png\n";
    poses += "1341841278." + std::to_string(1000 + i) + "\t" + std::to_string(i) +
             "\t0.5\t1.1\t0\t0\t0\t1\t\n";
  }
  rgb.pop_back();  // the real files end without a newline
  write(d / "rgb.txt", rgb);
  write(d / "depth.txt", depth);
  write(d / "truth_cam_poses.txt", poses);
  write(d / "bbox_2d_yolov2/0000_yolo2_0.15.txt", "203\t11\t330\t378\t0.32\n");
  write(d / "bbox_2d_yolov2/0002_yolo2_0.15.txt", "");
}

}  // namespace

TEST(DatasetKeyframes, ReadsIndexKeyedListsPosesAndBoxes) {
  TempDir d("kf");
  make_keyframes(d);
  const pom::Dataset ds = pom::Dataset::open(d.str());
  EXPECT_EQ(ds.layout(), "tum_keyframes_bbox");
  ASSERT_EQ(ds.size(), 3u);
  EXPECT_DOUBLE_EQ(ds.intrinsics().fx, 535.4);
  EXPECT_DOUBLE_EQ(ds.intrinsics().fy, 539.2);
  EXPECT_DOUBLE_EQ(ds.intrinsics().cx, 320.1);
  EXPECT_DOUBLE_EQ(ds.intrinsics().cy, 247.6);
  EXPECT_DOUBLE_EQ(ds.depth_scale(), 5000.0);
  EXPECT_EQ(ds.spec(1).stamp, 1341841278100100000LL);  // "1341841278.1001"
  EXPECT_NEAR((ds.spec(2).pose.t - Eigen::Vector3d(2, 0.5, 1.1)).norm(), 0, 1e-12);
  ASSERT_EQ(ds.spec(0).detections.size(), 1u);
  EXPECT_EQ(ds.spec(0).detections[0].category, "cabinet");
  EXPECT_DOUBLE_EQ(ds.spec(0).detections[0].score, 0.32);
  EXPECT_EQ(ds.spec(0).detections[0].box, cv::Rect(203, 11, 330, 378));
  EXPECT_TRUE(ds.spec(1).detections.empty());  // no file
  EXPECT_TRUE(ds.spec(2).detections.empty());  // empty file
  const pom::FrameInput f = ds.load(2);
  EXPECT_FLOAT_EQ(f.depth.at<float>(100, 100), 10002.0f / 5000.0f);
  EXPECT_EQ(f.rgb.size(), cv::Size(kTumW, kTumH));
}

TEST(DatasetKeyframes, MalformedInputsNameTheFile) {
  {
    TempDir d("kf");
    make_keyframes(d);
    fs::remove(d / "truth_cam_poses.txt");  // bbox_2d_yolov2/ still says "keyframes"
    expect_input_error([&] { pom::Dataset::open(d.str()); }, {"truth_cam_poses.txt", "missing"});
  }
  {
    TempDir d("kf");
    make_keyframes(d);
    write(d / "truth_cam_poses.txt", "1.0\t0\t0\t0\t0\t0\t0\t1\t\n2.0\t0\t0\t0\t0\t0\t0\t1\t\n");
    expect_input_error([&] { pom::Dataset::open(d.str()); }, {"truth_cam_poses.txt", "keyframe 2"});
  }
  {
    TempDir d("kf");
    make_keyframes(d);
    write(d / "bbox_2d_yolov2/0000_yolo2_0.15.txt", "203 11 330 378\n");
    expect_input_error([&] { pom::Dataset::open(d.str()); },
                       {"0000_yolo2_0.15.txt:1", "5 columns"});
  }
  {
    TempDir d("kf");
    make_keyframes(d);
    write(d / "truth_cam_poses.txt",
          "1.0\t0\t0\t0\t0\t0\t0\t1\t\n2.0\t0\tNaN\t0\t0\t0\t0\t1\t\n"
          "3.0\t0\t0\t0\t0\t0\t0\t1\t\n");
    expect_input_error([&] { pom::Dataset::open(d.str()); }, {"truth_cam_poses.txt:2", "ty"});
  }
}

// ---- the real folders ----------------------------------------------------------------------

// ---- limits (pom/memory/limits.hpp): each refuses its frame, the others are read ----------

namespace {

//! A PNG of w x h 8-bit grey pixels, all zero: IHDR, then (with `pixels`) the deflated rows
//! written as the PNG standard wants them, or nothing (a header with truncated data).
void write_png(const std::string& path, std::uint32_t w, std::uint32_t h, bool pixels) {
  std::string out("\x89PNG\r\n\x1a\n", 8);
  auto be32 = [](std::uint32_t v) {
    return std::string{char(v >> 24), char(v >> 16), char(v >> 8), char(v)};
  };
  auto chunk = [&](const char* type, const std::string& data) {
    const std::string body = std::string(type, 4) + data;
    out += be32(std::uint32_t(data.size())) + body +
           be32(std::uint32_t(
               crc32(0, reinterpret_cast<const Bytef*>(body.data()), uInt(body.size()))));
  };
  chunk("IHDR", be32(w) + be32(h) + std::string("\x08\x00\x00\x00\x00", 5));
  if (pixels) {
    z_stream z{};
    ASSERT_EQ(deflateInit(&z, Z_BEST_COMPRESSION), Z_OK);
    std::vector<Bytef> row(w + 1, 0), buf(1 << 16);  // filter byte 0, then the pixels
    std::string idat;
    for (std::uint32_t r = 0; r <= h; ++r) {
      z.next_in = row.data();
      z.avail_in = r < h ? uInt(row.size()) : 0;
      do {
        z.next_out = buf.data();
        z.avail_out = uInt(buf.size());
        deflate(&z, r < h ? Z_NO_FLUSH : Z_FINISH);
        idat.append(reinterpret_cast<char*>(buf.data()), buf.size() - z.avail_out);
      } while (z.avail_out == 0);
    }
    deflateEnd(&z);
    chunk("IDAT", idat);
    chunk("IEND", "");
  }
  std::ofstream(path, std::ios::binary) << out;
}

long max_rss_kb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss;
}

}  // namespace

TEST(DatasetLimits, PathsOutsideTheFolderRefuseTheirFrameNamingThePath) {
  TempDir d("seq");
  make_pom(d);
  const std::string outside = d / "../outside.png";  // beside the dataset folder
  ASSERT_TRUE(cv::imwrite(outside, cv::Mat::zeros(kH, kW, CV_8UC1)));
  fs::create_symlink(outside, d / "masks/link.png");  // inside, but it leads out
  write(d / "detections.jsonl",
        "{\"frame\": 0, \"detections\": [{\"category\": \"mug\", \"box\": [1, 1, 5, 5], "
        "\"mask\": \"../../etc/passwd\"}]}\n"
        "{\"frame\": 1, \"detections\": [{\"category\": \"mug\", \"box\": [10, 5, 8, 4], "
        "\"mask\": \"masks/000001_00.png\"}]}\n"
        "{\"frame\": 2, \"detections\": [{\"category\": \"cup\", \"box\": [1, 1, 5, 5], "
        "\"mask\": \"masks/link.png\"}]}\n");
  const pom::Dataset ds = pom::Dataset::open(d.str());
  ASSERT_EQ(ds.size(), 3u);
  expect_input_error([&] { ds.load(0); },
                     {"detections.jsonl:1", "detection 0: mask", "'../../etc/passwd' resolves to",
                      "/etc/passwd'", "outside the dataset folder"});
  EXPECT_EQ(ds.load(1).detections.size(), 1u);
  expect_input_error([&] { ds.load(2); },
                     {"detections.jsonl:3", "'masks/link.png'", "outside.png", "outside"});
  // rgb.txt and depth.txt are held to the same rule.
  write(d / "detections.jsonl", "");
  write(d / "rgb.txt",
        "1305031229.528748 rgb/0.png\n1305031229.628748 ../outside.png\n"
        "1305031229.728748 rgb/../rgb/2.png\n");
  const pom::Dataset ds2 = pom::Dataset::open(d.str());
  expect_input_error([&] { ds2.load(1); }, {"rgb.txt:2", "'../outside.png'", "outside"});
  EXPECT_NO_THROW(ds2.load(2));  // ".." that stays inside is fine
}

TEST(DatasetLimits, AnImageWhoseHeaderIsHugeIsRefusedBeforeItIsDecoded) {
  TempDir d("seq");
  make_pom(d);
  // 16000 x 16000 grey zeros: a valid PNG of about 250 kB that decodes to 256 MB (768 MB as
  // colour); and a header alone with its data cut off.
  write_png(d / "rgb/1.png", 16000, 16000, true);
  EXPECT_LT(fs::file_size(d / "rgb/1.png"), 1u << 20);
  write_png(d / "masks/000001_00.png", 16000, 16000, false);
  const pom::Dataset ds = pom::Dataset::open(d.str());
  const long before = max_rss_kb();
  expect_input_error([&] { ds.load(1); }, {"rgb/1.png", "16000x16000 (its header)", "64x48"});
  write_rgb(d / "rgb/1.png", kW, kH, 11);
  expect_input_error([&] { ds.load(1); }, {"000001_00.png", "mask is 16000x16000", "64x48"});
  EXPECT_LT(max_rss_kb() - before, 64 * 1024) << "the images were decoded";
  EXPECT_NO_THROW(ds.load(0));
  EXPECT_NO_THROW(ds.load(2));
}

TEST(DatasetLimits, MoreDetectionsThanTheGraphTakesRefuseTheFrameAsTheGraphDoes) {
  TempDir d("seq");
  make_pom(d);
  auto line = [](int frame, int n) {
    std::string l = "{\"frame\": " + std::to_string(frame) + ", \"detections\": [";
    for (int k = 0; k < n; ++k) {
      l += std::string(k ? ", " : "") + "{\"category\": \"mug\", \"box\": [1, 1, 5, 5]}";
    }
    return l + "]}\n";
  };
  // 5,000 for frame 1 over two lines; exactly 4,096 for frame 2.
  write(d / "detections.jsonl", line(1, 2500) + line(2, 4096) + line(1, 2500));
  const pom::Dataset ds = pom::Dataset::open(d.str());
  expect_input_error([&] { ds.load(1); }, {"detections.jsonl:1", "frame 1",
                                           "5000 detections in one frame (at most 4096)"});
  EXPECT_TRUE(ds.spec(1).detections.empty());  // not kept
  EXPECT_EQ(ds.load(2).detections.size(), 4096u);
  EXPECT_NO_THROW(ds.load(0));
}

TEST(DatasetLimits, ACategoryLongerThan128BytesRefusesTheFrame) {
  TempDir d("seq");
  make_pom(d);
  const std::string huge(10 << 20, 'x'), longest(128, 'y');
  write(d / "detections.jsonl", "{\"frame\": 0, \"detections\": [{\"category\": \"" + huge +
                                    "\", \"box\": [1, 1, 5, 5]}]}\n"
                                    "{\"frame\": 2, \"detections\": [{\"category\": \"" +
                                    longest + "\", \"box\": [1, 1, 5, 5]}]}\n");
  const pom::Dataset ds = pom::Dataset::open(d.str());
  try {
    ds.load(0);
    ADD_FAILURE() << "a 10 MB category was accepted";
  } catch (const pom::InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("detections.jsonl:1: detection 0: category 'xxxx"), std::string::npos);
    EXPECT_NE(msg.find("has 10485760 bytes (at most 128)"), std::string::npos) << msg;
    EXPECT_LT(msg.size(), 400u);  // the name is quoted by its start only
  }
  EXPECT_TRUE(ds.spec(0).detections.empty());
  EXPECT_EQ(ds.load(2).detections.at(0).category, longest);
}

TEST(DatasetLimits, NonUnitQuaternionsAndFarTranslationsRefuseTheirFrame) {
  {
    TempDir d("seq");
    make_pom(d);
    write(d / "poses.txt",
          "1305031229.528748 0 0 0 0 0 0.0005 1\n"  // |q| = 1.0000001: fine (normalised)
          "1305031229.628748 0 0 0 0 0 0 1.002\n"   // |q| off by 2e-3
          "1305031229.728748 1e300 0 0 0 0 0 1\n");
    const pom::Dataset ds = pom::Dataset::open(d.str());
    EXPECT_NO_THROW(ds.load(0));
    expect_input_error([&] { ds.load(1); },
                       {"poses.txt:2", "quaternion", "norm 1.002", "must be 1 within 0.001"});
    expect_input_error([&] { ds.load(2); },
                       {"poses.txt:3", "translation", "1e+300", "at most 10000 m"});
  }
  {  // tum: a frame interpolated from a bad gt sample is refused; frame 0 uses good samples.
    TempDir d("tum_seq");
    make_tum(d, true);
    write(d / "groundtruth.txt",
          "9.96 0 0 0 0 0 0 1\n10.04 0 0 0 0 0 0 1\n10.19 1 2 3 0 0 0 1\n10.31 4 2 3 0 0 0 3\n");
    const pom::Dataset ds = pom::Dataset::open(d.str());
    ASSERT_EQ(ds.size(), 3u);
    EXPECT_NO_THROW(ds.load(0));
    expect_input_error([&] { ds.load(1); }, {"groundtruth.txt:4", "norm 3"});
    expect_input_error([&] { ds.load(2); }, {"groundtruth.txt:4", "norm 3"});
  }
}

TEST(DatasetReal, CabinetKeyframes) {
  const std::string dir = std::string(POM_SHARED_DATA_DIR) + "/tum_fr3_cabinet_kf58_bbox";
  if (!fs::is_directory(dir)) GTEST_SKIP() << dir << " is absent";
  const pom::Dataset ds = pom::Dataset::open(dir);
  EXPECT_EQ(ds.layout(), "tum_keyframes_bbox");
  ASSERT_EQ(ds.size(), 58u);
  EXPECT_DOUBLE_EQ(ds.intrinsics().fx, 535.4);
  EXPECT_DOUBLE_EQ(ds.intrinsics().fy, 539.2);
  EXPECT_DOUBLE_EQ(ds.intrinsics().cx, 320.1);
  EXPECT_DOUBLE_EQ(ds.intrinsics().cy, 247.6);
  for (std::size_t i = 0; i < ds.size(); ++i) {
    ASSERT_EQ(ds.spec(i).detections.size(), 1u) << "keyframe " << i;
    EXPECT_EQ(ds.spec(i).detections[0].category, "cabinet");
    EXPECT_GT(ds.spec(i).detections[0].score, 0.15);
    EXPECT_LT(ds.spec(i).detections[0].score, 0.73);
  }
  // Keyframe 0: "1341841278.8427 -2.5508 0.9872 1.1019 ..." and box "203 11 330 378 0.32".
  EXPECT_EQ(ds.spec(0).stamp, 1341841278842700000LL);
  EXPECT_NEAR((ds.spec(0).pose.t - Eigen::Vector3d(-2.5508, 0.9872, 1.1019)).norm(), 0, 1e-9);
  EXPECT_EQ(ds.spec(0).detections[0].box, cv::Rect(203, 11, 330, 378));
  // 38.4 s of keyframes.
  EXPECT_NEAR(double(ds.spec(57).stamp - ds.spec(0).stamp) * 1e-9, 38.4, 0.05);
  // The camera stays 0.89–1.32 m above the floor (world +z up).
  for (std::size_t i = 0; i < ds.size(); ++i) {
    EXPECT_GT(ds.spec(i).pose.t.z(), 0.85);
    EXPECT_LT(ds.spec(i).pose.t.z(), 1.35);
  }
  const pom::FrameInput f = ds.load(30);
  EXPECT_EQ(f.rgb.size(), cv::Size(640, 480));
  const double valid = double(cv::countNonZero(f.depth > 0)) / double(f.depth.total());
  EXPECT_GT(valid, 0.5);
}

TEST(DatasetReal, Fr1RpyStandardTumLayout) {
  const std::string dir = std::string(POM_SHARED_DATA_DIR) + "/tum_fr1_rpy_90";
  if (!fs::is_directory(dir)) GTEST_SKIP() << dir << " is absent";
  const pom::Dataset ds = pom::Dataset::open(dir);
  EXPECT_EQ(ds.layout(), "tum");
  // All 90 rgb frames survive: I checked the files, every rgb stamp has a depth stamp within
  // 12.3 ms (< 20 ms) and a groundtruth sample within 4.7 ms (< 50 ms; gt is 100 Hz and spans
  // the subset ±1 s).
  EXPECT_EQ(ds.size(), 90u);
  EXPECT_EQ(ds.skipped(), 0u);
  EXPECT_DOUBLE_EQ(ds.intrinsics().fx, 525.0);
  EXPECT_DOUBLE_EQ(ds.intrinsics().fy, 525.0);
  EXPECT_DOUBLE_EQ(ds.intrinsics().cx, 319.5);
  EXPECT_DOUBLE_EQ(ds.intrinsics().cy, 239.5);
  EXPECT_EQ(ds.spec(0).stamp, 1305031229528748000LL);
  EXPECT_EQ(fs::path(ds.spec(0).depth_path).filename(), "1305031229.528784.png");
  EXPECT_EQ(ds.spec(89).stamp, 1305031235461669000LL);

  // The interpolated pose agrees with the nearest gt line that associations.txt lists
  // (|dt| <= 5 ms; the camera turns fast, so allow a little).
  std::ifstream in(dir + "/associations.txt");
  std::string line;
  std::size_t i = 0;
  double worst_t = 0, worst_deg = 0;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ss(line);
    std::string rs, rf, ds_, df, gs;
    double tx, ty, tz, qx, qy, qz, qw;
    ss >> rs >> rf >> ds_ >> df >> gs >> tx >> ty >> tz >> qx >> qy >> qz >> qw;
    ASSERT_LT(i, ds.size());
    const pom::Pose ref = pom::Pose::from_tum(tx, ty, tz, qx, qy, qz, qw);
    worst_t = std::max(worst_t, (ds.spec(i).pose.t - ref.t).norm());
    worst_deg = std::max(worst_deg, angle_deg(ds.spec(i).pose.R, ref.R));
    EXPECT_EQ(fs::path(ds.spec(i).depth_path).filename(), fs::path(df).filename()) << i;
    ++i;
  }
  EXPECT_EQ(i, 90u);
  std::printf("fr1/rpy: interpolated vs nearest gt line: max |dt| %.4f m, max angle %.3f deg\n",
              worst_t, worst_deg);
  EXPECT_LT(worst_t, 0.01);
  EXPECT_LT(worst_deg, 2.0);
  const pom::FrameInput f = ds.load(45);
  EXPECT_EQ(f.depth.size(), cv::Size(640, 480));
  double sum = 0;
  int n = 0;
  for (int v = 0; v < f.depth.rows; v += 4) {
    for (int u = 0; u < f.depth.cols; u += 4) {
      const float z = f.depth.at<float>(v, u);
      if (z > 0) sum += z, ++n;
    }
  }
  // About 70 % valid with a median near 1.1–1.2 m (README); the mean is in that region.
  EXPECT_GT(double(n) / (160.0 * 120.0), 0.5);
  EXPECT_GT(sum / n, 0.6);
  EXPECT_LT(sum / n, 2.5);
}
