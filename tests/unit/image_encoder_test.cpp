// Image encoders (Appendix A OBJ / DINO / CTX features, C.1 visual score): the builtin colour,
// texture and appearance descriptors are stable under the small changes between two detections
// of one object and separate different objects (the appearance one, in the C.1 score, objects of
// one shape in different colours); the onnx backend runs a real model file, checked on a tiny
// model this test writes byte by byte.

#include "pom/memory/image_encoder.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include "pom/memory/errors.hpp"
#include "pom/memory/feature.hpp"
#include "pom/memory/visual.hpp"
#include "temp_dir.hpp"

namespace pom {
namespace {

// ---------------------------------------------------------------------------------------------
// Synthetic objects: a textured rectangle on a mildly textured grey background, in a 160×160
// scene; the detection crop is the central 80×80, which the object fills to about 70%.

enum class Pattern { kFlat, kStripes, kChecker, kBlobs };

const char* pattern_name(Pattern p) {
  switch (p) {
    case Pattern::kFlat:
      return "flat";
    case Pattern::kStripes:
      return "stripes";
    case Pattern::kChecker:
      return "checker";
    case Pattern::kBlobs:
      return "blobs";
  }
  return "?";
}

//! Fills `img` with `pattern` in colours a / b (period 10 px, or smoothed noise for blobs).
void paint(cv::Mat& img, Pattern pattern, cv::Scalar a, cv::Scalar b, unsigned seed) {
  img.setTo(a);
  constexpr int kPeriod = 10;
  switch (pattern) {
    case Pattern::kFlat:
      break;
    case Pattern::kStripes:
      for (int x = 0; x < img.cols; x += kPeriod) {
        cv::rectangle(img, cv::Rect(x, 0, kPeriod / 2, img.rows), b, cv::FILLED);
      }
      break;
    case Pattern::kChecker:
      for (int y = 0; y < img.rows; y += kPeriod / 2) {
        for (int x = ((y / (kPeriod / 2)) % 2) * (kPeriod / 2); x < img.cols; x += kPeriod) {
          cv::rectangle(img, cv::Rect(x, y, kPeriod / 2, kPeriod / 2), b, cv::FILLED);
        }
      }
      break;
    case Pattern::kBlobs: {
      cv::Mat noise(img.size(), CV_32F);
      cv::RNG rng(seed);
      rng.fill(noise, cv::RNG::NORMAL, 0, 1);
      cv::GaussianBlur(noise, noise, cv::Size(0, 0), 3.0);
      cv::Mat mask = noise > 0;
      img.setTo(b, mask);
      break;
    }
  }
}

cv::Mat make_scene(cv::Scalar body, cv::Scalar detail, Pattern pattern, unsigned seed = 1) {
  cv::Mat scene(160, 160, CV_8UC3);
  paint(scene, Pattern::kBlobs, cv::Scalar(118, 120, 122), cv::Scalar(100, 102, 104), seed + 100);
  cv::Mat object(66, 70, CV_8UC3);
  paint(object, pattern, body, detail, seed);
  object.copyTo(scene(cv::Rect(45, 47, 70, 66)));
  return scene;
}

const cv::Rect kCrop(40, 40, 80, 80);
constexpr double kPiTest = 3.14159265358979323846;

cv::Mat shifted(const cv::Mat& scene) { return scene(kCrop + cv::Point(3, 2)).clone(); }
cv::Mat scaled(const cv::Mat& crop) {
  cv::Mat out;
  cv::resize(crop, out, cv::Size(), 0.7, 0.7, cv::INTER_AREA);
  return out;
}
cv::Mat darker(const cv::Mat& crop) {
  cv::Mat out;
  crop.convertTo(out, -1, 0.9);
  return out;
}
cv::Mat noisy(const cv::Mat& crop, unsigned seed = 7) {
  cv::Mat noise(crop.size(), CV_32FC3), f;
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::NORMAL, 0, 5.0);
  crop.convertTo(f, CV_32FC3);
  cv::Mat out;
  cv::Mat(f + noise).convertTo(out, CV_8UC3);
  return out;
}

struct Perturbed {
  const char* what;
  cv::Mat image;
};

std::vector<Perturbed> perturbations(const cv::Mat& scene) {
  const cv::Mat crop = scene(kCrop).clone();
  return {{"shift(3,2)", shifted(scene)},
          {"resize x0.7", scaled(crop)},
          {"brightness x0.9", darker(crop)},
          {"noise sigma 5", noisy(crop)}};
}

struct Colours {
  const char* name;
  cv::Scalar body, detail;  // BGR
};

// Clearly different colours; the detail (stripes) is a darker shade of the body.
const std::vector<Colours> kColours = {
    {"red", {40, 40, 210}, {25, 25, 130}},     {"green", {50, 170, 40}, {30, 100, 25}},
    {"blue", {200, 80, 30}, {120, 50, 20}},    {"yellow", {40, 210, 220}, {25, 130, 140}},
    {"purple", {160, 50, 130}, {100, 30, 80}}, {"white", {235, 235, 235}, {180, 180, 180}},
};

std::unique_ptr<ImageEncoder> builtin(const std::string& type) {
  EncoderConfig c;
  c.type = type;
  return make_encoder(c);
}

// ---------------------------------------------------------------------------------------------
// Registry, names, errors

TEST(ImageEncoderRegistry, ListsTheFourBackends) {
  EXPECT_EQ(encoder_types(), (std::vector<std::string>{"builtin_color", "builtin_texture",
                                                       "builtin_appearance", "onnx"}));
}

TEST(ImageEncoderRegistry, UnknownTypeNamesTheKnownOnes) {
  EncoderConfig c;
  c.type = "clip_magic";
  try {
    make_encoder(c);
    FAIL() << "no exception";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("clip_magic"), std::string::npos) << msg;
    for (const std::string& t : encoder_types()) EXPECT_NE(msg.find(t), std::string::npos) << msg;
  }
}

