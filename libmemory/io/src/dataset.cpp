#include "pom/io/dataset.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/core/check.hpp>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <sstream>

#include "pom/io/image_header.hpp"
#include "pom/memory/errors.hpp"
#include "pom/memory/limits.hpp"

namespace pom {
namespace {

namespace fs = std::filesystem;

// TUM's published intrinsics (https://cvg.cit.tum.de/data/datasets/rgbd-dataset/file_formats).
// fr1 uses the ROS default TUM recommends for the registered depth (the fr1 colour camera is
// distorted; the depth was registered with these values).
constexpr double kTumDepthScale = 5000.0;
constexpr int kTumWidth = 640, kTumHeight = 480;
struct TumPreset {
  const char* short_name;
  const char* long_name;
  double fx, fy, cx, cy;
};
constexpr TumPreset kTumPresets[] = {
    {"fr1", "freiburg1", 525.0, 525.0, 319.5, 239.5},
    {"fr2", "freiburg2", 520.9, 521.0, 325.1, 249.7},
    {"fr3", "freiburg3", 535.4, 539.2, 320.1, 247.6},
};
// The keyframe layout's detector boxes: one file per keyframe, class implied by the source repo.
constexpr const char* kKeyframeBoxDir = "bbox_2d_yolov2";
constexpr const char* kKeyframeBoxSuffix = "_yolo2_0.15.txt";
constexpr const char* kKeyframeCategory = "cabinet";

[[noreturn]] void fail(const std::string& file, int line, const std::string& what) {
  throw InputError(line > 0 ? file + ":" + std::to_string(line) + ": " + what : file + ": " + what);
}

struct Row {
  int line = 0;  //!< 1-based line number in the file
  std::vector<std::string> cols;
};

//! Whitespace-separated table; skips blank lines and '#' comments.
std::vector<Row> read_table(const std::string& path) {
  if (!fs::is_regular_file(path)) fail(path, 0, "file is missing");
  std::ifstream in(path);
  if (!in) fail(path, 0, "cannot be opened");
  std::vector<Row> rows;
  std::string text;
  int n = 0;
  while (std::getline(in, text)) {
    ++n;
    const auto first = text.find_first_not_of(" \t\r");
    if (first == std::string::npos || text[first] == '#') continue;
    Row r;
    r.line = n;
    std::istringstream ss(text);
    std::string tok;
    while (ss >> tok) r.cols.push_back(tok);
    rows.push_back(std::move(r));
  }
  return rows;
}

void expect_cols(const std::string& file, const Row& r, std::size_t n, const char* format) {
  if (r.cols.size() != n) {
    fail(file, r.line,
         "expected " + std::to_string(n) + " columns (" + format + "), got " +
             std::to_string(r.cols.size()));
  }
}

double parse_double(const std::string& file, int line, const std::string& s, const char* field) {
  const char* b = s.c_str();
  char* e = nullptr;
  const double v = std::strtod(b, &e);
  if (e == b || *e != '\0') fail(file, line, std::string(field) + " '" + s + "' is not a number");
  if (!std::isfinite(v)) fail(file, line, std::string(field) + " '" + s + "' is not finite");
  return v;
}

long long parse_int(const std::string& file, int line, const std::string& s, const char* field) {
  const char* b = s.c_str();
  char* e = nullptr;
  const long long v = std::strtoll(b, &e, 10);
  if (e == b || *e != '\0') {
    fail(file, line, std::string(field) + " '" + s + "' is not an integer");
  }
  return v;
}

//! Decimal seconds → ns, exactly for "digits[.digits]" (a double has only ~16 significant
//! digits, not enough for 1305031229.528748123); other spellings (1.3e9) go through strtod.
StampNs parse_stamp(const std::string& file, int line, const std::string& s) {
  const auto dot = s.find('.');
  const std::string ip = s.substr(0, dot);
  const std::string fp = dot == std::string::npos ? "" : s.substr(dot + 1);
  auto all_digits = [](const std::string& x) {
    return std::all_of(x.begin(), x.end(), [](char c) { return std::isdigit((unsigned char)c); });
  };
  if (!ip.empty() && ip.size() <= 10 && all_digits(ip) && all_digits(fp)) {
    StampNs ns = std::stoll(ip) * 1'000'000'000LL;
    std::string frac = fp.substr(0, 9);
    frac.resize(9, '0');
    ns += std::stoll(frac);
    if (fp.size() > 9 && fp[9] >= '5') ++ns;  // round the sub-nanosecond digits
    return ns;
  }
  const double v = parse_double(file, line, s, "timestamp");
  if (v < 0 || v > 9.2e9) fail(file, line, "timestamp '" + s + "' is out of range");
  return StampNs(std::llround(v * 1e9));
}

//! "file:line: ", the start of a message about that line.
std::string at_line(const std::string& file, int line) {
  return file + ":" + std::to_string(line) + ": ";
}

struct PoseSample {
  StampNs stamp = 0;
  Pose pose;
  int line = 0;
  //! Why the pose is refused (a quaternion that is not unit, a translation past the bound);
  //! the frames that use it are refused with this, the others are read. Empty: a good pose.
  std::string error;
};

//! `tx ty tz qx qy qz qw` from column `first`: a malformed number is an error of the file, a
//! pose out of limits.hpp's bounds one of the frames that use it.
PoseSample parse_pose(const std::string& file, const Row& r, std::size_t first) {
  static const char* names[] = {"tx", "ty", "tz", "qx", "qy", "qz", "qw"};
  double v[7];
  for (int k = 0; k < 7; ++k) v[k] = parse_double(file, r.line, r.cols[first + k], names[k]);
  PoseSample s;
  s.line = r.line;
  try {
    check_unit_quaternion(v[3], v[4], v[5], v[6]);
    s.pose = Pose::from_tum(v[0], v[1], v[2], v[3], v[4], v[5], v[6]);
  } catch (const InputError& e) {
    s.error = at_line(file, r.line) + e.what();
  }
  return s;
}

//! The dataset folder, as given (absolute, lexically normal: for file names and messages) and
//! with its symbolic links resolved (for the containment test).
struct Folder {
  std::string dir;
  fs::path real;
};

//! A file a dataset names, relative to the folder (or absolute).
struct Named {
  std::string path;   //!< absolute, lexically normal
  std::string error;  //!< "": inside the folder; else why not (the frame is refused with it)
};

//! Where `rel` (named in `file` at `line`) leads. Every file a dataset names must resolve,
//! symbolic links and ".." included, to a place inside the dataset folder: a list naming
//! "../../etc/passwd" must not make us open it.
Named resolve(const Folder& folder, const std::string& file, int line, const std::string& what,
              const std::string& rel) {
  const fs::path p(rel);
  Named n{(p.is_absolute() ? p : fs::path(folder.dir) / p).lexically_normal().string(), ""};
  std::error_code ec;
  const fs::path real = fs::weakly_canonical(n.path, ec);
  const bool inside =
      std::mismatch(folder.real.begin(), folder.real.end(), real.begin(), real.end()).first ==
      folder.real.end();
  if (ec || !inside) {
    n.error = at_line(file, line) + what + " '" + quote_start(rel, 200) + "' resolves to " +
              (ec ? "nothing readable (" + ec.message() + ")" : "'" + real.string() + "'") +
              ", outside the dataset folder " + folder.real.string();
  }
  return n;
}

//! An image a list names: outside the folder, the frame is refused; missing, the dataset.
Named existing_image(const Folder& folder, const std::string& file, int line,
                     const std::string& rel) {
  Named n = resolve(folder, file, line, "image", rel);
  if (n.error.empty() && !fs::is_regular_file(n.path)) {
    fail(file, line, "image '" + n.path + "' does not exist");
  }
  return n;
}

struct Stamped {
  StampNs stamp = 0;
  Named image;
  int line = 0;
};

//! `timestamp path` lines (rgb.txt, depth.txt), stamps strictly increasing.
std::vector<Stamped> read_stamped_list(const Folder& folder, const std::string& file) {
  std::vector<Stamped> out;
  for (const Row& r : read_table(file)) {
    expect_cols(file, r, 2, "timestamp path");
    Stamped s{parse_stamp(file, r.line, r.cols[0]), existing_image(folder, file, r.line, r.cols[1]),
              r.line};
    if (!out.empty() && s.stamp <= out.back().stamp) {
      fail(file, r.line, "timestamp " + r.cols[0] + " does not increase");
    }
    out.push_back(std::move(s));
  }
  if (out.empty()) fail(file, 0, "has no entries");
  return out;
}

std::vector<PoseSample> read_pose_list(const std::string& file) {
  std::vector<PoseSample> out;
  for (const Row& r : read_table(file)) {
    expect_cols(file, r, 8, "timestamp tx ty tz qx qy qz qw");
    PoseSample s = parse_pose(file, r, 1);
    s.stamp = parse_stamp(file, r.line, r.cols[0]);
    if (!out.empty() && s.stamp <= out.back().stamp) {
      fail(file, r.line, "timestamp " + r.cols[0] + " does not increase");
    }
    out.push_back(std::move(s));
  }
  if (out.empty()) fail(file, 0, "has no entries");
  return out;
}

//! intrinsics.yaml; depth_scale is required only when `depth_scale` is null.
Intrinsics read_intrinsics_yaml(const std::string& file, double* depth_scale, bool scale_required) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(file);
  } catch (const YAML::BadFile&) {
    fail(file, 0, "file is missing or unreadable");
  } catch (const YAML::Exception& e) {
    fail(file, e.mark.line + 1, std::string("YAML error: ") + e.msg);
  }
  if (!root.IsMap()) fail(file, 0, "expected a map of intrinsics keys");
  static const std::set<std::string> allowed = {"fx",    "fy",     "cx",       "cy",
                                                "width", "height", "hfov_deg", "depth_scale"};
  for (const auto& kv : root) {
    const std::string key = kv.first.as<std::string>();
    if (!allowed.count(key)) {
      fail(file, kv.first.Mark().line + 1,
           "unknown key '" + key +
               "' (allowed: fx, fy, cx, cy, width, height, hfov_deg, depth_scale)");
    }
  }
  auto num = [&](const char* key) -> double {
    const YAML::Node n = root[key];
    if (!n) fail(file, 0, std::string("key '") + key + "' is missing");
    try {
      const double v = n.as<double>();
      if (!std::isfinite(v)) throw YAML::Exception(n.Mark(), "not finite");
      return v;
    } catch (const YAML::Exception&) {
      fail(file, n.Mark().line + 1, std::string("key '") + key + "' is not a finite number");
    }
  };
  auto whole = [&](const char* key) -> int {
    const double v = num(key);
    if (v != std::floor(v) || v <= 0 || v > kMaxImageSide) {
      fail(file, root[key].Mark().line + 1,
           std::string("key '") + key + "' must be an integer in [1, " +
               std::to_string(kMaxImageSide) + "]");
    }
    return int(v);
  };
  Intrinsics K;
  const int W = whole("width"), H = whole("height");
  const bool has_pinhole = root["fx"] || root["fy"] || root["cx"] || root["cy"];
  try {
    if (root["hfov_deg"]) {
      if (has_pinhole) fail(file, 0, "give either hfov_deg or fx, fy, cx, cy, not both");
      K = Intrinsics::from_hfov(W, H, num("hfov_deg") * M_PI / 180.0);
    } else {
      K.fx = num("fx");
      K.fy = num("fy");
      K.cx = num("cx");
      K.cy = num("cy");
      K.width = W;
      K.height = H;
      K.validate();
    }
  } catch (const InputError& e) {
    const std::string msg = e.what();
    if (msg.rfind(file, 0) == 0) throw;
    fail(file, 0, msg);
  }
  if (root["depth_scale"]) {
    const double s = num("depth_scale");
    if (!(s > 0)) fail(file, root["depth_scale"].Mark().line + 1, "depth_scale must be > 0");
    *depth_scale = s;
  } else if (scale_required) {
    fail(file, 0, "key 'depth_scale' is missing (raw 16-bit depth value per metre)");
  }
  return K;
}

