// bench_detector: per-frame time of each detector backend and image encoder on the frames of a
// dataset folder (640x480 for the TUM sequences), one thread; run it pinned to one core:
//   taskset -c 0 build/tests/bench/bench_detector --dataset DIR [--frames N]
//       [--config FILE]   (engine config: its detector.onnx and features.* sections are timed
//                          too when they name model files)
// Prints median and p90 per frame (detectors) or per call (encoders: a 160x120 crop at the
// image centre, the OBJ / DINO slots' input, and the whole frame, the CTX slot's).

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "pom/io/dataset.hpp"
#include "pom/memory/config.hpp"
#include "pom/memory/detector.hpp"
#include "pom/memory/image_encoder.hpp"

namespace {

struct Args {
  std::string dataset, config;
  int frames = 30;
};

void report(const std::string& what, std::vector<double> ms) {
  std::sort(ms.begin(), ms.end());
  std::printf("%-44s median %8.2f ms  p90 %8.2f ms  (%zu runs)\n", what.c_str(), ms[ms.size() / 2],
              ms[std::min(ms.size() - 1, ms.size() * 9 / 10)], ms.size());
}

double time_ms(const std::function<void()>& f) {
  const auto t0 = std::chrono::steady_clock::now();
  f();
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i];
    if (k == "--dataset")
      a.dataset = argv[i + 1];
    else if (k == "--config")
      a.config = argv[i + 1];
    else if (k == "--frames")
      a.frames = std::max(1, std::atoi(argv[i + 1]));
    else {
      std::fprintf(stderr, "bench_detector: unknown option %s\n", k.c_str());
      return 2;
    }
  }
  if (a.dataset.empty()) {
    std::fprintf(stderr, "usage: bench_detector --dataset DIR [--frames N] [--config FILE]\n");
    return 2;
  }
  try {
    const pom::UpdaterConfig config =
        a.config.empty() ? pom::UpdaterConfig{} : pom::load_updater_config(a.config);
    const pom::Dataset dataset = pom::Dataset::open(a.dataset);
    std::vector<pom::FrameInput> frames;
    for (std::size_t i = 0; i < dataset.size() && int(frames.size()) < a.frames; ++i) {
      frames.push_back(dataset.load(i));
    }
    std::printf("bench_detector: %zu frames of %s, %dx%d\n", frames.size(), a.dataset.c_str(),
                dataset.intrinsics().width, dataset.intrinsics().height);
    pom::DetectorConfig geometry = config.detector;
    geometry.type = "geometry";
    std::vector<std::pair<std::string, pom::DetectorConfig>> detectors = {{"geometry", geometry}};
    if (!config.detector.onnx.model_path.empty()) {
      pom::DetectorConfig onnx = config.detector;
      onnx.type = "onnx";
      detectors.emplace_back("onnx " + onnx.onnx.model_path, onnx);
    }
    for (const auto& [name, c] : detectors) {
      const std::unique_ptr<pom::Detector> d = pom::make_detector(c);
      std::vector<double> ms;
      std::size_t found = 0;
      for (const pom::FrameInput& f : frames) {
        ms.push_back(time_ms([&] { found += d->detect(f).size(); }));
      }
      report("detector " + name + " (" + std::to_string(found / frames.size()) + " per frame)", ms);
    }
    for (const auto& [slot, e] :
         {std::pair{"obj", config.obj_encoder}, std::pair{"dino", config.dino_encoder},
          std::pair{"ctx", config.ctx_encoder}}) {
      const std::unique_ptr<pom::ImageEncoder> enc = pom::make_encoder(e);
      std::vector<double> crop_ms, frame_ms;
      for (const pom::FrameInput& f : frames) {
        const cv::Mat crop = f.rgb(cv::Rect(f.rgb.cols / 2 - 80, f.rgb.rows / 2 - 60, 160, 120));
        crop_ms.push_back(time_ms([&] { enc->encode(crop); }));
        frame_ms.push_back(time_ms([&] { enc->encode(f.rgb); }));
      }
      report(std::string(slot) + " " + enc->model_name() + ", 160x120 crop", crop_ms);
      report(std::string(slot) + " " + enc->model_name() + ", whole frame", frame_ms);
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_detector: %s\n", e.what());
    return 1;
  }
}
