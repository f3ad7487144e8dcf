#pragma once
// Image feature extractors for the OBJ / DINO / CTX features (Appendix A, C.1). Each backend
// names the model it is, and that name is stamped on every feature it makes.

#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "pom/memory/feature.hpp"

namespace pom {

class ImageEncoder {
 public:
  virtual ~ImageEncoder() = default;
  //! Name stamped on the features, e.g. "builtin_color_v1" or "onnx:clip_vit_b32".
  virtual const std::string& model_name() const = 0;
  virtual int dimension() const = 0;
  //! Feature of a BGR (CV_8UC3) image or crop. Throws InputError on an empty or wrong-type image.
  virtual Feature encode(const cv::Mat& bgr) const = 0;
};

struct EncoderConfig {
  //! Backend: "builtin_color" (colour layout descriptor, the CLIP-slot default),
  //! "builtin_appearance" (Lab colour histogram plus the texture descriptor, the DINO-slot
  //! default), "builtin_texture" (gradient texture descriptor), or "onnx" (any image model
  //! through OpenCV DNN).
  std::string type = "builtin_color";
  std::string model_path;  //!< onnx: the .onnx file
  std::string name;        //!< onnx: model name for the features (default: file stem)
  int input_width = 224, input_height = 224;         //!< onnx: network input size
  std::vector<double> mean = {0.485, 0.456, 0.406};  //!< onnx: per-channel, RGB order, 0..1 scale
  std::vector<double> stddev = {0.229, 0.224, 0.225};
  bool swap_rb = true;  //!< onnx: feed RGB (true) or BGR
  std::string output;   //!< onnx: output layer name (default: the last)
  //! onnx: the image is resized so that the input box covers it, then centre-cropped to the box;
  //! the box spans this fraction of the resized shorter side. 1.0 is CLIP's Resize(224) +
  //! CenterCrop(224); 0.875 is DINOv2's Resize(256) + CenterCrop(224). Must be in (0, 1].
  double crop_fraction = 1.0;
  //! onnx: which part of the output is the feature: "all" (the output flattened: CLIP's image
  //! embedding [1, D]) or "cls" (row 0 of a [1, T, D] token output: ViT / DINOv2's class token).
  std::string token = "all";
  //! onnx: the feature size the model must give (0: whatever it gives); checked at start.
  int dimension = 0;

  //! A built-in backend (no model file) of `type`.
  static EncoderConfig builtin(std::string type) {
    EncoderConfig c;
    c.type = std::move(type);
    return c;
  }
};

//! Sets the preprocessing (input size, crop, mean / std, channel order) and the output token
//! of a known model: "clip" (OpenAI CLIP and open_clip ViT image towers: Resize(224, shorter
//! side) + CenterCrop(224), CLIP's mean (0.48145466, 0.4578275, 0.40821073) and std
//! (0.26862954, 0.26130258, 0.27577711), RGB, the [1, D] embedding) or "dinov2" (torch hub /
//! Hugging Face DINOv2: Resize(256) + CenterCrop(224), ImageNet mean (0.485, 0.456, 0.406) and
//! std (0.229, 0.224, 0.225), RGB, the class token of [1, T, D]). Throws InputError on another
//! name. The YAML key `preset` calls it before the slot's other keys are read.
void apply_encoder_preset(EncoderConfig& config, const std::string& preset);

//! Builds the backend named by config.type. Throws InputError on an unknown type or a model
//! file that cannot be loaded (naming the file and OpenCV's reason).
std::unique_ptr<ImageEncoder> make_encoder(const EncoderConfig& config);

//! Names accepted by make_encoder.
std::vector<std::string> encoder_types();

}  // namespace pom