Intrinsics tum_preset(const std::string& dir) {
  fs::path p = fs::path(dir).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  std::string name = p.filename().string();
  std::transform(name.begin(), name.end(), name.begin(),
                 [](unsigned char c) { return char(std::tolower(c)); });
  const TumPreset* found = nullptr;
  for (const TumPreset& t : kTumPresets) {
    if (name.find(t.short_name) != std::string::npos ||
        name.find(t.long_name) != std::string::npos) {
      if (found) {
        fail(dir, 0, "folder name names more than one TUM camera; add intrinsics.yaml");
      }
      found = &t;
    }
  }
  if (!found) {
    fail(dir, 0, "no intrinsics.yaml and the folder name names no TUM camera (fr1, fr2, fr3)");
  }
  Intrinsics K;
  K.fx = found->fx;
  K.fy = found->fy;
  K.cx = found->cx;
  K.cy = found->cy;
  K.width = kTumWidth;
  K.height = kTumHeight;
  return K;
}

cv::Rect rounded_box(const std::string& file, int line, double x, double y, double w, double h,
                     const Intrinsics& K) {
  if (!(w > 0 && h > 0)) fail(file, line, "box width and height must be > 0");
  const int x1 = int(std::lround(x)), y1 = int(std::lround(y));
  const int x2 = int(std::lround(x + w)), y2 = int(std::lround(y + h));
  const cv::Rect box(x1, y1, x2 - x1, y2 - y1);
  if (box.area() <= 0) fail(file, line, "box rounds to an empty rectangle");
  if ((box & cv::Rect(0, 0, K.width, K.height)).area() <= 0) {
    fail(file, line,
         "box lies outside the " + std::to_string(K.width) + "x" + std::to_string(K.height) +
             " image");
  }
  return box;
}