TEST(ImageEncoderBuiltin, StampsModelNameAndDimensionOnEveryFeature) {
  const cv::Mat scene = make_scene(kColours[0].body, kColours[0].detail, Pattern::kStripes);
  const std::vector<std::pair<std::string, std::string>> expected = {
      {"builtin_color", "builtin_color_v1"},
      {"builtin_texture", "builtin_texture_v1"},
      {"builtin_appearance", "builtin_appearance_v1"}};
  for (const auto& [type, model] : expected) {
    auto enc = builtin(type);
    EXPECT_EQ(enc->model_name(), model);
    for (const cv::Mat& img : {scene, scene(kCrop).clone(), scaled(scene(kCrop))}) {
      const Feature f = enc->encode(img);
      EXPECT_EQ(f.model, model);
      ASSERT_EQ(int(f.values.size()), enc->dimension());
      double n2 = 0;
      for (float v : f.values) {
        ASSERT_TRUE(std::isfinite(v));
        n2 += double(v) * v;
      }
      EXPECT_NEAR(n2, 1.0, 1e-5) << model;  // L2-normalised
      EXPECT_EQ(enc->encode(img), f) << model << ": deterministic";
    }
  }
  EXPECT_EQ(builtin("builtin_color")->dimension(), 560);
  EXPECT_EQ(builtin("builtin_texture")->dimension(), 179);
  EXPECT_EQ(builtin("builtin_appearance")->dimension(), 8 * 15 * 15 + 179);
}

TEST(ImageEncoderBuiltin, ColourAndTextureFeaturesCannotBeCompared) {
  const cv::Mat crop = make_scene(kColours[1].body, kColours[1].detail, Pattern::kChecker)(kCrop);
  const Feature colour = builtin("builtin_color")->encode(crop);
  const Feature texture = builtin("builtin_texture")->encode(crop);
  const Feature appearance = builtin("builtin_appearance")->encode(crop);
  EXPECT_THROW(cosine(colour, texture), FeatureModelMismatch);
  EXPECT_THROW(cosine(texture, appearance), FeatureModelMismatch);
  Feature blended = colour;
  EXPECT_THROW(blend_into(blended, texture, 0.2), FeatureModelMismatch);
}

TEST(ImageEncoderBuiltin, RejectsEmptyAndNonBgr8Images) {
  for (const std::string type : {"builtin_color", "builtin_texture", "builtin_appearance"}) {
    auto enc = builtin(type);
    EXPECT_THROW(enc->encode(cv::Mat()), InputError) << type;
    EXPECT_THROW(enc->encode(cv::Mat(8, 8, CV_32FC3, cv::Scalar::all(0.5))), InputError) << type;
    EXPECT_THROW(enc->encode(cv::Mat(8, 8, CV_8UC1, cv::Scalar(7))), InputError) << type;
    try {
      enc->encode(cv::Mat(8, 8, CV_32FC3));
      ADD_FAILURE() << type << ": no exception for CV_32FC3";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("CV_32FC3"), std::string::npos) << e.what();
    }
  }
}

TEST(ImageEncoderBuiltin, TinyAndThinImagesGiveFiniteFeatures) {
  for (const std::string type : {"builtin_color", "builtin_texture", "builtin_appearance"}) {
    auto enc = builtin(type);
    for (const cv::Size s : {cv::Size(1, 1), cv::Size(1, 40), cv::Size(3, 2), cv::Size(500, 4)}) {
      const Feature f = enc->encode(cv::Mat(s, CV_8UC3, cv::Scalar(30, 90, 200)));
      ASSERT_EQ(int(f.values.size()), enc->dimension());
      for (float v : f.values) ASSERT_TRUE(std::isfinite(v)) << type << " " << s;
    }
  }
}

