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

  //! A built-in backend (no model file) of `type`.
  static EncoderConfig builtin(std::string type) {
    EncoderConfig c;
    c.type = std::move(type);
    return c;
  }
};

//! Builds the backend named by config.type. Throws InputError on an unknown type or a model
//! file that cannot be loaded (naming the file and OpenCV's reason).
std::unique_ptr<ImageEncoder> make_encoder(const EncoderConfig& config);

//! Names accepted by make_encoder.
std::vector<std::string> encoder_types();

}  // namespace pom
