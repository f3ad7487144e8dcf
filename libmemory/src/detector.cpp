#include "pom/memory/detector.hpp"

#include <algorithm>
#include <cmath>

#include "pom/memory/errors.hpp"
#include "pom/memory/geometry_detector.hpp"
#include "pom/memory/onnx_detector.hpp"

namespace pom {
namespace {

class OracleDetector final : public Detector {
 public:
  const std::string& name() const override { return name_; }
  std::vector<Detection> detect(const FrameInput& frame) override { return frame.detections; }

 private:
  std::string name_ = "oracle";
};

class GeometryDetector final : public Detector {
 public:
  explicit GeometryDetector(const GeometryDetectorConfig& config) : config_(config) {
    config_.validate();
  }
  const std::string& name() const override { return name_; }
  std::vector<Detection> detect(const FrameInput& frame) override {
    return detect_geometry(frame, config_);
  }

 private:
  GeometryDetectorConfig config_;
  std::string name_ = "geometry";
};

//! "auto" on a stream whose source is unknown: geometry until a frame carries detections, the
//! oracle from then on (a labelled recording whose first frames see nothing is not mixed with
//! geometry detections afterwards).
class AutoDetector final : public Detector {
 public:
  explicit AutoDetector(const GeometryDetectorConfig& config) : geometry_(config) {}
  const std::string& name() const override { return labelled_ ? oracle_.name() : name_; }
  std::vector<Detection> detect(const FrameInput& frame) override {
    if (!frame.detections.empty()) labelled_ = true;
    return labelled_ ? oracle_.detect(frame) : geometry_.detect(frame);
  }

 private:
  OracleDetector oracle_;
  GeometryDetector geometry_;
  bool labelled_ = false;
  std::string name_ = "auto (geometry until a frame carries detections)";
};

}  // namespace

std::vector<std::string> detector_types() { return {"auto", "oracle", "geometry", "onnx"}; }

void DetectorConfig::validate() const {
  const std::vector<std::string> types = detector_types();
  if (std::find(types.begin(), types.end(), type) == types.end()) {
    throw InputError("detector.type must be one of auto, oracle, geometry, onnx, got '" + type +
                     "'");
  }
  if (type == "auto" || type == "geometry") geometry.validate();
  if (type == "onnx") onnx.validate();
}

std::unique_ptr<Detector> make_detector(const DetectorConfig& config,
                                        std::optional<bool> source_has_detections) {
  config.validate();
  std::string type = config.type;
  if (type == "auto" && source_has_detections)
    type = *source_has_detections ? "oracle" : "geometry";
  if (type == "oracle") return std::make_unique<OracleDetector>();
  if (type == "geometry") return std::make_unique<GeometryDetector>(config.geometry);
  if (type == "onnx") return make_onnx_detector(config.onnx);
  return std::make_unique<AutoDetector>(config.geometry);
}

}  // namespace pom