//! Refuses frame `f` with `why` (the first reason wins) and forgets its detections.
void refuse(DatasetFrameSpec& f, const std::string& why) {
  if (f.error.empty()) f.error = why;
  std::vector<DetectionSpec>().swap(f.detections);
}

void read_detections_jsonl(const Folder& folder, const std::string& file, const Intrinsics& K,
                           std::vector<DatasetFrameSpec>& frames) {
  using nlohmann::json;
  std::ifstream in(file);
  if (!in) fail(file, 0, "cannot be opened");
  // Detections per frame, counted over every line; a frame with more than the graph takes is
  // refused as the graph refuses it, and its detections beyond the bound are never kept.
  std::vector<std::size_t> count(frames.size(), 0);
  std::vector<int> first_line(frames.size(), 0);
  std::string text;
  int n = 0;
  while (std::getline(in, text)) {
    ++n;
    if (text.find_first_not_of(" \t\r") == std::string::npos) continue;
    json j;
    try {
      j = json::parse(text);
    } catch (const json::exception& e) {
      fail(file, n, std::string("not valid JSON: ") + e.what());
    }
    if (!j.is_object()) fail(file, n, "expected a JSON object");
    if (!j.contains("frame") || !j["frame"].is_number_integer()) {
      fail(file, n, "'frame' (the 0-based frame index) is missing or not an integer");
    }
    const long long f = j["frame"].get<long long>();
    if (f < 0 || f >= (long long)frames.size()) {
      fail(file, n,
           "frame " + std::to_string(f) + " is out of range (" + std::to_string(frames.size()) +
               " frames)");
    }
    if (!j.contains("detections") || !j["detections"].is_array()) {
      fail(file, n, "'detections' is missing or not an array");
    }
    DatasetFrameSpec& frame = frames[std::size_t(f)];
    if (!first_line[std::size_t(f)]) first_line[std::size_t(f)] = n;
    int k = 0;
    for (const json& d : j["detections"]) {
      const std::string at = "detection " + std::to_string(k++);
      const std::string where = at + ": ";
      if (!d.is_object()) fail(file, n, where + "expected an object");
      DetectionSpec s;
      if (!d.contains("category") || !d["category"].is_string() ||
          d["category"].get_ref<const std::string&>().empty()) {
        fail(file, n, where + "'category' is missing or not a non-empty string");
      }
      if (d.contains("score")) {
        if (!d["score"].is_number() || !std::isfinite(d["score"].get<double>())) {
          fail(file, n, where + "'score' is not a finite number");
        }
        s.score = d["score"].get<double>();
      }
      if (!d.contains("box") || !d["box"].is_array() || d["box"].size() != 4 ||
          !std::all_of(d["box"].begin(), d["box"].end(),
                       [](const json& v) { return v.is_number(); })) {
        fail(file, n, where + "'box' must be [x, y, w, h] numbers");
      }
      double b[4];
      for (int i = 0; i < 4; ++i) {
        b[i] = d["box"][i].get<double>();
        if (!std::isfinite(b[i])) fail(file, n, where + "'box' has a non-finite value");
      }
      try {
        s.box = rounded_box(file, n, b[0], b[1], b[2], b[3], K);
      } catch (const InputError& e) {
        // Re-raise with the detection index in the message.
        const std::string msg = e.what();
        const std::string prefix = file + ":" + std::to_string(n) + ": ";
        fail(file, n, where + msg.substr(msg.rfind(prefix, 0) == 0 ? prefix.size() : 0));
      }
      if (d.contains("mask") && !d["mask"].is_null() && !d["mask"].is_string()) {
        fail(file, n, where + "'mask' is not a string");
      }
      if (++count[std::size_t(f)] > kMaxDetectionsPerFrame || !frame.error.empty()) continue;
      // What refuses the frame, not the dataset: a name past the bound, a mask outside.
      const std::string& category = d["category"].get_ref<const std::string&>();
      try {
        check_category(category, at_line(file, n) + at);
      } catch (const InputError& e) {
        refuse(frame, e.what());
        continue;
      }
      s.category = category;
      if (d.contains("mask") && d["mask"].is_string()) {
        const Named mask =
            resolve(folder, file, n, at + ": mask", d["mask"].get_ref<const std::string&>());
        if (!mask.error.empty()) {
          refuse(frame, mask.error);
          continue;
        }
        if (!fs::is_regular_file(mask.path)) {
          fail(file, n, where + "mask '" + mask.path + "' does not exist");
        }
        s.mask_path = mask.path;
        // A masked detection's box is clipped to the image, so that its mask (kept box-sized,
        // Detection::mask) lies inside the image, as the node graph sends it.
        s.box &= cv::Rect(0, 0, K.width, K.height);
      }
      frame.detections.push_back(std::move(s));
    }
  }
  for (std::size_t f = 0; f < frames.size(); ++f) {
    if (count[f] <= kMaxDetectionsPerFrame) continue;
    try {
      check_detection_count(count[f]);
    } catch (const InputError& e) {
      refuse(frames[f],
             at_line(file, first_line[f]) + "frame " + std::to_string(f) + ": " + e.what());
    }
  }
}