// ---------------------------------------------------------------------------------------------
// builtin_color: same object ≥ 0.9, clearly different colours ≤ 0.5

//! Every colour × pattern object against each perturbation of its crop: asserts `floor`,
//! prints the worst cosine per perturbation, and (not asserted) all four changes at once.
void expect_stable(const std::string& type, double floor) {
  auto enc = builtin(type);
  std::map<std::string, double> worst;
  double worst_combined = 1;
  for (const Colours& c : kColours) {
    for (Pattern p : {Pattern::kFlat, Pattern::kStripes, Pattern::kChecker, Pattern::kBlobs}) {
      const cv::Mat scene = make_scene(c.body, c.detail, p);
      const Feature base = enc->encode(scene(kCrop));
      for (const Perturbed& q : perturbations(scene)) {
        const double cs = cosine(base, enc->encode(q.image));
        worst.try_emplace(q.what, 1.0);
        worst[q.what] = std::min(worst[q.what], cs);
        EXPECT_GE(cs, floor) << type << ": " << c.name << " " << pattern_name(p) << " " << q.what;
      }
      const cv::Mat all = noisy(darker(scaled(shifted(scene))));
      worst_combined = std::min(worst_combined, cosine(base, enc->encode(all)));
    }
  }
  for (const auto& [what, cs] : worst) {
    std::printf("%s: worst same-object cosine, %-15s %.3f\n", type.c_str(), what.c_str(), cs);
  }
  std::printf("%s: worst same-object cosine, all four at once %.3f (not asserted)\n", type.c_str(),
              worst_combined);
}

TEST(ImageEncoderBuiltin, ColourIsStableUnderSmallChanges) { expect_stable("builtin_color", 0.9); }

TEST(ImageEncoderBuiltin, ColourSeparatesDifferentColours) {
  auto enc = builtin("builtin_color");
  std::vector<Feature> f;
  for (const Colours& c : kColours)
    f.push_back(enc->encode(make_scene(c.body, c.detail, Pattern::kStripes)(kCrop)));
  double highest = -1;
  for (std::size_t i = 0; i < f.size(); ++i) {
    for (std::size_t j = i + 1; j < f.size(); ++j) {
      const double cs = cosine(f[i], f[j]);
      std::printf("builtin_color: %-6s vs %-6s %.3f\n", kColours[i].name, kColours[j].name, cs);
      highest = std::max(highest, cs);
      EXPECT_LE(cs, 0.5) << kColours[i].name << " vs " << kColours[j].name;
    }
  }
  RecordProperty("highest_different_colour_cosine", std::to_string(highest));
}

TEST(ImageEncoderBuiltin, ColourIgnoresTextureOfOneColourScheme) {
  // Same colours, different texture: the CLIP stand-in should still call them alike.
  auto enc = builtin("builtin_color");
  const Colours& c = kColours[2];
  const double cs = cosine(enc->encode(make_scene(c.body, c.detail, Pattern::kStripes)(kCrop)),
                           enc->encode(make_scene(c.body, c.detail, Pattern::kChecker)(kCrop)));
  std::printf("builtin_color: blue stripes vs blue checker %.3f\n", cs);
  EXPECT_GE(cs, 0.9);
}

// ---------------------------------------------------------------------------------------------
// builtin_texture: same object ≥ 0.85, stripes / checkerboard / flat ≤ 0.5

TEST(ImageEncoderBuiltin, TextureIsStableUnderSmallChanges) {
  expect_stable("builtin_texture", 0.85);
}

TEST(ImageEncoderBuiltin, TextureSeparatesStripesCheckerboardAndFlat) {
  // Texture patches that fill the crop (a surface seen up close), same two colours.
  auto enc = builtin("builtin_texture");
  const cv::Scalar a(60, 90, 140), b(170, 200, 230);
  const std::vector<Pattern> patterns = {Pattern::kStripes, Pattern::kChecker, Pattern::kFlat};
  std::vector<Feature> f;
  for (Pattern p : patterns) {
    cv::Mat patch(80, 80, CV_8UC3);
    paint(patch, p, a, b, 3);
    if (p == Pattern::kFlat) patch.setTo((a + b) * 0.5);
    f.push_back(enc->encode(noisy(patch, 11)));
  }
  for (std::size_t i = 0; i < f.size(); ++i) {
    for (std::size_t j = i + 1; j < f.size(); ++j) {
      const double cs = cosine(f[i], f[j]);
      std::printf("builtin_texture: %-7s vs %-7s %.3f\n", pattern_name(patterns[i]),
                  pattern_name(patterns[j]), cs);
      EXPECT_LE(cs, 0.5) << pattern_name(patterns[i]) << " vs " << pattern_name(patterns[j]);
    }
  }
  // The same textures as objects on a background share the object's outline; report only.
  const std::vector<Pattern> objects = {Pattern::kStripes, Pattern::kChecker, Pattern::kFlat,
                                        Pattern::kBlobs};
  std::vector<Feature> g;
  for (Pattern p : objects) g.push_back(enc->encode(make_scene(a, b, p)(kCrop)));
  for (std::size_t i = 0; i < g.size(); ++i) {
    for (std::size_t j = i + 1; j < g.size(); ++j) {
      std::printf("builtin_texture: object %-7s vs %-7s %.3f\n", pattern_name(objects[i]),
                  pattern_name(objects[j]), cosine(g[i], g[j]));
    }
  }
}

