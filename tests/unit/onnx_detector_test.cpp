// The onnx detector and the onnx image encoders on tiny models with the real layouts
// (tests/support/make_tiny_detectors.py writes them with python3-onnx): letterbox, channel
// order, box decoding back to the image, score threshold, class-wise NMS, YOLOv8-seg masks from
// prototypes, CLIP's and DINOv2's preprocessing with a ViT-style token output, and each bad
// model a clear error. Needs /usr/bin/python3 with python3-onnx
// (launch_scripts/setup.sh installs it): without it these tests fail, saying so.

#include "pom/memory/onnx_detector.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <string>

#include "pom/memory/config.hpp"
#include "pom/memory/errors.hpp"
#include "pom/memory/image_encoder.hpp"
#include "temp_dir.hpp"

namespace pom {
namespace {

const char* const kPython = "/usr/bin/python3";
// The mean red of the network input for a pure red 640x480 image letterboxed into 320x320:
// 240 rows of 1.0 and 80 rows of the grey padding 114/255 (the net sums in float32: 2e-4).
const double kRedMean = (240.0 + 80.0 * 114.0 / 255.0) / 320.0;

class OnnxDetectorTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::TempDir("onnx_models");
    const std::string cmd = std::string(kPython) + " " + POM_SOURCE_DIR +
                            "/tests/support/make_tiny_detectors.py --out-dir " + dir_->str() +
                            " 2>&1";
    FILE* p = ::popen(cmd.c_str(), "r");
    std::array<char, 4096> buf{};
    std::size_t n;
    while (p && (n = std::fread(buf.data(), 1, buf.size(), p)) > 0) log_.append(buf.data(), n);
    status_ = p ? ::pclose(p) : -1;
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  void SetUp() override {
    ASSERT_EQ(status_, 0) << "could not build the tiny models (needs " << kPython
                          << " with python3-onnx, launch_scripts/setup.sh): " << log_;
  }
  static std::string path(const std::string& name) { return (*dir_) / name; }