std::string size_str(const cv::Mat& m) {
  return std::to_string(m.cols) + "x" + std::to_string(m.rows);
}

void check_size(const std::string& path, const cv::Mat& m, const Intrinsics& K, const char* what) {
  if (m.cols != K.width || m.rows != K.height) {
    fail(path, 0,
         std::string(what) + " is " + size_str(m) + ", the intrinsics say " +
             std::to_string(K.width) + "x" + std::to_string(K.height));
  }
}

//! The image at `path`, of the intrinsics' size: its header is read first (image_header.hpp),
//! and a file whose header gives another size is refused before it is decoded.
cv::Mat decode(const std::string& path, const Intrinsics& K, const char* what, int flags) {
  const ImageHeader h = read_image_header(path);
  if (h.width != K.width || h.height != K.height) {
    fail(path, 0,
         std::string(what) + " is " + std::to_string(h.width) + "x" + std::to_string(h.height) +
             " (its header), the intrinsics say " + std::to_string(K.width) + "x" +
             std::to_string(K.height));
  }
  cv::Mat m = cv::imread(path, flags);
  if (m.empty()) fail(path, 0, "cannot be read as an image");
  check_size(path, m, K, what);  // a JPEG's orientation tag may turn it
  return m;
}

// ---- layouts -------------------------------------------------------------------------------