// ---------------------------------------------------------------------------------------------
// builtin_appearance, the DINO slot's default: the C.1 visual score with builtin_color in the
// OBJ slot keeps a perturbed view of one object at >= kSameObjectFloor and puts two objects of
// one shape in different colours below the dynamic re-ID gate 0.45.

//! The C.1 score of two crops, OBJ = builtin_color and DINO = builtin_appearance.
class AppearanceScore {
 public:
  double operator()(const cv::Mat& a, const cv::Mat& b) const {
    return visual_similarity(obj_->encode(a), dino_->encode(a), obj_->encode(b), dino_->encode(b));
  }

 private:
  std::unique_ptr<ImageEncoder> obj_ = builtin("builtin_color");
  std::unique_ptr<ImageEncoder> dino_ = builtin("builtin_appearance");
};

//! A mug seen from the side, centred in a 160×160 scene on the textured grey background: a
//! body shaded like a lit cylinder (brightness 0.75 at the left edge to 1.05 right of the
//! middle, 0.7 at the right edge), a band of 0.7× the body colour across its middle and a
//! handle on the right. `box` gets the mug's bounding box, the detection crop.
cv::Mat make_mug_scene(cv::Scalar body, cv::Rect& box, unsigned seed = 1) {
  cv::Mat scene(160, 160, CV_8UC3);
  paint(scene, Pattern::kBlobs, cv::Scalar(118, 120, 122), cv::Scalar(100, 102, 104), seed + 100);
  const cv::Rect body_rect(52, 48, 46, 64);
  for (int x = body_rect.x; x < body_rect.x + body_rect.width; ++x) {
    const double u = (x + 0.5 - body_rect.x) / body_rect.width;  // 0..1 across the body
    const double shade = 0.7 + 0.35 * std::sin(kPiTest * std::pow(u, 0.8));
    for (int y = body_rect.y; y < body_rect.y + body_rect.height; ++y) {
      const bool band = y >= body_rect.y + 26 && y < body_rect.y + 38;
      const double f = shade * (band ? 0.7 : 1.0);
      scene.at<cv::Vec3b>(y, x) =
          cv::Vec3b(cv::saturate_cast<uchar>(body[0] * f), cv::saturate_cast<uchar>(body[1] * f),
                    cv::saturate_cast<uchar>(body[2] * f));
    }
  }
  cv::ellipse(scene, cv::Point(98, 78), cv::Size(12, 16), 0, -90, 90, body * 0.8, 5);
  box = cv::Rect(body_rect.x, body_rect.y, 98 + 12 + 3 - body_rect.x, body_rect.height);
  return scene;
}

struct NamedCrop {
  std::string what;
  cv::Mat image;
};

//! The changes between two detections of one object: brightness ×0.9, noise σ = 5 grey levels,
//! 3-px shifts of the box, the object at 0.8× the size.
std::vector<NamedCrop> appearance_perturbations(const cv::Mat& scene, const cv::Rect& box) {
  const cv::Mat crop = scene(box).clone();
  cv::Mat small;
  cv::resize(crop, small, cv::Size(), 0.8, 0.8, cv::INTER_AREA);
  return {{"brightness x0.9", darker(crop)},
          {"noise sigma 5", noisy(crop)},
          {"shift (3,0)", scene(box + cv::Point(3, 0)).clone()},
          {"shift (0,3)", scene(box + cv::Point(0, 3)).clone()},
          {"shift (-3,-3)", scene(box + cv::Point(-3, -3)).clone()},
          {"scale 0.8", small}};
}

struct AppearanceColour {
  const char* name;
  cv::Scalar bgr;
};

const std::vector<AppearanceColour> kAppearanceColours = {
    {"red", {40, 40, 200}},     {"blue", {190, 90, 30}},    {"orange", {30, 130, 240}},
    {"white", {235, 235, 235}}, {"yellow", {50, 210, 225}}, {"grey", {140, 140, 140}},
    {"black", {35, 35, 35}},    {"green", {50, 170, 40}},
};

const AppearanceColour& appearance_colour(const std::string& name) {
  for (const AppearanceColour& c : kAppearanceColours) {
    if (name == c.name) return c;
  }
  throw std::logic_error("no colour " + name);
}

