// libFuzzer target: the dataset reader (libmemory/io). A small valid dataset folder in the
// "pom" layout is made once; each input replaces one of its text files (the first byte picks
// which: detections.jsonl, poses.txt, rgb.txt, depth.txt, intrinsics.yaml) and the folder is
// opened and every frame loaded. The only allowed failure is an InputError.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <string>

#include "pom/io/dataset.hpp"
#include "pom/memory/errors.hpp"

namespace {

namespace fs = std::filesystem;

const char* const kFiles[] = {"detections.jsonl", "poses.txt", "rgb.txt", "depth.txt",
                              "intrinsics.yaml"};

void write(const fs::path& p, const std::string& text) {
  std::ofstream(p, std::ios::binary | std::ios::trunc) << text;
}

// The valid contents, restored after each input.
std::string original(const std::string& name) {
  if (name == "detections.jsonl") {
    return "{\"frame\": 0, \"detections\": [{\"category\": \"mug\", \"score\": 0.9, "
           "\"box\": [1, 1, 3, 2], \"mask\": \"masks/m.png\"}]}\n"
           "{\"frame\": 1, \"detections\": [{\"category\": \"book\", \"box\": [0, 0, 2, 2]}]}\n";
  }
  if (name == "poses.txt") return "0.0 0 0 1 0 0 0 1\n0.1 0.1 0 1 0 0 0 1\n";
  if (name == "rgb.txt") return "0.0 rgb/0.png\n0.1 rgb/1.png\n";
  if (name == "depth.txt") return "0.0 depth/0.png\n0.1 depth/1.png\n";
  return "width: 8\nheight: 6\ndepth_scale: 1000\nfx: 8\nfy: 8\ncx: 4\ncy: 3\n";
}

const fs::path& dataset_dir() {
  static const fs::path dir = [] {
    char tmpl[] = "/tmp/pom-fuzz-dataset-XXXXXX";
    const fs::path d = ::mkdtemp(tmpl);
    fs::create_directories(d / "rgb");
    fs::create_directories(d / "depth");
    fs::create_directories(d / "masks");
    for (const char* i : {"0", "1"}) {
      cv::imwrite((d / "rgb" / (std::string(i) + ".png")).string(),
                  cv::Mat(6, 8, CV_8UC3, cv::Scalar(10, 20, 30)));
      cv::imwrite((d / "depth" / (std::string(i) + ".png")).string(),
                  cv::Mat(6, 8, CV_16UC1, cv::Scalar(1500)));
    }
    cv::Mat mask(6, 8, CV_8UC1, cv::Scalar(0));
    mask(cv::Rect(1, 1, 3, 2)).setTo(255);
    cv::imwrite((d / "masks" / "m.png").string(), mask);
    for (const char* f : kFiles) write(d / f, original(f));
    std::atexit([] { fs::remove_all(dataset_dir()); });
    return d;
  }();
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const fs::path& dir = dataset_dir();
  const std::string file = kFiles[data[0] % (sizeof(kFiles) / sizeof(kFiles[0]))];
  write(dir / file, std::string(reinterpret_cast<const char*>(data + 1), size - 1));
  try {
    const pom::Dataset d = pom::Dataset::open(dir.string());
    for (std::size_t i = 0; i < d.size() && i < 4; ++i) {
      try {
        (void)d.load(i);
      } catch (const pom::InputError&) {
      }
    }
  } catch (const pom::InputError&) {
  }
  write(dir / file, original(file));
  return 0;
}