//! The first reason a frame made of these parts is refused, or "".
std::string first_error(std::initializer_list<const std::string*> errors) {
  for (const std::string* e : errors) {
    if (!e->empty()) return *e;
  }
  return {};
}

DatasetFrameSpec frame_spec(FrameId id, StampNs stamp, const Stamped& rgb, const Named& depth,
                            const PoseSample& pose) {
  DatasetFrameSpec s;
  s.frame_id = id;
  s.stamp = stamp;
  s.rgb_path = rgb.image.path;
  s.depth_path = depth.path;
  s.pose = pose.pose;
  s.error = first_error({&rgb.image.error, &depth.error, &pose.error});
  return s;
}

void open_pom(const Folder& folder, const DatasetConfig& cfg, Intrinsics& K, double& scale,
              std::vector<DatasetFrameSpec>& frames) {
  const std::string& dir = folder.dir;
  K = read_intrinsics_yaml(dir + "/intrinsics.yaml", &scale, /*scale_required=*/true);
  const std::string rgb_file = dir + "/rgb.txt", depth_file = dir + "/depth.txt",
                    pose_file = dir + "/poses.txt";
  const auto rgb = read_stamped_list(folder, rgb_file);
  const auto depth = read_stamped_list(folder, depth_file);
  const auto poses = read_pose_list(pose_file);
  if (depth.size() != rgb.size()) {
    fail(depth_file, 0,
         "has " + std::to_string(depth.size()) + " entries, rgb.txt has " +
             std::to_string(rgb.size()) + " (entry i of each is frame i)");
  }
  if (poses.size() != rgb.size()) {
    fail(pose_file, 0,
         "has " + std::to_string(poses.size()) + " entries, rgb.txt has " +
             std::to_string(rgb.size()) + " (entry i of each is frame i)");
  }
  for (std::size_t i = 0; i < rgb.size(); ++i) {
    if (std::llabs(depth[i].stamp - rgb[i].stamp) > cfg.pom_max_dt_ns) {
      fail(depth_file, depth[i].line,
           "stamp differs from rgb.txt line " + std::to_string(rgb[i].line) + " (frame " +
               std::to_string(i) + ")");
    }
    if (std::llabs(poses[i].stamp - rgb[i].stamp) > cfg.pom_max_dt_ns) {
      fail(pose_file, poses[i].line,
           "stamp differs from rgb.txt line " + std::to_string(rgb[i].line) + " (frame " +
               std::to_string(i) + ")");
    }
    frames.push_back(frame_spec(FrameId(i), rgb[i].stamp, rgb[i], depth[i].image, poses[i]));
  }
}