  static OnnxDetectorConfig config(const std::string& model, const std::string& layout) {
    OnnxDetectorConfig c;
    c.model_path = path(model);
    c.vocabulary_path = path("vocabulary.txt");
    c.layout = layout;
    c.input_width = c.input_height = 320;
    return c;
  }
  static FrameInput red_frame() {
    FrameInput f;
    f.frame_id = 3;
    f.rgb = cv::Mat(480, 640, CV_8UC3, cv::Scalar(0, 0, 255));  // BGR: pure red
    return f;
  }
  //! The InputError message of make_onnx_detector(c), "" when it loads.
  static std::string load_error(const OnnxDetectorConfig& c) {
    try {
      make_onnx_detector(c);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  }

  static test::TempDir* dir_;
  static std::string log_;
  static int status_;
};
test::TempDir* OnnxDetectorTest::dir_ = nullptr;
std::string OnnxDetectorTest::log_;
int OnnxDetectorTest::status_ = -1;

double mask_iou(const cv::Mat& a, const cv::Mat& b) {
  const double u = cv::countNonZero(a | b);
  return u > 0 ? cv::countNonZero(a & b) / u : 0.0;
}

TEST(Letterbox, MatchesUltralyticsCentredPadding) {
  const Letterbox lb = letterbox_geometry(cv::Size(640, 480), cv::Size(320, 320));
  EXPECT_DOUBLE_EQ(lb.scale, 0.5);
  EXPECT_EQ(lb.resized, cv::Size(320, 240));
  EXPECT_EQ(lb.pad_x, 0);
  EXPECT_EQ(lb.pad_y, 40);
  // An odd padding puts the extra row at the bottom (round(dh - 0.1)): 640x481 into 640x640.
  EXPECT_EQ(letterbox_geometry(cv::Size(640, 481), cv::Size(640, 640)).pad_y, 79);
  const cv::Mat blob = letterbox_blob(cv::Mat(480, 640, CV_8UC3, cv::Scalar(255, 0, 0)),
                                      cv::Size(320, 320));  // pure blue
  ASSERT_EQ(blob.dims, 4);
  EXPECT_EQ(blob.size[1], 3);
  auto at = [&](int c, int y, int x) { return blob.ptr<float>(0, c)[y * 320 + x]; };
  EXPECT_FLOAT_EQ(at(0, 0, 0), 114.f / 255.f);  // padding, channel R
  EXPECT_FLOAT_EQ(at(2, 100, 5), 1.f);          // blue is channel 2 (RGB)
  EXPECT_FLOAT_EQ(at(0, 100, 5), 0.f);
}

TEST_F(OnnxDetectorTest, YoloWorldBoxesAreDecodedThresholdedAndSuppressed) {
  const auto det = make_onnx_detector(config("yolo_world.onnx", "yolo"));
  EXPECT_EQ(det->name(), "onnx:yolo_world");
  const std::vector<Detection> d = det->detect(red_frame());
  ASSERT_EQ(d.size(), 3u);  // anchor 1 suppressed (same class), anchor 3 under the threshold
  // Sorted by score: chair 0.9, mug (the mean red of the letterboxed input), book 0.7.
  EXPECT_EQ(d[0].category, "chair");
  EXPECT_NEAR(d[0].score, 0.9, 1e-6);
  EXPECT_EQ(d[0].box, cv::Rect(120, 120, 80, 80));
  EXPECT_EQ(d[1].category, "mug");
  EXPECT_NEAR(d[1].score, kRedMean, 5e-4);  // 0.862: RGB order and the grey padding
  EXPECT_EQ(d[1].box, cv::Rect(220, 190, 200, 100));
  EXPECT_EQ(d[2].category, "book");
  EXPECT_EQ(d[2].box, cv::Rect(230, 194, 200, 100));         // class-wise NMS keeps it
  for (const Detection& x : d) EXPECT_TRUE(x.mask.empty());  // box only: lifting segments it
  // A frame whose red is gone has no mug: the score follows the image.
  FrameInput blue = red_frame();
  blue.rgb.setTo(cv::Scalar(255, 0, 0));
  const std::vector<Detection> b = det->detect(blue);
  ASSERT_EQ(b.size(), 3u);  // the class-0 box at anchor 1 (0.6) now survives NMS instead
  EXPECT_EQ(b[1].category, "book");
  EXPECT_EQ(b[2].category, "mug");
  EXPECT_NEAR(b[2].score, 0.6, 1e-6);
  EXPECT_EQ(b[2].box, cv::Rect(230, 194, 200, 100));
}

TEST_F(OnnxDetectorTest, YoloSegMasksComeFromThePrototypes) {
  const auto det = make_onnx_detector(config("yolo_seg.onnx", "yolo_seg"));
  const std::vector<Detection> d = det->detect(red_frame());
  ASSERT_EQ(d.size(), 2u);
  const cv::Rect box(160, 160, 320, 160);
  const cv::Size image(640, 480);
  cv::Mat left = cv::Mat::zeros(image, CV_8UC1), right = left.clone();
  left(cv::Rect(160, 160, 160, 160)).setTo(255);  // prototype 0 > 0: x 20..40, y 30..50 at 1/4
  right(cv::Rect(320, 160, 160, 160)).setTo(255);
  for (const Detection& x : d) {
    EXPECT_EQ(x.box, box);
    ASSERT_EQ(x.mask.size(), box.size());  // box-sized
    const cv::Mat full = full_size_mask(x.mask, x.box, image);
    if (x.category == "mug") {
      EXPECT_NEAR(x.score, kRedMean, 5e-4);
      EXPECT_GE(mask_iou(full, left), 0.95);  // coefficients (1, 0)
    } else {
      EXPECT_EQ(x.category, "book");
      EXPECT_GE(mask_iou(full, right), 0.95);  // coefficients (-1, 0)
    }
  }
}

TEST_F(OnnxDetectorTest, BadModelsAreClearErrorsAtLoad) {
  OnnxDetectorConfig c = config("no_such.onnx", "yolo");
  EXPECT_NE(load_error(c).find("does not exist"), std::string::npos) << load_error(c);
  c.model_path = path("not_onnx.onnx");
  std::string e = load_error(c);
  EXPECT_NE(e.find("cannot load model '" + c.model_path + "'"), std::string::npos) << e;
  c.model_path = path("truncated.onnx");
  e = load_error(c);
  EXPECT_NE(e.find("cannot load model '" + c.model_path + "'"), std::string::npos) << e;
  // An input size that the fixed-shape export does not take.
  c = config("yolo_world.onnx", "yolo");
  c.input_width = c.input_height = 640;
  e = load_error(c);
  EXPECT_NE(e.find("fails on a [1, 3, 640, 640] input"), std::string::npos) << e;
  // A vocabulary with the wrong number of names.
  c = config("yolo_world.onnx", "yolo");
  c.vocabulary_path = path("vocabulary_short.txt");
  e = load_error(c);
  EXPECT_NE(e.find("[1, 4 + 2 classes, N]"), std::string::npos) << e;
  EXPECT_NE(e.find("got [1, 7, 5]"), std::string::npos) << e;
  // The wrong layout: a box-only model read as YOLOv8-seg has no prototypes.
  c = config("yolo_world.onnx", "yolo_seg");
  e = load_error(c);
  EXPECT_NE(e.find("no prototype output"), std::string::npos) << e;
  c = config("yolo_world.onnx", "yolo");
  c.vocabulary_path = path("missing_vocabulary.txt");
  EXPECT_NE(load_error(c).find("cannot be read"), std::string::npos);
}

TEST_F(OnnxDetectorTest, NanOutputsAreAnErrorNotDetections) {
  const auto det = make_onnx_detector(config("nan.onnx", "yolo"));
  try {
    det->detect(red_frame());
    FAIL() << "NaN boxes were decoded";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("NaN"), std::string::npos) << e.what();
  }
  FrameInput no_colour;
  EXPECT_THROW(det->detect(no_colour), InputError);
}

// ---- image encoders: each model's preprocessing, the token, the shape check ----------------

//! A black 640x480 image with a white strip at x < 100: DINOv2's Resize(256) + CenterCrop(224)
//! cuts the strip away, CLIP's Resize(224) + CenterCrop(224) keeps 9.7 of its columns.
cv::Mat strip_image() {
  cv::Mat m(480, 640, CV_8UC3, cv::Scalar::all(0));
  m(cv::Rect(0, 0, 100, 480)).setTo(cv::Scalar::all(255));
  return m;
}

TEST_F(OnnxDetectorTest, Dinov2PresetCropsNormalisesAndTakesTheClassToken) {
  EncoderConfig c;
  c.type = "onnx";
  c.model_path = path("vit.onnx");
  apply_encoder_preset(c, "dinov2");
  c.dimension = 4;
  const auto enc = make_encoder(c);
  EXPECT_EQ(enc->dimension(), 4);  // the class token of [1, 5, 4], not the 20 values
  const Feature f = enc->encode(strip_image());
  ASSERT_EQ(f.values.size(), 4u);
  // All black after the crop: (0 - mean) / std per channel, R G B, and their sum (the tiny
  // net's float32 mean of 50,176 pixels is off by 1e-3; a crop that kept the strip: +0.19).
  EXPECT_NEAR(f.values[0], -0.485 / 0.229, 3e-3);
  EXPECT_NEAR(f.values[1], -0.456 / 0.224, 3e-3);
  EXPECT_NEAR(f.values[2], -0.406 / 0.225, 3e-3);
  EXPECT_NEAR(f.values[3], -0.485 / 0.229 - 0.456 / 0.224 - 0.406 / 0.225, 6e-3);
}

TEST_F(OnnxDetectorTest, ClipPresetKeepsWhatItsCropKeeps) {
  EncoderConfig c;
  c.type = "onnx";
  c.model_path = path("vit.onnx");
  apply_encoder_preset(c, "clip");
  c.token = "cls";
  const Feature f = make_encoder(c)->encode(strip_image());
  ASSERT_EQ(f.values.size(), 4u);
  const double white = (100.0 * 224.0 / 480.0 - 37.0) / 224.0;  // 9.67 of 224 columns
  EXPECT_NEAR(f.values[0], (white - 0.48145466) / 0.26862954, 0.02);
  EXPECT_GT(f.values[0], -0.48145466 / 0.26862954 + 0.1);  // not all black
}

TEST_F(OnnxDetectorTest, EncoderOfTheWrongShapeIsAClearErrorAtStart) {
  EncoderConfig c;
  c.type = "onnx";
  c.model_path = path("vit.onnx");
  apply_encoder_preset(c, "clip");
  c.dimension = 512;  // CLIP ViT-B/32's embedding; this model gives [1, 5, 4]
  std::string e;
  try {
    make_encoder(c);
  } catch (const InputError& x) {
    e = x.what();
  }
  EXPECT_NE(e.find(c.model_path), std::string::npos) << e;
  EXPECT_NE(e.find("expected output [1, 512]"), std::string::npos) << e;
  c.dimension = 0;
  c.input_width = c.input_height = 256;
  try {
    make_encoder(c);
    FAIL() << "a 256x256 input was accepted by a 224x224 export";
  } catch (const InputError& x) {
    EXPECT_NE(std::string(x.what()).find("fails on a [1, 3, 256, 256] input"), std::string::npos)
        << x.what();
  }
  EXPECT_THROW(apply_encoder_preset(c, "vit"), InputError);
}

TEST_F(OnnxDetectorTest, PresetIsChosenPerFeatureSlotInYaml) {
  const UpdaterConfig u = updater_config_from_yaml(
      "features:\n  dino: {type: onnx, model: " + path("vit.onnx") +
      ", preset: dinov2, dimension: 4}\n  obj: {type: onnx, model: " + path("vit.onnx") +
      ", preset: clip, token: cls, input_width: 224}\n");
  EXPECT_DOUBLE_EQ(u.dino_encoder.crop_fraction, 224.0 / 256.0);
  EXPECT_EQ(u.dino_encoder.token, "cls");
  EXPECT_EQ(u.dino_encoder.dimension, 4);
  EXPECT_DOUBLE_EQ(u.obj_encoder.crop_fraction, 1.0);
  EXPECT_DOUBLE_EQ(u.obj_encoder.mean[0], 0.48145466);
  EXPECT_EQ(u.ctx_encoder.type, "builtin_color");  // untouched slot
  try {
    updater_config_from_yaml("features:\n  dino: {type: onnx, preset: vit}\n");
    FAIL() << "an unknown preset was accepted";
  } catch (const InputError& x) {
    EXPECT_NE(std::string(x.what()).find("features.dino.preset"), std::string::npos) << x.what();
  }
}

}  // namespace
}  // namespace pom