//! One object shape of the tests: the mug, or make_scene's patterned box (detail colour 0.6× the
//! body); `box` gets the detection crop.
struct Shape {
  std::string name;
  std::function<cv::Mat(cv::Scalar, cv::Rect&)> scene;
};

const std::vector<Shape>& appearance_shapes() {
  static const std::vector<Shape> shapes = {
      {"mug", [](cv::Scalar c, cv::Rect& box) { return make_mug_scene(c, box); }},
      {"box flat",
       [](cv::Scalar c, cv::Rect& box) {
         box = kCrop;
         return make_scene(c, c * 0.6, Pattern::kFlat);
       }},
      {"box stripes",
       [](cv::Scalar c, cv::Rect& box) {
         box = kCrop;
         return make_scene(c, c * 0.6, Pattern::kStripes);
       }},
      {"box checker",
       [](cv::Scalar c, cv::Rect& box) {
         box = kCrop;
         return make_scene(c, c * 0.6, Pattern::kChecker);
       }},
  };
  return shapes;
}

// Measured: the lowest same-object score is 0.83 (brightness ×0.9 of the yellow box), the other
// changes stay at >= 0.89; different colours reach at most 0.40 (grey vs black striped box,
// brightness ×0.9). builtin_texture in the DINO slot gives 0.81 for the red vs the blue mug.
constexpr double kSameObjectFloor = 0.7;
constexpr double kReidGate = 0.45;  // ReidConfig::visual_gate, C.3 visual_threshold

TEST(ImageEncoderAppearance, SameObjectKeepsTheVisualScoreUnderSmallChanges) {
  const AppearanceScore score;
  std::map<std::string, std::pair<double, std::string>> worst;  // per change: score, object
  for (const AppearanceColour& c : kAppearanceColours) {
    for (const Shape& shape : appearance_shapes()) {
      cv::Rect box;
      const cv::Mat scene = shape.scene(c.bgr, box);
      const cv::Mat crop = scene(box).clone();
      for (const NamedCrop& q : appearance_perturbations(scene, box)) {
        const double s = score(crop, q.image);
        auto& w = worst.try_emplace(q.what, 1.0, "").first->second;
        if (s < w.first) w = {s, std::string(c.name) + " " + shape.name};
        EXPECT_GE(s, kSameObjectFloor) << c.name << " " << shape.name << " " << q.what;
      }
    }
  }
  for (const auto& [what, w] : worst) {
    std::printf("builtin_appearance: worst same-object visual score, %-15s %.3f (%s)\n",
                what.c_str(), w.first, w.second.c_str());
  }
}

TEST(ImageEncoderAppearance, SameShapeInDifferentColoursStaysBelowTheReidGate) {
  const AppearanceScore score;
  const std::vector<std::pair<std::string, std::string>> pairs = {
      {"red", "blue"}, {"red", "orange"}, {"white", "yellow"}, {"grey", "black"}};
  for (const auto& [a, b] : pairs) {
    double highest = -1;
    std::string where;
    for (const Shape& shape : appearance_shapes()) {
      cv::Rect box_a, box_b;
      const cv::Mat scene_a = shape.scene(appearance_colour(a).bgr, box_a);
      const cv::Mat scene_b = shape.scene(appearance_colour(b).bgr, box_b);
      const cv::Mat crop_b = scene_b(box_b).clone();
      // The plain crops, and each perturbed view of the first against the second.
      std::vector<NamedCrop> views = appearance_perturbations(scene_a, box_a);
      views.insert(views.begin(), {"as is", scene_a(box_a).clone()});
      for (const NamedCrop& v : views) {
        const double s = score(v.image, crop_b);
        if (s > highest) {
          highest = s;
          where = shape.name + ", " + v.what;
        }
        EXPECT_LT(s, kReidGate) << a << " vs " << b << ", " << shape.name << ", " << v.what;
      }
    }
    std::printf("builtin_appearance: %-6s vs %-6s highest visual score %.3f (%s)\n", a.c_str(),
                b.c_str(), highest, where.c_str());
  }
}