//! Pose at `t` from samples sorted by stamp (with the error of a refused sample it is made
//! from), or nullopt when no sample is within max_dt.
std::optional<PoseSample> interpolate_pose(const std::vector<PoseSample>& gt, StampNs t,
                                           StampNs max_dt) {
  const auto it = std::lower_bound(gt.begin(), gt.end(), t,
                                   [](const PoseSample& s, StampNs v) { return s.stamp < v; });
  if (it == gt.end()) {
    const PoseSample& a = gt.back();
    if (t - a.stamp > max_dt) return std::nullopt;
    return a;
  }
  if (it == gt.begin() || it->stamp == t) {
    if (it->stamp - t > max_dt) return std::nullopt;
    return *it;
  }
  const PoseSample& a = *(it - 1);
  const PoseSample& b = *it;
  if (std::min(t - a.stamp, b.stamp - t) > max_dt) return std::nullopt;
  PoseSample p;
  p.stamp = t;
  p.error = first_error({&a.error, &b.error});
  if (!p.error.empty()) return p;
  const double alpha = double(t - a.stamp) / double(b.stamp - a.stamp);
  const Eigen::Quaterniond qa(a.pose.R), qb(b.pose.R);
  p.pose.R = qa.slerp(alpha, qb).normalized().toRotationMatrix();  // Eigen takes the shorter arc
  p.pose.t = (1.0 - alpha) * a.pose.t + alpha * b.pose.t;
  return p;
}

void open_tum(const Folder& folder, const DatasetConfig& cfg, Intrinsics& K, double& scale,
              std::vector<DatasetFrameSpec>& frames, std::size_t& skipped) {
  const std::string& dir = folder.dir;
  scale = kTumDepthScale;
  const std::string yaml = dir + "/intrinsics.yaml";
  K = fs::exists(yaml) ? read_intrinsics_yaml(yaml, &scale, false) : tum_preset(dir);
  const auto rgb = read_stamped_list(folder, dir + "/rgb.txt");
  const auto depth = read_stamped_list(folder, dir + "/depth.txt");
  const auto gt = read_pose_list(dir + "/groundtruth.txt");
  for (const Stamped& r : rgb) {
    // Nearest depth entry (ties go to the earlier one).
    const auto it = std::lower_bound(depth.begin(), depth.end(), r.stamp,
                                     [](const Stamped& s, StampNs v) { return s.stamp < v; });
    const Stamped* best = nullptr;
    if (it != depth.end()) best = &*it;
    if (it != depth.begin()) {
      const Stamped* prev = &*(it - 1);
      if (!best || r.stamp - prev->stamp <= best->stamp - r.stamp) best = prev;
    }
    if (std::llabs(best->stamp - r.stamp) > cfg.max_depth_dt_ns) {
      ++skipped;
      continue;
    }
    const auto pose = interpolate_pose(gt, r.stamp, cfg.max_pose_dt_ns);
    if (!pose) {
      ++skipped;
      continue;
    }
    frames.push_back(frame_spec(FrameId(frames.size()), r.stamp, r, best->image, *pose));
  }
}

