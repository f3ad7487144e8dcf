// Runs one frame through the installed engine: a 40 cm box seen by a camera at 2 m.
#include <cstdio>

#include "pom/memory/memory_updater.hpp"

int main() {
  pom::FrameInput f;
  f.frame_id = 0;
  f.intrinsics = pom::Intrinsics::from_hfov(64, 48, 1.2);
  f.pose = pom::look_at({0, -2, 0.2}, {0, 0, 0.2});
  f.depth = cv::Mat(48, 64, CV_32FC1, cv::Scalar(2.0f));
  f.rgb = cv::Mat(48, 64, CV_8UC3, cv::Scalar(30, 120, 200));
  pom::Detection d;
  d.category = "box";
  d.box = cv::Rect(16, 12, 32, 24);
  d.mask = cv::Mat(48, 64, CV_8UC1, cv::Scalar(0));
  d.mask(d.box).setTo(255);
  f.detections.push_back(d);
  pom::Memory memory;
  pom::MemoryUpdater engine{pom::UpdaterConfig{}};
  const pom::FrameReport report = engine.process(f, memory);
  for (const auto& [why, n] : report.rejected) std::printf("rejected %d: %s\n", n, why.c_str());
  std::printf("%zu object(s), %d created\n", memory.size(), report.created);
  return memory.size() == 1 ? 0 : 1;
}