// Real images: the cabinet of the TUM fr3/cabinet keyframes (one YOLOv2 box per frame), as the
// camera circles it. Its crop in the next keyframe must look more like it than the scene beside
// it in the same frame does. Skipped when the shared data folder is absent.
TEST(ImageEncoderBuiltin, RealCabinetCropsResembleEachOtherMoreThanTheirSurroundings) {
  const std::string dir = std::string(POM_SHARED_DATA_DIR) + "/tum_fr3_cabinet_kf58_bbox";
  if (!std::filesystem::is_directory(dir)) GTEST_SKIP() << dir << " is absent";
  std::vector<cv::Mat> crops, beside;
  for (int i = 0;; ++i) {
    char stem[16];
    std::snprintf(stem, sizeof stem, "%04d", i);
    const std::string image = dir + "/raw_imgs/" + stem + "_rgb_raw.jpg";
    if (!std::filesystem::exists(image)) break;
    const cv::Mat frame = cv::imread(image, cv::IMREAD_COLOR);
    std::ifstream box_file(dir + "/bbox_2d_yolov2/" + stem + "_yolo2_0.15.txt");
    double x, y, w, h;
    if (frame.empty() || !(box_file >> x >> y >> w >> h)) break;
    const cv::Rect frame_rect(0, 0, frame.cols, frame.rows);
    const cv::Rect box = cv::Rect(int(x), int(y), int(w), int(h)) & frame_rect;
    // The wider of the strips left and right of the box, cut to the box's size.
    const int left = box.x, right = frame.cols - box.x - box.width;
    const int bw = std::min(box.width, std::max(left, right));
    const cv::Rect side = left >= right ? cv::Rect(left - bw, box.y, bw, box.height)
                                        : cv::Rect(box.x + box.width, box.y, bw, box.height);
    crops.push_back(frame(box).clone());
    beside.push_back(frame(side & frame_rect).clone());
  }
  ASSERT_GE(crops.size(), 50u) << "could not read the keyframes in " << dir;
  auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  for (const std::string type : {"builtin_color", "builtin_texture", "builtin_appearance"}) {
    auto enc = builtin(type);
    std::vector<Feature> f, g;
    for (std::size_t i = 0; i < crops.size(); ++i) {
      f.push_back(enc->encode(crops[i]));
      g.push_back(enc->encode(beside[i]));
    }
    std::vector<double> next, surroundings;
    for (std::size_t i = 0; i + 1 < f.size(); ++i) next.push_back(cosine(f[i], f[i + 1]));
    for (std::size_t i = 0; i < f.size(); ++i) surroundings.push_back(cosine(f[i], g[i]));
    const double m_next = median(next), m_side = median(surroundings);
    std::printf("%s: cabinet vs next keyframe median %.3f, vs its surroundings median %.3f\n",
                type.c_str(), m_next, m_side);
    EXPECT_GT(m_next, m_side + 0.1) << type;
  }
}

TEST(ImageEncoderBuiltin, EncodeTimes) {
  // Reported, not asserted: the machine is shared.
  const cv::Mat scene = make_scene(kColours[3].body, kColours[3].detail, Pattern::kBlobs);
  const cv::Mat crop = scene(kCrop).clone();
  cv::Mat frame;
  cv::resize(scene, frame, cv::Size(640, 480), 0, 0, cv::INTER_LINEAR);
  for (const std::string type : {"builtin_color", "builtin_texture", "builtin_appearance"}) {
    auto enc = builtin(type);
    for (const auto& [what, img, reps] :
         {std::tuple<const char*, cv::Mat, int>{"80x80 crop", crop, 2000},
          std::tuple<const char*, cv::Mat, int>{"640x480 frame", frame, 300}}) {
      enc->encode(img);  // warm-up
      const auto t0 = std::chrono::steady_clock::now();
      for (int i = 0; i < reps; ++i) enc->encode(img);
      const double us =
          std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count() /
          reps;
      std::printf("%s: %s %.1f us per encode\n", type.c_str(), what, us);
      RecordProperty(type + " " + what + " us", std::to_string(us));
    }
  }
}

// ---------------------------------------------------------------------------------------------
// onnx: a tiny model built here byte by byte (protobuf wire format), no python or downloads.

//! Minimal protobuf writer: varint and length-delimited fields, all this model needs (floats go
//! in TensorProto.raw_data, little endian like the host).
class Proto {
 public:
  Proto& varint(int field, std::uint64_t v) {
    key(field, 0);
    put_varint(v);
    return *this;
  }
  Proto& bytes(int field, const std::string& b) {
    key(field, 2);
    put_varint(b.size());
    buf_ += b;
    return *this;
  }
  Proto& message(int field, const Proto& m) { return bytes(field, m.buf_); }
  const std::string& str() const { return buf_; }

 private:
  void key(int field, int wire) { put_varint((std::uint64_t(field) << 3) | wire); }
  void put_varint(std::uint64_t v) {
    while (v >= 0x80) {
      buf_ += char((v & 0x7f) | 0x80);
      v >>= 7;
    }
    buf_ += char(v);
  }
  std::string buf_;
};

// Field numbers from onnx.proto.
constexpr int kFloat = 1;  // TensorProto.DataType.FLOAT
constexpr int kAttrInt = 2;

Proto float_tensor(const std::string& name, const std::vector<std::int64_t>& dims,
                   const std::vector<float>& data) {
  Proto t;
  for (std::int64_t d : dims) t.varint(1, std::uint64_t(d));  // dims
  t.varint(2, kFloat);                                        // data_type
  t.bytes(8, name);                                           // name
  std::string raw(data.size() * sizeof(float), '\0');         // raw_data, little endian
  std::memcpy(raw.data(), data.data(), raw.size());
  t.bytes(9, raw);
  return t;
}