void open_keyframes(const Folder& folder, Intrinsics& K, double& scale,
                    std::vector<DatasetFrameSpec>& frames) {
  const std::string& dir = folder.dir;
  scale = kTumDepthScale;
  const std::string yaml = dir + "/intrinsics.yaml";
  if (fs::exists(yaml)) {
    K = read_intrinsics_yaml(yaml, &scale, false);
  } else {
    const TumPreset& fr3 = kTumPresets[2];
    K.fx = fr3.fx;
    K.fy = fr3.fy;
    K.cx = fr3.cx;
    K.cy = fr3.cy;
    K.width = kTumWidth;
    K.height = kTumHeight;
  }
  auto read_index_list = [&](const std::string& file) {
    std::vector<std::pair<long long, Stamped>> out;
    std::set<long long> seen;
    for (const Row& r : read_table(file)) {
      expect_cols(file, r, 2, "keyframe_index path");
      const long long idx = parse_int(file, r.line, r.cols[0], "keyframe index");
      if (idx < 0 || idx > 9999) fail(file, r.line, "keyframe index out of range 0..9999");
      if (!seen.insert(idx).second) fail(file, r.line, "keyframe index repeated");
      out.push_back({idx, Stamped{0, existing_image(folder, file, r.line, r.cols[1]), r.line}});
    }
    if (out.empty()) fail(file, 0, "has no entries");
    return out;
  };
  const std::string depth_file = dir + "/depth.txt", pose_file = dir + "/truth_cam_poses.txt";
  const auto rgb = read_index_list(dir + "/rgb.txt");
  const auto depth = read_index_list(depth_file);
  std::map<long long, Named> depth_by_index;
  for (const auto& d : depth) depth_by_index[d.first] = d.second.image;
  // Line i (comments and blank lines aside) is keyframe i; stamps need not be checked for
  // order here, the index is the key.
  std::vector<PoseSample> poses;
  for (const Row& r : read_table(pose_file)) {
    expect_cols(pose_file, r, 8, "timestamp tx ty tz qx qy qz qw");
    poses.push_back(parse_pose(pose_file, r, 1));
    poses.back().stamp = parse_stamp(pose_file, r.line, r.cols[0]);
  }
  for (const auto& [idx, entry] : rgb) {
    const auto d = depth_by_index.find(idx);
    if (d == depth_by_index.end()) {
      fail(depth_file, 0, "has no entry for keyframe " + std::to_string(idx));
    }
    if (idx >= (long long)poses.size()) {
      fail(pose_file, 0,
           "has " + std::to_string(poses.size()) + " poses, keyframe " + std::to_string(idx) +
               " needs line " + std::to_string(idx + 1));
    }
    const PoseSample& pose = poses[std::size_t(idx)];
    DatasetFrameSpec s = frame_spec(FrameId(frames.size()), pose.stamp, entry, d->second, pose);
    char name[32];
    std::snprintf(name, sizeof name, "%04lld", idx);
    const std::string box_file =
        (fs::path(dir) / kKeyframeBoxDir / (std::string(name) + kKeyframeBoxSuffix)).string();
    if (fs::exists(box_file)) {
      for (const Row& r : read_table(box_file)) {
        expect_cols(box_file, r, 5, "x y w h score");
        double v[5];
        static const char* names[] = {"x", "y", "w", "h", "score"};
        for (int k = 0; k < 5; ++k) v[k] = parse_double(box_file, r.line, r.cols[k], names[k]);
        DetectionSpec det;
        det.category = kKeyframeCategory;
        det.score = v[4];
        det.box = rounded_box(box_file, r.line, v[0], v[1], v[2], v[3], K);
        s.detections.push_back(std::move(det));
      }
      if (s.detections.size() > kMaxDetectionsPerFrame) {
        try {
          check_detection_count(s.detections.size());
        } catch (const InputError& e) {
          refuse(s, box_file + ": " + e.what());
        }
      }
    }
    frames.push_back(std::move(s));
  }
}

}  // namespace

