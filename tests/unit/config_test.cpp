#include "pom/memory/config.hpp"

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <set>

#include "pom/memory/errors.hpp"

namespace pom {
namespace {

std::string error_of(const std::string& yaml) {
  try {
    updater_config_from_yaml(yaml, "test.yaml");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Config, ShippedFileHoldsThePapersValues) {
  const UpdaterConfig c = load_updater_config(std::string(POM_SOURCE_DIR) + "/config/memory.yaml");
  const UpdaterConfig d;
  EXPECT_EQ(c.lifting.border_fraction, 0.06);
  EXPECT_EQ(c.lifting.trim_fraction, 0.1);
  EXPECT_EQ(c.lifting.min_points, 10);
  EXPECT_EQ(c.static_reid.iou_gate, 0.2);
  EXPECT_EQ(c.static_reid.ios_gate, 0.2);
  EXPECT_EQ(c.dynamic_reid.visual_gate, 0.45);
  EXPECT_EQ(c.dynamic_reid.volsim_gate, 0.7);
  EXPECT_EQ(c.dynamic_reid.visual.clip_weight, 0.15);
  EXPECT_EQ(c.dynamic_reid.visual.dino_weight, 0.85);
  EXPECT_EQ(c.merge.static_window, 10);
  EXPECT_EQ(c.merge.dynamic_window, 2);
  EXPECT_EQ(c.split.visual_threshold, 0.45);
  EXPECT_EQ(c.relations.contact_tolerance, 0.05);
  // The file and the built-in defaults agree key for key on what matters.
  EXPECT_EQ(c.split.method, d.split.method);
  EXPECT_EQ(c.split.depth_tolerance, d.split.depth_tolerance);
  EXPECT_EQ(c.split.depth_samples, d.split.depth_samples);
  EXPECT_EQ(c.merge.averaging, d.merge.averaging);
  EXPECT_EQ(c.obj_encoder.type, d.obj_encoder.type);
  EXPECT_EQ(c.dino_encoder.type, d.dino_encoder.type);
  EXPECT_EQ(c.index.cell_size, d.index.cell_size);
  EXPECT_EQ(c.segmentation.cluster_tolerance, d.segmentation.cluster_tolerance);
  EXPECT_EQ(c.drift.enabled, d.drift.enabled);
  EXPECT_EQ(c.drift.method, d.drift.method);
  EXPECT_EQ(c.drift.surface.min_constraint, d.drift.surface.min_constraint);
  EXPECT_EQ(c.drift.surface.max_voxels, d.drift.surface.max_voxels);
  EXPECT_EQ(c.initial_state.starts_closed, d.initial_state.starts_closed);
}

TEST(Config, EmptyDocumentGivesDefaults) {
  const UpdaterConfig c = updater_config_from_yaml("", "empty");
  EXPECT_EQ(c.merge.static_window, 10);
  EXPECT_TRUE(c.dynamic_mode);
}

TEST(Config, ValuesAreRead) {
  const UpdaterConfig c = updater_config_from_yaml(
      "up_axis: -y\nmerge: {averaging: fixed, static_rate: 0.3}\nsplit: {method: visual}\n"
      "features: {obj: {type: onnx, model: /m/clip.onnx, input_width: 336}}\n",
      "t");
  EXPECT_EQ(c.relations.up_axis, "-y");
  EXPECT_EQ(c.split.up_axis, "-y");
  EXPECT_EQ(c.merge.averaging, "fixed");
  EXPECT_EQ(c.merge.static_rate, 0.3);
  EXPECT_EQ(c.split.method, "visual");
  EXPECT_EQ(c.obj_encoder.type, "onnx");
  EXPECT_EQ(c.obj_encoder.model_path, "/m/clip.onnx");
  EXPECT_EQ(c.obj_encoder.input_width, 336);
}

TEST(Config, BadKeysAndValuesNameTheKey) {
  EXPECT_NE(error_of("split: {methd: depth}").find("'split.methd' is not a known key"),
            std::string::npos);
  EXPECT_NE(
      error_of("lifting: {trim_fraction: lots}").find("'lifting.trim_fraction' must be a number"),
      std::string::npos);
  EXPECT_NE(error_of("merge: {averaging: median}").find("merge.averaging"), std::string::npos);
  EXPECT_NE(error_of("lifting: {trim_fraction: 0.7}").find("lifting.trim_fraction"),
            std::string::npos);
  EXPECT_NE(error_of("up_axis: w").find("up_axis"), std::string::npos);
  EXPECT_NE(error_of("split: [1, 2]").find("'split' must be a map"), std::string::npos);
  EXPECT_NE(error_of("merge: {static_window: 0}").find("static_window"), std::string::npos);
  EXPECT_NE(error_of("{unclosed").find("not valid YAML"), std::string::npos);
  EXPECT_NE(error_of("[1, 2]").find("must be a map"), std::string::npos);
  EXPECT_THROW(load_updater_config("/nonexistent/memory.yaml"), InputError);
  EXPECT_TRUE(error_of("lifting: {trim_fraction: 0.1}").empty());
  EXPECT_NE(error_of("state: {starts_closed: [fridge, '']}").find("state.starts_closed item 1"),
            std::string::npos);
  EXPECT_NE(error_of("state: {starts_closed: 3}").find("state.starts_closed"), std::string::npos);
  EXPECT_EQ(updater_config_from_yaml("state: {starts_closed: []}", "t").initial_state.starts_closed,
            std::vector<std::string>{});
}

TEST(Config, UnknownEncoderIsRefusedWhenTheUpdaterIsBuilt) {
  const UpdaterConfig c = updater_config_from_yaml("features: {obj: {type: sorcery}}", "t");
  EXPECT_THROW(MemoryUpdater{c}, InputError);
}

TEST(Config, TextEncoderSectionIsReadAndItsKeysChecked) {
  const TextEncoderConfig t = text_encoder_config_from_yaml(
      "{type: onnx_clip_text, model: m.onnx, token_embedding: m.npy, vocab: bpe.txt.gz,\n"
      " name: 'onnx:clip_vit_b32', prompt: 'a {}', context_length: 32, dimension: 512}",
      "tools.yaml");
  EXPECT_EQ(t.type, "onnx_clip_text");
  EXPECT_EQ(t.model_path, "m.onnx");
  EXPECT_EQ(t.token_embedding_path, "m.npy");
  EXPECT_EQ(t.vocab_path, "bpe.txt.gz");
  EXPECT_EQ(t.name, "onnx:clip_vit_b32");
  EXPECT_EQ(t.prompt, "a {}");
  EXPECT_EQ(t.context_length, 32);
  EXPECT_EQ(t.dimension, 512);
  // Absent keys keep the defaults (no model; VideoAgent's prompt).
  const TextEncoderConfig d = text_encoder_config_from_yaml("", "tools.yaml");
  EXPECT_EQ(d.type, "none");
  EXPECT_EQ(d.prompt, "a photo of a {}.");
  auto error = [](const std::string& yaml) {
    try {
      text_encoder_config_from_yaml(yaml, "tools.yaml");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(error("{vocabulary: bpe.txt}").find("vocabulary"), std::string::npos);
  EXPECT_NE(error("{vocabulary: bpe.txt}").find("tools.yaml"), std::string::npos);
  EXPECT_NE(error("{type: onnx_clip}").find("must be one of none, onnx_clip_text"),
            std::string::npos);
  EXPECT_NE(error("{context_length: many}").find("context_length"), std::string::npos);
}

// ---- every numeric key is range-checked at load -------------------------------------------

//! A numeric key of memory.yaml, the range its message names, and a value just below and just
//! above that range (NaN is tried for every key).
struct KeyRange {
  const char* key;  //!< dotted
  const char* range;
  const char* below;
  const char* above;
};

// The ranges config/memory.yaml documents, written out here on their own so that a change of
// the loader's table shows up as a failing row.
const KeyRange kKeyRanges[] = {
    {"lifting.border_fraction", "[0, 0.5)", "-1", "0.5"},
    {"lifting.partial_min_pixels", "[0, 16777216]", "-1", "16777217"},
    {"lifting.depth_gap", "[0, 100]", "-1", "101"},
    {"lifting.occlusion_margin", "[0, 100]", "-1", "101"},
    {"lifting.unseen_face_fraction", "(0, 1]", "0", "1.5"},
    {"lifting.face_tolerance", "(0, 100]", "0", "101"},
    {"lifting.trim_fraction", "[0, 0.5)", "-1", "0.7"},
    {"lifting.min_points", "[1, 16777216]", "0", "16777217"},
    {"lifting.min_depth", "[0, 1000]", "-1", "1001"},
    {"lifting.max_depth", "(0, 1000]", "0", "1e300"},
    {"lifting.outlier_mean_k", "[1, 1000]", "0", "1001"},
    {"lifting.outlier_stddev", "(0, 100]", "0", "101"},
    {"lifting.pixel_stride", "[1, 8192]", "0", "8193"},
    {"segmentation.pixel_stride", "[1, 8192]", "0", "8193"},
    {"segmentation.plane_distance", "(0, 100]", "0", "101"},
    {"segmentation.plane_max_iterations", "[1, 100000]", "-5", "100001"},
    {"segmentation.min_plane_fraction", "(0, 1]", "0", "1.01"},
    {"segmentation.cluster_tolerance", "(0, 100]", "0", "101"},
    {"segmentation.min_cluster_points", "[1, 16777216]", "0", "16777217"},
    {"split.depth_tolerance", "[0, 100]", "-1", "101"},
    {"split.depth_samples", "[1, 9]", "0", "10"},
    {"split.see_through_fraction", "(0, 1]", "0", "2"},
    {"split.min_depth", "(0, 1000]", "0", "1001"},
    {"split.max_depth", "(0, 1000]", "-1", "1001"},
    {"split.visual_threshold", "[0, 1]", "-1", "1.5"},
    {"split.min_crop_pixels", "[0, 16777216]", "-1", "16777217"},
    {"static_reid.iou_gate", "[0, 1]", "-1", "1.1"},
    {"static_reid.ios_gate", "[0, 1]", "-1", "1.1"},
    {"static_reid.swap_margin", "[0, 1]", "-1", "1.1"},
    {"static_reid.swap_min_observations", "[1, 1000000]", "0", "1000001"},
    {"dynamic_reid.visual_gate", "[0, 1]", "-1", "1.1"},
    {"dynamic_reid.volsim_gate", "[0, 1]", "-1", "100"},
    {"visual.clip_weight", "[0, 1]", "-1", "2"},
    {"visual.dino_weight", "[0, 1]", "-1", "2"},
    {"visual.clip_sigmoid_center", "[-1, 1]", "-1.5", "1.5"},
    {"visual.clip_sigmoid_slope", "(0, 1000]", "-1", "1001"},
    {"merge.static_window", "[1, 1000000]", "0", "1000001"},
    {"merge.dynamic_window", "[1, 1000000]", "-1", "1000001"},
    {"merge.static_rate", "(0, 1]", "0", "1.5"},
    {"merge.dynamic_rate", "(0, 1]", "-1", "1.5"},
    {"tracks.confirm_observations", "[1, 1000000]", "0", "1000001"},
    {"tracks.confirm_window_s", "(0, 3600]", "0", "3601"},
    {"tracks.carry_max_gap_s", "(0, 3600]", "-1", "3601"},
    {"tracks.carry_gate_m", "(0, 100]", "0", "101"},
    {"tracks.carry_gate_size", "[0, 100]", "-1", "101"},
    {"tracks.carry_volsim_gate", "[0, 1]", "-1", "1.5"},
    {"tracks.absent_after_frames", "[0, 1000000]", "-1", "1000001"},
    {"drift_correction.drift_m_per_sqrt_s", "[0, 10]", "-1", "11"},
    {"drift_correction.drift_deg_per_sqrt_s", "[0, 180]", "-1", "181"},
    {"drift_correction.anchor_sigma_m", "(0, 100]", "0", "101"},
    {"drift_correction.min_anchors", "[1, 1000000]", "0", "1000001"},
    {"drift_correction.anchor_min_observations", "[1, 1000000]", "0", "1000001"},
    {"drift_correction.max_residual", "(0, 100]", "0", "101"},
    {"drift_correction.restart_sigma_m", "[0, 100]", "-1", "101"},
    {"drift_correction.restart_sigma_deg", "[0, 180]", "-1", "181"},
    {"drift_correction.surface.voxel_m", "(0, 1]", "0", "1.5"},
    {"drift_correction.surface.stride_px", "[1, 64]", "0", "65"},
    {"drift_correction.surface.map_stride_px", "[1, 64]", "0", "65"},
    {"drift_correction.surface.map_min_move_m", "[0, 100]", "-1", "101"},
    {"drift_correction.surface.map_min_turn_deg", "[0, 180]", "-1", "181"},
    {"drift_correction.surface.min_depth_m", "(0, 1000]", "0", "1001"},
    {"drift_correction.surface.max_depth_m", "(0, 1000]", "0", "1001"},
    {"drift_correction.surface.iterations", "[1, 100]", "0", "101"},
    {"drift_correction.surface.gate_m", "(0, 2]", "0", "3"},
    {"drift_correction.surface.min_gate_m", "(0, 2]", "0", "3"},
    {"drift_correction.surface.max_normal_deg", "(0, 89.9]", "0", "90"},
    {"drift_correction.surface.huber_m", "(0, 100]", "0", "101"},
    {"drift_correction.surface.point_sigma_m", "(0, 100]", "0", "101"},
    {"drift_correction.surface.prior_sigma_m", "(0, 100]", "0", "101"},
    {"drift_correction.surface.prior_sigma_deg", "(0, 180]", "0", "181"},
    {"drift_correction.surface.min_constraint", "[0, 10000000]", "-1", "10000001"},
    {"drift_correction.surface.max_movable_m", "[0, 100]", "-1", "101"},
    {"drift_correction.surface.min_inliers", "[6, 10000000]", "5", "10000001"},
    {"drift_correction.surface.min_inlier_fraction", "[0, 1]", "-1", "1.5"},
    {"drift_correction.surface.deadband_m", "[0, 100]", "-1", "101"},
    {"drift_correction.surface.deadband_deg", "[0, 180]", "-1", "181"},
    {"drift_correction.surface.max_voxels", "[1, 67108864]", "0", "67108865"},
    {"dedup.iou_gate", "[0, 1]", "-1", "1.1"},
    {"dedup.ios_gate", "[0, 1]", "-1", "1.1"},
    {"relations.contact_tolerance", "[0, 100]", "-1", "101"},
    {"features.obj.input_width", "[1, 4096]", "0", "4097"},
    {"features.obj.input_height", "[1, 4096]", "-1", "4097"},
    {"features.dino.input_width", "[1, 4096]", "0", "4097"},
    {"features.dino.input_height", "[1, 4096]", "0", "4097"},
    {"features.ctx.input_width", "[1, 4096]", "0", "4097"},
    {"features.ctx.input_height", "[1, 4096]", "0", "4097"},
    {"index.cell_size", "[0.01, 100]", "0", "101"},
    {"keyframes.min_interval_s", "[0, 3600]", "-1", "3601"},
    {"keyframes.jpeg_quality", "[1, 100]", "0", "101"},
    {"keyframes.max_width", "[0, 8192]", "-1", "8193"},
    {"detector.geometry.pixel_stride", "[1, 8192]", "0", "8193"},
    {"detector.geometry.plane_distance", "(0, 100]", "0", "101"},
    {"detector.geometry.plane_max_iterations", "[1, 100000]", "0", "100001"},
    {"detector.geometry.plane_fit_stride", "[1, 8192]", "0", "8193"},
    {"detector.geometry.min_plane_fraction", "(0, 1]", "0", "1.5"},
    {"detector.geometry.min_plane_share_of_all", "[0, 1]", "-1", "1.5"},
    {"detector.geometry.max_planes", "[0, 64]", "-1", "65"},
    {"detector.geometry.max_plane_attempts", "[0, 64]", "-1", "65"},
    {"detector.geometry.support_side_fraction", "[0, 1]", "-1", "1.5"},
    {"detector.geometry.support_band", "[0, 100]", "-1", "101"},
    {"detector.geometry.support_min_evidence", "[0, 1]", "-1", "1.5"},
    {"detector.geometry.support_min_extent", "[0, 100]", "-1", "101"},
    {"detector.geometry.plane_min_component", "[0, 1]", "-1", "1.5"},
    {"detector.geometry.support_max_tilt_deg", "[0, 89]", "-1", "90"},
    {"detector.geometry.wall_min_rise", "[0, 100]", "-1", "101"},
    {"detector.geometry.cluster_tolerance", "(0, 100]", "0", "101"},
    {"detector.geometry.min_cluster_points", "[1, 16777216]", "0", "16777217"},
    {"detector.geometry.max_range", "(0, 1000]", "0", "1001"},
    {"detector.geometry.min_size", "[0, 100]", "-1", "101"},
    {"detector.geometry.max_size", "(0, 100]", "0", "101"},
    {"detector.geometry.min_mask_pixels", "[1, 16777216]", "0", "16777217"},
    {"detector.geometry.min_fill", "[0, 1]", "-1", "1.5"},
    {"detector.onnx.input_width", "[32, 4096]", "31", "4097"},
    {"detector.onnx.input_height", "[32, 4096]", "31", "4097"},
    {"detector.onnx.score_threshold", "(0, 1]", "0", "1.5"},
    {"detector.onnx.nms_iou", "(0, 1]", "0", "1.5"},
    {"detector.onnx.mask_threshold", "[0.01, 0.99]", "0", "1"},
    {"detector.onnx.max_detections", "[1, 4096]", "0", "4097"},
};

//! "a.b.c: v" as nested YAML: "a: {b: {c: v}}".
std::string nested(const std::string& key, const std::string& value) {
  const auto dot = key.find('.');
  if (dot == std::string::npos) return key + ": " + value;
  return key.substr(0, dot) + ": {" + nested(key.substr(dot + 1), value) + "}";
}

TEST(ConfigRanges, EveryNumericKeyRefusesNegativeNanAndTooLargeNamingKeyAndRange) {
  for (const KeyRange& k : kKeyRanges) {
    for (const char* bad : {k.below, ".nan", k.above}) {
      const std::string yaml = nested(k.key, bad);
      const std::string e = error_of(yaml);
      SCOPED_TRACE(yaml + " -> " + e);
      EXPECT_NE(e.find("config test.yaml: key '" + std::string(k.key) + "' must be"),
                std::string::npos);
      EXPECT_NE(e.find(std::string(" in ") + k.range + ", got " + bad), std::string::npos);
    }
  }
  // Integers refuse fractions with the same message; lists check every item.
  EXPECT_NE(error_of("merge: {static_window: 2.5}")
                .find("'merge.static_window' must be an integer in [1, 1000000], got 2.5"),
            std::string::npos);
  EXPECT_NE(error_of("features: {obj: {mean: [0.5, .nan, 0.5]}}")
                .find("'features.obj.mean' item 1 must be a number in [0, 1], got .nan"),
            std::string::npos);
  EXPECT_NE(error_of("features: {dino: {std: [0.2, 0.2, 0]}}")
                .find("'features.dino.std' item 2 must be a number in (0, 1], got 0"),
            std::string::npos);
}

TEST(ConfigRanges, TheBoundsThemselvesLoad) {
  EXPECT_EQ(error_of("static_reid: {iou_gate: 0, ios_gate: 1}\nvisual: {clip_sigmoid_center: -1}"),
            "");
  EXPECT_EQ(error_of("lifting: {outlier_mean_k: 1, trim_fraction: 0.49}\n"
                     "segmentation: {plane_max_iterations: 100000}\nindex: {cell_size: 0.01}"),
            "");
  const UpdaterConfig c = updater_config_from_yaml("dynamic_reid: {volsim_gate: 1}", "t");
  EXPECT_EQ(c.dynamic_reid.volsim_gate, 1.0);
}

TEST(ConfigRanges, AConfigBuiltInCodeIsHeldToTheSameRanges) {
  UpdaterConfig c;
  c.static_reid.iou_gate = std::nan("");
  try {
    c.validate();
    ADD_FAILURE() << "a NaN gate was accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "static_reid.iou_gate must be in [0, 1], got nan");
  }
  c = UpdaterConfig{};
  c.lifting.outlier_mean_k = 0;
  EXPECT_THROW(MemoryUpdater{c}, InputError);
  c = UpdaterConfig{};
  c.segmentation.plane_max_iterations = -3;
  EXPECT_THROW(MemoryUpdater{c}, InputError);
}

//! Dotted keys of the numeric scalars of a YAML map.
void numeric_keys(const YAML::Node& n, const std::string& prefix, std::set<std::string>& out) {
  for (const auto& kv : n) {
    const std::string key = prefix + kv.first.as<std::string>();
    if (kv.second.IsMap()) {
      numeric_keys(kv.second, key + ".", out);
    } else if (kv.second.IsScalar()) {
      double v;
      if (YAML::convert<double>::decode(kv.second, v) &&
          kv.second.Tag() != "tag:yaml.org,2002:bool")
        out.insert(key);
    }
  }
}

TEST(ConfigRanges, EveryNumericKeyOfTheShippedFileIsInTheTable) {
  std::set<std::string> shipped;
  numeric_keys(YAML::LoadFile(std::string(POM_SOURCE_DIR) + "/config/memory.yaml"), "", shipped);
  EXPECT_GT(shipped.size(), 60u);
  std::set<std::string> table;
  for (const KeyRange& k : kKeyRanges) table.insert(k.key);
  for (const std::string& k : shipped) EXPECT_TRUE(table.count(k)) << k << " has no row";
}

}  // namespace
}  // namespace pom