Proto value_info(const std::string& name, const std::vector<std::int64_t>& dims) {
  Proto shape;
  for (std::int64_t d : dims) shape.message(1, Proto().varint(1, std::uint64_t(d)));  // dim_value
  Proto tensor_type;
  tensor_type.varint(1, kFloat).message(2, shape);  // elem_type, shape
  return Proto().bytes(1, name).message(2, Proto().message(1, tensor_type));
}

Proto node(const std::string& op, const std::vector<std::string>& in, const std::string& out,
           const std::vector<std::pair<std::string, std::int64_t>>& int_attrs = {}) {
  Proto n;
  for (const std::string& i : in) n.bytes(1, i);
  n.bytes(2, out).bytes(3, op + "_" + out).bytes(4, op);
  for (const auto& [name, value] : int_attrs) {
    n.message(5, Proto().bytes(1, name).varint(3, std::uint64_t(value)).varint(20, kAttrInt));
  }
  return n;
}

constexpr int kSide = 16;  // model input kSide × kSide
// Gemm weights W [4×3] (transB = 1, like torch.nn.Linear) and bias B [4].
const std::vector<float> kW = {0.5f,  -1.0f, 2.0f, 1.5f, 0.25f, -0.75f,
                               -2.0f, 0.5f,  1.0f, 0.1f, 0.2f,  0.3f};
const std::vector<float> kB = {0.1f, -0.2f, 0.3f, 1.0f};

//! input [1,3,16,16] -> GlobalAveragePool -> Flatten -> Gemm(W, B, transB=1) -> output [1,4].
std::string tiny_model_bytes() {
  Proto graph;
  graph.message(1, node("GlobalAveragePool", {"input"}, "pooled"))
      .message(1, node("Flatten", {"pooled"}, "flat", {{"axis", 1}}))
      .message(1, node("Gemm", {"flat", "W", "B"}, "output", {{"transB", 1}}))
      .bytes(2, "tiny_linear")
      .message(5, float_tensor("W", {4, 3}, kW))
      .message(5, float_tensor("B", {4}, kB))
      .message(11, value_info("input", {1, 3, kSide, kSide}))
      .message(12, value_info("output", {1, 4}));
  Proto model;
  model
      .varint(1, 7)                                     // ir_version
      .bytes(2, "pom_test")                             // producer_name
      .message(7, graph)                                // graph
      .message(8, Proto().bytes(1, "").varint(2, 13));  // opset_import {domain "", version 13}
  return model.str();
}

class OnnxEncoderTest : public ::testing::Test {
 protected:
  void SetUp() override { model_ = write("tiny_linear.onnx", tiny_model_bytes()); }

  std::string write(const std::string& name, const std::string& bytes) {
    const std::filesystem::path p = dir_ / name;
    std::ofstream(p, std::ios::binary) << bytes;
    return p.string();
  }

  EncoderConfig config() const {
    EncoderConfig c;
    c.type = "onnx";
    c.model_path = model_;
    c.input_width = c.input_height = kSide;
    return c;
  }

  //! W · ((rgb / 255 − mean) / std) + B for a solid colour, mean / std in R, G, B order.
  static std::vector<double> expected(const EncoderConfig& c, cv::Vec3b bgr) {
    const double rgb[3] = {bgr[2] / 255.0, bgr[1] / 255.0, bgr[0] / 255.0};
    double x[3];
    for (int i = 0; i < 3; ++i) {
      const double v = (rgb[i] - c.mean[i]) / c.stddev[i];
      x[c.swap_rb ? i : 2 - i] = v;  // the model sees channel 0 = R when swap_rb, B if not
    }
    std::vector<double> y(4);
    for (int o = 0; o < 4; ++o) {
      y[o] = kB[o];
      for (int i = 0; i < 3; ++i) y[o] += kW[o * 3 + i] * x[i];
    }
    return y;
  }

  test::TempDir tmp_{"image_encoder"};
  std::filesystem::path dir_ = tmp_.path;
  std::string model_;
};

TEST_F(OnnxEncoderTest, TinyModelComputesTheLinearMapOfNormalisedChannelMeans) {
  auto enc = make_encoder(config());
  EXPECT_EQ(enc->model_name(), "onnx:tiny_linear");
  EXPECT_EQ(enc->dimension(), 4);
  const cv::Vec3b colour(30, 120, 200);  // BGR
  for (const cv::Size s : {cv::Size(kSide, kSide), cv::Size(50, 37), cv::Size(7, 9)}) {
    const Feature f = enc->encode(cv::Mat(s, CV_8UC3, cv::Scalar(colour)));
    EXPECT_EQ(f.model, "onnx:tiny_linear");
    ASSERT_EQ(f.values.size(), 4u);
    const std::vector<double> want = expected(config(), colour);
    for (int o = 0; o < 4; ++o) EXPECT_NEAR(f.values[o], want[o], 1e-4) << "output " << o << s;
  }
}