Dataset Dataset::open(const std::string& dir) { return open(dir, DatasetConfig{}); }

Dataset Dataset::open(const std::string& dir_in, const DatasetConfig& config) {
  if (!fs::is_directory(dir_in)) fail(dir_in, 0, "dataset folder does not exist");
  Dataset ds;
  ds.dir_ = fs::absolute(dir_in).lexically_normal().string();
  if (ds.dir_.size() > 1 && ds.dir_.back() == '/') ds.dir_.pop_back();
  const std::string& dir = ds.dir_;
  std::error_code ec;
  const Folder folder{dir, fs::canonical(dir, ec)};
  if (ec) fail(dir, 0, "dataset folder cannot be resolved: " + ec.message());
  auto has = [&](const char* f) { return fs::exists(fs::path(dir) / f); };
  if (has("truth_cam_poses.txt") || has(kKeyframeBoxDir)) {
    ds.layout_ = "tum_keyframes_bbox";
    open_keyframes(folder, ds.intrinsics_, ds.depth_scale_, ds.frames_);
  } else if (has("poses.txt") || (has("intrinsics.yaml") && !has("groundtruth.txt"))) {
    ds.layout_ = "pom";
    open_pom(folder, config, ds.intrinsics_, ds.depth_scale_, ds.frames_);
  } else if (has("groundtruth.txt")) {
    ds.layout_ = "tum";
    open_tum(folder, config, ds.intrinsics_, ds.depth_scale_, ds.frames_, ds.skipped_);
  } else {
    fail(dir, 0,
         "unknown dataset layout: expected poses.txt (pom), groundtruth.txt (tum) or "
         "truth_cam_poses.txt (tum_keyframes_bbox)");
  }
  if (ds.layout_ != "tum_keyframes_bbox" && has("detections.jsonl")) {
    read_detections_jsonl(folder, dir + "/detections.jsonl", ds.intrinsics_, ds.frames_);
  }
  return ds;
}

FrameInput Dataset::load(std::size_t i) const {
  if (i >= frames_.size()) {
    fail(dir_, 0,
         "frame " + std::to_string(i) + " is out of range (" + std::to_string(frames_.size()) +
             " frames)");
  }
  const DatasetFrameSpec& s = frames_[i];
  if (!s.error.empty()) throw InputError(s.error);
  const Intrinsics& K = intrinsics_;
  FrameInput f;
  f.frame_id = s.frame_id;
  f.stamp = s.stamp;
  f.intrinsics = K;
  f.pose = s.pose;

  f.rgb = decode(s.rgb_path, K, "rgb image", cv::IMREAD_COLOR);
  const cv::Mat raw = decode(s.depth_path, K, "depth image", cv::IMREAD_ANYDEPTH);
  if (raw.type() != CV_16UC1) {
    fail(s.depth_path, 0,
         "depth must be 16-bit single channel, got " + cv::typeToString(raw.type()));
  }
  f.depth = depth_to_metres(raw, depth_scale_);

  // One mask decoded at a time; only its box is kept (Detection::mask).
  for (const DetectionSpec& d : s.detections) {
    Detection det;
    det.category = d.category;
    det.score = d.score;
    det.box = d.box;
    if (!d.mask_path.empty()) {
      const cv::Mat m = decode(d.mask_path, K, "mask", cv::IMREAD_UNCHANGED)(d.box);
      cv::Mat any = m;
      if (m.channels() > 1) {
        // Any colour channel non-zero; an alpha channel (4th) is ignored, it is often 255
        // everywhere.
        std::vector<cv::Mat> ch;
        cv::split(m, ch);
        const std::size_t colours = std::min<std::size_t>(ch.size(), 3);
        any = ch[0];
        for (std::size_t c = 1; c < colours; ++c) cv::max(any, ch[c], any);
      }
      cv::compare(any, 0, det.mask, cv::CMP_GT);  // non-zero = object → 255, CV_8UC1
    }
    f.detections.push_back(std::move(det));
  }
  validate_frame(f);
  return f;
}

}  // namespace pom
