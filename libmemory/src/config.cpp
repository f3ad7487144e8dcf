#include "pom/memory/config.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <fstream>
#include <set>
#include <sstream>

#include "pom/memory/errors.hpp"
#include "pom/options/yaml_section.hpp"

namespace pom {
namespace {

using Section = options::YamlSection;

void read_encoder(Section s, EncoderConfig& e) {
  s.get("type", e.type);
  s.get("model", e.model_path);
  s.get("name", e.name);
  s.get("input_width", e.input_width);
  s.get("input_height", e.input_height);
  s.get("mean", e.mean);
  s.get("std", e.stddev);
  s.get("swap_rb", e.swap_rb);
  s.get("output", e.output);
  s.finish();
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
  s.get("context_length", t.context_length);
  s.get("dimension", t.dimension);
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
  {
    Section s = top.child("lifting");
    s.get("border_fraction", c.lifting.border_fraction);
    s.get("border_policy", c.lifting.border_policy);
    s.get("partial_min_pixels", c.lifting.partial_min_pixels);
    s.get("depth_gap", c.lifting.depth_gap);
    s.get("occlusion_margin", c.lifting.occlusion_margin);
    s.get("unseen_face_fraction", c.lifting.unseen_face_fraction);
    s.get("face_tolerance", c.lifting.face_tolerance);
    s.get("trim_fraction", c.lifting.trim_fraction);
    s.get("min_points", c.lifting.min_points);
    s.get("min_depth", c.lifting.min_depth);
    s.get("max_depth", c.lifting.max_depth);
    s.get("outlier_removal", c.lifting.outlier_removal);
    s.get("outlier_mean_k", c.lifting.outlier_mean_k);
    s.get("outlier_stddev", c.lifting.outlier_stddev);
    s.get("pixel_stride", c.lifting.pixel_stride);
    s.finish();
  }
  {
    Section s = top.child("segmentation");
    s.get("enabled", c.segment_boxes);
    s.get("pixel_stride", c.segmentation.pixel_stride);
    s.get("plane_distance", c.segmentation.plane_distance);
    s.get("plane_max_iterations", c.segmentation.plane_max_iterations);
    s.get("min_plane_fraction", c.segmentation.min_plane_fraction);
    s.get("cluster_tolerance", c.segmentation.cluster_tolerance);
    s.get("min_cluster_points", c.segmentation.min_cluster_points);
    s.finish();
  }
  top.get("dynamic_mode", c.dynamic_mode);
  top.get("up_axis", c.relations.up_axis);
  c.split.up_axis = c.relations.up_axis;
  {
    Section s = top.child("split");
    s.get("method", c.split.method);
    s.get("depth_tolerance", c.split.depth_tolerance);
    s.get("depth_samples", c.split.depth_samples);
    s.get("see_through_fraction", c.split.see_through_fraction);
    s.get("min_depth", c.split.min_depth);
    s.get("max_depth", c.split.max_depth);
    s.get("visual_threshold", c.split.visual_threshold);
    s.get("min_crop_pixels", c.split.min_crop_pixels);
    s.get("visual_when_undecided", c.split.visual_when_undecided);
    s.get("revalidate", c.split.revalidate);
    s.get("late_dynamic_reid", c.late_dynamic_reid);
    s.finish();
  }
  {
    Section s = top.child("static_reid");
    s.get("iou_gate", c.static_reid.iou_gate);
    s.get("ios_gate", c.static_reid.ios_gate);
    s.get("swap_veto", c.static_reid.swap_veto);
    s.get("swap_margin", c.static_reid.swap_margin);
    s.get("swap_min_observations", c.static_reid.swap_min_observations);
    s.finish();
  }
  {
    Section s = top.child("dynamic_reid");
    s.get("visual_gate", c.dynamic_reid.visual_gate);
    s.get("volsim_gate", c.dynamic_reid.volsim_gate);
    s.get("require_known_category", c.dynamic_reid.require_known_category);
    s.finish();
  }
  {
    Section s = top.child("visual");
    s.get("clip_weight", c.dynamic_reid.visual.clip_weight);
    s.get("dino_weight", c.dynamic_reid.visual.dino_weight);
    s.get("clip_sigmoid_center", c.dynamic_reid.visual.clip_sigmoid_center);
    s.get("clip_sigmoid_slope", c.dynamic_reid.visual.clip_sigmoid_slope);
    s.finish();
  }
  {
    Section s = top.child("merge");
    s.get("averaging", c.merge.averaging);
    s.get("static_window", c.merge.static_window);
    s.get("dynamic_window", c.merge.dynamic_window);
    s.get("static_rate", c.merge.static_rate);
    s.get("dynamic_rate", c.merge.dynamic_rate);
    s.get("reset_box_on_move", c.merge.reset_box_on_move);
    s.finish();
  }
  {
    Section s = top.child("tracks");
    s.get("confirm_observations", c.tracks.confirm_observations);
    s.get("confirm_window_s", c.tracks.confirm_window_s);
    s.get("follow_carried", c.tracks.follow_carried);
    s.get("carry_max_gap_s", c.tracks.carry_max_gap_s);
    s.get("carry_gate_m", c.tracks.carry_gate_m);
    s.get("carry_gate_size", c.tracks.carry_gate_size);
    s.get("carry_volsim_gate", c.tracks.carry_volsim_gate);
    s.get("absent_after_frames", c.tracks.absent_after_frames);
    s.finish();
  }
  {
    Section s = top.child("drift_correction");
    s.get("enabled", c.drift.enabled);
    s.get("drift_m_per_sqrt_s", c.drift.drift_m_per_sqrt_s);
    s.get("drift_deg_per_sqrt_s", c.drift.drift_deg_per_sqrt_s);
    s.get("anchor_sigma_m", c.drift.anchor_sigma_m);
    s.get("min_anchors", c.drift.min_anchors);
    s.get("anchor_min_observations", c.drift.anchor_min_observations);
    s.get("max_residual", c.drift.max_residual);
    s.get("restart_sigma_m", c.drift.restart_sigma_m);
    s.get("restart_sigma_deg", c.drift.restart_sigma_deg);
    s.finish();
  }
  {
    Section s = top.child("dedup");
    s.get("iou_gate", c.dedup.iou_gate);
    s.get("ios_gate", c.dedup.ios_gate);
    s.finish();
  }
  {
    Section s = top.child("relations");
    s.get("enabled", c.relations_enabled);
    s.get("contact_tolerance", c.relations.contact_tolerance);
    s.finish();
  }
  {
    Section s = top.child("features");
    s.get("enabled", c.compute_features);
    read_encoder(s.child("obj"), c.obj_encoder);
    read_encoder(s.child("dino"), c.dino_encoder);
    read_encoder(s.child("ctx"), c.ctx_encoder);
    s.finish();
  }
  {
    Section s = top.child("index");
    s.get("cell_size", c.index.cell_size);
    s.finish();
  }
  {
    Section s = top.child("keyframes");
    s.get("enabled", c.keyframes.enabled);
    s.get("min_interval_s", c.keyframes.min_interval_s);
    s.get("jpeg_quality", c.keyframes.jpeg_quality);
    s.get("max_width", c.keyframes.max_width);
    s.finish();
  }
  top.finish();
  try {
    c.validate();
  } catch (const InputError& e) {
    throw InputError("config " + source + ": " + e.what());
  }
  return c;
}

UpdaterConfig load_updater_config(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError("config " + path + ": cannot be read");
  std::stringstream ss;
  ss << in.rdbuf();
  return updater_config_from_yaml(ss.str(), path);
}

}  // namespace pom