TEST_F(OnnxEncoderTest, BgrInputNameOverrideAndNamedOutput) {
  EncoderConfig c = config();
  c.swap_rb = false;
  c.name = "my_model";
  c.output = "output";
  c.mean = {0.5, 0.4, 0.3};
  c.stddev = {0.2, 0.25, 0.3};
  auto enc = make_encoder(c);
  EXPECT_EQ(enc->model_name(), "onnx:my_model");
  const cv::Vec3b colour(250, 10, 90);
  const Feature f = enc->encode(cv::Mat(20, 20, CV_8UC3, cv::Scalar(colour)));
  EXPECT_EQ(f.model, "onnx:my_model");
  const std::vector<double> want = expected(c, colour);
  for (int o = 0; o < 4; ++o) EXPECT_NEAR(f.values[o], want[o], 1e-4) << "output " << o;
}

TEST_F(OnnxEncoderTest, ResizesTheShorterSideThenCentreCrops) {
  // A 3:1 image of three vertical bands: the centre crop sees only the middle band.
  auto enc = make_encoder(config());
  const cv::Vec3b left(255, 0, 0), middle(10, 200, 60), right(0, 0, 255);
  for (int scale : {1, 2}) {
    cv::Mat img(kSide * scale, 3 * kSide * scale, CV_8UC3);
    img.colRange(0, kSide * scale).setTo(cv::Scalar(left));
    img.colRange(kSide * scale, 2 * kSide * scale).setTo(cv::Scalar(middle));
    img.colRange(2 * kSide * scale, 3 * kSide * scale).setTo(cv::Scalar(right));
    const Feature f = enc->encode(img);
    const std::vector<double> want = expected(config(), middle);
    for (int o = 0; o < 4; ++o) EXPECT_NEAR(f.values[o], want[o], 1e-4) << "scale " << scale;
  }
  // DINOv2-style crop_fraction 0.5 on a 2×2-tile image: the crop sees the central half only.
  EncoderConfig c = config();
  c.crop_fraction = 0.5;
  auto dino_like = make_encoder(c);
  cv::Mat img(4 * kSide, 4 * kSide, CV_8UC3, cv::Scalar(0, 0, 0));
  img(cv::Rect(kSide, kSide, 2 * kSide, 2 * kSide)).setTo(cv::Scalar(middle));
  const Feature f = dino_like->encode(img);
  const std::vector<double> want = expected(c, middle);
  for (int o = 0; o < 4; ++o) EXPECT_NEAR(f.values[o], want[o], 1e-4) << "crop_fraction 0.5";
}

TEST_F(OnnxEncoderTest, MissingAndGarbageFilesNameThePath) {
  EncoderConfig c = config();
  c.model_path = (dir_ / "no_such_model.onnx").string();
  try {
    make_encoder(c);
    FAIL() << "no exception for a missing file";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(c.model_path), std::string::npos) << e.what();
  }
  c.model_path = write("garbage.onnx", std::string("this is not a protobuf ") + "\x01\x02\xff\xfe");
  try {
    make_encoder(c);
    FAIL() << "no exception for a garbage file";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(c.model_path), std::string::npos) << e.what();
    std::printf("garbage model: %s\n", e.what());
  }
}

TEST_F(OnnxEncoderTest, BadConfigIsRejectedNamingTheKey) {
  const std::vector<std::pair<std::string, std::function<void(EncoderConfig&)>>> cases = {
      {"model_path", [](EncoderConfig& c) { c.model_path.clear(); }},
      {"stddev",
       [](EncoderConfig& c) {
         c.stddev = {0.2, 0.0, 0.2};
       }},
      {"mean",
       [](EncoderConfig& c) {
         c.mean = {0.5, 0.5};
       }},
      {"input_width", [](EncoderConfig& c) { c.input_width = 0; }},
      {"crop_fraction", [](EncoderConfig& c) { c.crop_fraction = 1.5; }},
  };
  for (const auto& [key, mutate] : cases) {
    EncoderConfig c = config();
    mutate(c);
    try {
      make_encoder(c);
      ADD_FAILURE() << key << ": no exception";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  }
  EncoderConfig c = config();
  c.output = "no_such_layer";
  EXPECT_THROW(make_encoder(c), InputError);
}

TEST_F(OnnxEncoderTest, RejectsEmptyAndNonBgr8Images) {
  auto enc = make_encoder(config());
  EXPECT_THROW(enc->encode(cv::Mat()), InputError);
  EXPECT_THROW(enc->encode(cv::Mat(8, 8, CV_32FC3, cv::Scalar::all(0.5))), InputError);
}

}  // namespace
}  // namespace pom
