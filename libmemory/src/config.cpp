#include "pom/memory/config.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <type_traits>

#include "pom/memory/errors.hpp"
#include "pom/memory/limits.hpp"
#include "pom/options/yaml_section.hpp"

namespace pom {
namespace {

using Section = options::YamlSection;
using options::Range;

// The ranges of the keys (docs: config/memory.yaml). Every numeric key has one, with a finite
// upper bound: a value past it is a typo or a unit mistake, refused at load with the key's
// dotted name and the range. Rules between keys (min_depth < max_depth, ...) are the configs'
// validate().
const Range kUnit = Range::closed(0, 1);         //!< a [0, 1] score, gate or share
const Range kPositiveUnit = Range::above(0, 1);  //!< (0, 1]: a share that must be some
const Range kBelowHalf = Range::below(0, 0.5);   //!< [0, 0.5): a fraction cut at both ends
const Range kMetres = Range::closed(0, 100);     //!< a distance in a room or a building
const Range kPositiveMetres = Range::above(0, 100);
const Range kDepth = Range::closed(0, 1000);  //!< a sensor range, metres
const Range kPositiveDepth = Range::above(0, 1000);
const Range kSeconds = Range::closed(0, 3600);
const Range kPositiveSeconds = Range::above(0, 3600);
const Range kCount = Range::closed(1, 1e6);  //!< observations, windows, anchors
const Range kPixels = Range::closed(0, double(kMaxImagePixels));
const Range kStride = Range::closed(1, kMaxImageSide);
const Range kDegrees = Range::closed(0, 180);

//! Every numeric key of memory.yaml: its section (dotted), its name, the field it sets and the
//! range it allows. The one table the loader reads with and UpdaterConfig::validate() checks a
//! config built in code with; `key` is called as key(section, name, field, range).
template <class Key>
void numeric_keys(UpdaterConfig& c, Key&& key) {
  LiftingConfig& l = c.lifting;  // Appendix B
  key("lifting", "border_fraction", l.border_fraction, kBelowHalf);
  key("lifting", "partial_min_pixels", l.partial_min_pixels, kPixels);
  key("lifting", "depth_gap", l.depth_gap, kMetres);  // 0: off
  key("lifting", "occlusion_margin", l.occlusion_margin, kMetres);
  key("lifting", "unseen_face_fraction", l.unseen_face_fraction, kPositiveUnit);
  key("lifting", "face_tolerance", l.face_tolerance, kPositiveMetres);
  key("lifting", "trim_fraction", l.trim_fraction, kBelowHalf);
  key("lifting", "min_points", l.min_points, Range::closed(1, double(kMaxImagePixels)));
  key("lifting", "min_depth", l.min_depth, kDepth);
  key("lifting", "max_depth", l.max_depth, kPositiveDepth);
  key("lifting", "outlier_mean_k", l.outlier_mean_k, Range::closed(1, 1000));
  key("lifting", "outlier_stddev", l.outlier_stddev, Range::above(0, 100));
  key("lifting", "pixel_stride", l.pixel_stride, kStride);
  BoxSegmentationConfig& g = c.segmentation;
  key("segmentation", "pixel_stride", g.pixel_stride, kStride);
  key("segmentation", "plane_distance", g.plane_distance, kPositiveMetres);
  key("segmentation", "plane_max_iterations", g.plane_max_iterations, Range::closed(1, 1e5));
  key("segmentation", "min_plane_fraction", g.min_plane_fraction, kPositiveUnit);
  key("segmentation", "cluster_tolerance", g.cluster_tolerance, kPositiveMetres);
  key("segmentation", "min_cluster_points", g.min_cluster_points,
      Range::closed(1, double(kMaxImagePixels)));
  SplitConfig& p = c.split;  // C.3
  key("split", "depth_tolerance", p.depth_tolerance, kMetres);
  key("split", "depth_samples", p.depth_samples, Range::closed(1, 9));  // 1 or 9: validate()
  key("split", "see_through_fraction", p.see_through_fraction, kPositiveUnit);
  key("split", "min_depth", p.min_depth, kPositiveDepth);
  key("split", "max_depth", p.max_depth, kPositiveDepth);
  key("split", "visual_threshold", p.visual_threshold, kUnit);
  key("split", "min_crop_pixels", p.min_crop_pixels, kPixels);
  StaticReidConfig& r = c.static_reid;  // Algorithm 2
  key("static_reid", "iou_gate", r.iou_gate, kUnit);
  key("static_reid", "ios_gate", r.ios_gate, kUnit);
  key("static_reid", "swap_margin", r.swap_margin, kUnit);
  key("static_reid", "swap_min_observations", r.swap_min_observations, kCount);
  key("dynamic_reid", "visual_gate", c.dynamic_reid.visual_gate, kUnit);  // Algorithm 3
  key("dynamic_reid", "volsim_gate", c.dynamic_reid.volsim_gate, kUnit);
  VisualConfig& v = c.dynamic_reid.visual;  // C.1
  key("visual", "clip_weight", v.clip_weight, kUnit);
  key("visual", "dino_weight", v.dino_weight, kUnit);
  key("visual", "clip_sigmoid_center", v.clip_sigmoid_center, Range::closed(-1, 1));  // a cosine
  key("visual", "clip_sigmoid_slope", v.clip_sigmoid_slope, Range::above(0, 1000));
  MergeConfig& m = c.merge;
  key("merge", "static_window", m.static_window, kCount);
  key("merge", "dynamic_window", m.dynamic_window, kCount);
  key("merge", "static_rate", m.static_rate, kPositiveUnit);
  key("merge", "dynamic_rate", m.dynamic_rate, kPositiveUnit);
  TrackConfig& t = c.tracks;
  key("tracks", "confirm_observations", t.confirm_observations, kCount);
  key("tracks", "confirm_window_s", t.confirm_window_s, kPositiveSeconds);
  key("tracks", "carry_max_gap_s", t.carry_max_gap_s, kPositiveSeconds);
  key("tracks", "carry_gate_m", t.carry_gate_m, kPositiveMetres);
  key("tracks", "carry_gate_size", t.carry_gate_size, Range::closed(0, 100));
  key("tracks", "carry_volsim_gate", t.carry_volsim_gate, kUnit);
  key("tracks", "absent_after_frames", t.absent_after_frames, Range::closed(0, 1e6));  // 0: never
  DriftConfig& d = c.drift;
  key("drift_correction", "drift_m_per_sqrt_s", d.drift_m_per_sqrt_s, Range::closed(0, 10));
  key("drift_correction", "drift_deg_per_sqrt_s", d.drift_deg_per_sqrt_s, kDegrees);
  key("drift_correction", "anchor_sigma_m", d.anchor_sigma_m, kPositiveMetres);
  key("drift_correction", "min_anchors", d.min_anchors, kCount);
  key("drift_correction", "anchor_min_observations", d.anchor_min_observations, kCount);
  key("drift_correction", "max_residual", d.max_residual, kPositiveMetres);
  key("drift_correction", "restart_sigma_m", d.restart_sigma_m, kMetres);
  key("drift_correction", "restart_sigma_deg", d.restart_sigma_deg, kDegrees);
  SurfaceTrackerConfig& sf = d.surface;
  key("drift_correction.surface", "voxel_m", sf.voxel_m, Range::above(0, 1));
  key("drift_correction.surface", "stride_px", sf.stride_px, Range::closed(1, 64));
  key("drift_correction.surface", "map_stride_px", sf.map_stride_px, Range::closed(1, 64));
  key("drift_correction.surface", "map_min_move_m", sf.map_min_move_m, kMetres);
  key("drift_correction.surface", "map_min_turn_deg", sf.map_min_turn_deg, kDegrees);
  key("drift_correction.surface", "min_depth_m", sf.min_depth_m, kPositiveDepth);
  key("drift_correction.surface", "max_depth_m", sf.max_depth_m, kPositiveDepth);
  key("drift_correction.surface", "iterations", sf.iterations, Range::closed(1, 100));
  key("drift_correction.surface", "gate_m", sf.gate_m, Range::above(0, 2));
  key("drift_correction.surface", "min_gate_m", sf.min_gate_m, Range::above(0, 2));
  key("drift_correction.surface", "max_normal_deg", sf.max_normal_deg, Range::above(0, 89.9));
  key("drift_correction.surface", "huber_m", sf.huber_m, kPositiveMetres);
  key("drift_correction.surface", "point_sigma_m", sf.point_sigma_m, kPositiveMetres);
  key("drift_correction.surface", "prior_sigma_m", sf.prior_sigma_m, kPositiveMetres);
  key("drift_correction.surface", "prior_sigma_deg", sf.prior_sigma_deg, Range::above(0, 180));
  key("drift_correction.surface", "min_constraint", sf.min_constraint, Range::closed(0, 1e7));
  key("drift_correction.surface", "max_movable_m", sf.max_movable_m, kMetres);
  key("drift_correction.surface", "min_inliers", sf.min_inliers, Range::closed(6, 1e7));
  key("drift_correction.surface", "min_inlier_fraction", sf.min_inlier_fraction, kUnit);
  key("drift_correction.surface", "deadband_m", sf.deadband_m, kMetres);
  key("drift_correction.surface", "deadband_deg", sf.deadband_deg, kDegrees);
  key("drift_correction.surface", "max_voxels", sf.max_voxels, Range::closed(1, 1 << 26));
  key("dedup", "iou_gate", c.dedup.iou_gate, kUnit);
  key("dedup", "ios_gate", c.dedup.ios_gate, kUnit);
  key("relations", "contact_tolerance", c.relations.contact_tolerance, kMetres);
  for (auto [section, e] :
       {std::pair{"features.obj", &c.obj_encoder}, std::pair{"features.dino", &c.dino_encoder},
        std::pair{"features.ctx", &c.ctx_encoder}}) {
    key(section, "input_width", e->input_width, Range::closed(1, 4096));
    key(section, "input_height", e->input_height, Range::closed(1, 4096));
    key(section, "mean", e->mean, kUnit);  // RGB, 0..1 scale
    key(section, "std", e->stddev, kPositiveUnit);
    key(section, "crop_fraction", e->crop_fraction, kPositiveUnit);
    key(section, "dimension", e->dimension, Range::closed(0, 65536));  // 0: any
  }
  GeometryDetectorConfig& gd = c.detector.geometry;  // ours: detector.hpp
  key("detector.geometry", "pixel_stride", gd.segmentation.pixel_stride, kStride);
  key("detector.geometry", "plane_distance", gd.segmentation.plane_distance, kPositiveMetres);
  key("detector.geometry", "plane_max_iterations", gd.segmentation.plane_max_iterations,
      Range::closed(1, 1e5));
  key("detector.geometry", "min_plane_fraction", gd.segmentation.min_plane_fraction, kPositiveUnit);
  key("detector.geometry", "plane_fit_stride", gd.segmentation.plane_fit_stride, kStride);
  key("detector.geometry", "min_plane_share_of_all", gd.segmentation.min_plane_share_of_all, kUnit);
  key("detector.geometry", "support_band", gd.segmentation.support_band, kMetres);
  key("detector.geometry", "support_min_evidence", gd.segmentation.support_min_evidence, kUnit);
  key("detector.geometry", "support_min_extent", gd.segmentation.support_min_extent, kMetres);
  key("detector.geometry", "plane_min_component", gd.segmentation.plane_min_component, kUnit);
  key("detector.geometry", "support_max_tilt_deg", gd.segmentation.support_max_tilt_deg,
      Range::closed(0, 89));
  key("detector.geometry", "wall_min_rise", gd.segmentation.wall_min_rise, kMetres);
  key("detector.geometry", "max_planes", gd.segmentation.max_planes, Range::closed(0, 64));
  key("detector.geometry", "max_plane_attempts", gd.segmentation.max_plane_attempts,
      Range::closed(0, 64));
  key("detector.geometry", "support_side_fraction", gd.segmentation.support_side_fraction, kUnit);
  key("detector.geometry", "cluster_tolerance", gd.segmentation.cluster_tolerance, kPositiveMetres);
  key("detector.geometry", "min_cluster_points", gd.segmentation.min_cluster_points,
      Range::closed(1, double(kMaxImagePixels)));
  key("detector.geometry", "max_range", gd.max_range, kPositiveDepth);
  key("detector.geometry", "min_size", gd.min_size, kMetres);
  key("detector.geometry", "max_size", gd.max_size, kPositiveMetres);
  key("detector.geometry", "min_mask_pixels", gd.min_mask_pixels,
      Range::closed(1, double(kMaxImagePixels)));
  key("detector.geometry", "min_fill", gd.min_fill, kUnit);
  OnnxDetectorConfig& od = c.detector.onnx;
  key("detector.onnx", "input_width", od.input_width, Range::closed(32, 4096));
  key("detector.onnx", "input_height", od.input_height, Range::closed(32, 4096));
  key("detector.onnx", "score_threshold", od.score_threshold, kPositiveUnit);
  key("detector.onnx", "nms_iou", od.nms_iou, kPositiveUnit);
  key("detector.onnx", "mask_threshold", od.mask_threshold, Range::closed(0.01, 0.99));
  key("detector.onnx", "max_detections", od.max_detections,
      Range::closed(1, double(kMaxDetectionsPerFrame)));
  key("index", "cell_size", c.index.cell_size, Range::closed(0.01, 100));
  KeyframeConfig& k = c.keyframes;
  key("keyframes", "min_interval_s", k.min_interval_s, kSeconds);
  key("keyframes", "jpeg_quality", k.jpeg_quality, Range::closed(1, 100));
  key("keyframes", "max_width", k.max_width, Range::closed(0, kMaxImageSide));  // 0: never scale
}

}  // namespace

void read_text_encoder(Section s, TextEncoderConfig& t) {
  s.get("type", t.type);
  const std::vector<std::string> types = text_encoder_types();
  if (std::find(types.begin(), types.end(), t.type) == types.end()) {
    std::string names;
    for (const auto& n : types) names += (names.empty() ? "" : ", ") + n;
    s.fail("type", "must be one of " + names + ", got '" + t.type + "'");
  }
  s.get("model", t.model_path);
  s.get("token_embedding", t.token_embedding_path);
  s.get("vocab", t.vocab_path);
  s.get("name", t.name);
  s.get("prompt", t.prompt);
  s.get("context_length", t.context_length, Range::closed(2, 4096));
  s.get("dimension", t.dimension, Range::closed(0, 65536));  // 0: what the model gives
  s.finish();
}

TextEncoderConfig text_encoder_config_from_yaml(const std::string& text,
                                                const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError("config " + source + ": not valid YAML: " + e.what());
  }
  TextEncoderConfig t;
  try {
    read_text_encoder(Section(root, "", source), t);
  } catch (const options::OptionError& e) {
    throw InputError(e.what());
  }
  return t;
}

