#include "pom/memory/config.hpp"

#include <gtest/gtest.h>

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
      error_of("lifting: {trim_fraction: lots}").find("'lifting.trim_fraction' has the wrong type"),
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

}  // namespace
}  // namespace pom
