#pragma once
// Streaming writer of a dataset folder in POM's layout (pom/io/dataset.hpp):
// rgb/, depth/ (16-bit millimetres, depth_scale 1000), masks/, rgb.txt, depth.txt, poses.txt,
// intrinsics.yaml, detections.jsonl. Frames are written one at a time, so a long simulated
// sequence never has to be held in memory.

#include <fstream>
#include <string>
#include <vector>

#include "pom/memory/camera.hpp"
#include "pom/memory/frame.hpp"

namespace pom {

class DatasetWriter {
 public:
  //! Creates the folder and its index files and writes intrinsics.yaml. `png_compression` is
  //! OpenCV's IMWRITE_PNG_COMPRESSION (0-9; -1 keeps OpenCV's default). Throws
  //! std::runtime_error on I/O failure.
  DatasetWriter(const std::string& dir, const Intrinsics& K, int png_compression = -1);
  //! Writes one frame. With `instances` (one per detection), each detection gets an
  //! "instance": id key (the reader ignores unknown keys).
  void write(const FrameInput& frame, const std::vector<int>* instances = nullptr);
  //! Flushes the index files; throws std::runtime_error when a write failed.
  void close();

 private:
  std::string dir_;
  std::vector<int> png_params_;
  std::ofstream rgb_txt_, depth_txt_, poses_, dets_;
};

//! Writes frames as a dataset folder in POM's layout (rgb/, depth/ as 16-bit millimetres,
//! masks/, rgb.txt, depth.txt, poses.txt, intrinsics.yaml, detections.jsonl). Throws
//! std::runtime_error on I/O failure.
void write_dataset(const std::string& dir, const Intrinsics& K,
                   const std::vector<FrameInput>& frames);

}  // namespace pom