static UpdaterConfig updater_config_from_node(const YAML::Node& root, const std::string& source);

UpdaterConfig updater_config_from_yaml(const std::string& text, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError("config " + source + ": not valid YAML: " + e.what());
  }
  try {
    return updater_config_from_node(root, source);
  } catch (const options::OptionError& e) {
    throw InputError(e.what());
  }
}

static UpdaterConfig updater_config_from_node(const YAML::Node& root, const std::string& source) {
  UpdaterConfig c;
  Section top(root, "", source);
  // The sections by dotted name, made when first asked for ("features.obj" inside "features").
  std::map<std::string, Section> sections;
  std::function<Section&(const std::string&)> section = [&](const std::string& path) -> Section& {
    const auto it = sections.find(path);
    if (it != sections.end()) return it->second;
    const auto dot = path.rfind('.');
    Section& parent = dot == std::string::npos ? top : section(path.substr(0, dot));
    const std::string name = dot == std::string::npos ? path : path.substr(dot + 1);
    return sections.emplace(path, parent.child(name.c_str())).first->second;
  };
  // A slot's preset first: the slot's own keys then override what it set.
  for (auto [name, e] :
       {std::pair{"features.obj", &c.obj_encoder}, std::pair{"features.dino", &c.dino_encoder},
        std::pair{"features.ctx", &c.ctx_encoder}}) {
    std::string preset;
    section(name).get("preset", preset);
    if (preset.empty()) continue;
    try {
      apply_encoder_preset(*e, preset);
    } catch (const InputError& err) {
      section(name).fail("preset", err.what());
    }
  }
  numeric_keys(c, [&](const char* s, const char* key, auto& field, const Range& range) {
    section(s).get(key, field, range);
  });
  // The keys that are not numbers.
  section("lifting").get("border_policy", c.lifting.border_policy);
  section("lifting").get("outlier_removal", c.lifting.outlier_removal);
  section("segmentation").get("enabled", c.segment_boxes);
  top.get("dynamic_mode", c.dynamic_mode);
  top.get("up_axis", c.relations.up_axis);
  c.split.up_axis = c.relations.up_axis;
  Section& split = section("split");
  split.get("method", c.split.method);
  split.get("visual_when_undecided", c.split.visual_when_undecided);
  split.get("revalidate", c.split.revalidate);
  split.get("late_dynamic_reid", c.late_dynamic_reid);
  section("static_reid").get("swap_veto", c.static_reid.swap_veto);
  section("dynamic_reid").get("require_known_category", c.dynamic_reid.require_known_category);
  section("merge").get("averaging", c.merge.averaging);
  section("merge").get("reset_box_on_move", c.merge.reset_box_on_move);
  section("tracks").get("follow_carried", c.tracks.follow_carried);
  section("state").get("starts_closed", c.initial_state.starts_closed);
  section("drift_correction").get("enabled", c.drift.enabled);
  section("drift_correction").get("method", c.drift.method);
  section("relations").get("enabled", c.relations_enabled);
  section("features").get("enabled", c.compute_features);
  for (auto [name, e] :
       {std::pair{"features.obj", &c.obj_encoder}, std::pair{"features.dino", &c.dino_encoder},
        std::pair{"features.ctx", &c.ctx_encoder}}) {
    Section& s = section(name);
    s.get("type", e->type);
    s.get("model", e->model_path);
    s.get("name", e->name);
    s.get("swap_rb", e->swap_rb);
    s.get("output", e->output);
    s.get("token", e->token);
  }
  section("keyframes").get("enabled", c.keyframes.enabled);
  section("detector").get("type", c.detector.type);
  section("detector.geometry").get("category", c.detector.geometry.category);
  c.detector.geometry.up_axis = c.relations.up_axis;  // unless the section says otherwise
  section("detector.geometry").get("up_axis", c.detector.geometry.up_axis);
  section("detector.onnx").get("model", c.detector.onnx.model_path);
  section("detector.onnx").get("vocabulary", c.detector.onnx.vocabulary_path);
  section("detector.onnx").get("layout", c.detector.onnx.layout);
  for (const auto& [name, s] : sections) s.finish();
  top.finish();
  try {
    c.validate();
  } catch (const InputError& e) {
    throw InputError("config " + source + ": " + e.what());
  }
  return c;
}

void check_numeric_ranges(const UpdaterConfig& config) {
  UpdaterConfig c = config;  // the table takes fields it could write; this only reads them
  numeric_keys(c, [](const char* section, const char* key, const auto& field, const Range& range) {
    auto check = [&](double v, const std::string& item) {
      if (!range.contains(v)) {
        throw InputError(std::string(section) + "." + key + item + " must be in " + range.text() +
                         ", got " + Range::format(v));
      }
    };
    if constexpr (std::is_arithmetic_v<std::decay_t<decltype(field)>>) {
      check(double(field), "");
    } else {
      for (std::size_t i = 0; i < field.size(); ++i) check(field[i], " item " + std::to_string(i));
    }
  });
}

UpdaterConfig load_updater_config(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError("config " + path + ": cannot be read");
  std::stringstream ss;
  ss << in.rdbuf();
  return updater_config_from_yaml(ss.str(), path);
}

}  // namespace pom
