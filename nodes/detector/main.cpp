// pom_detector: the node class Detector is in detector_node.hpp; this is its process.
#include "detector_node.hpp"

int main(int argc, char** argv) {
  return pom::node::run_node<pom::node::Detector>(
      argc, argv, "detector",
      "Detector: publishes the detections of each frame on pom/detections (oracle, geometry or "
      "onnx backend).");
}
