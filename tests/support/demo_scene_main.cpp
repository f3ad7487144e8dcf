// pom_demo_scene --out DIR [--width W --height H]: writes the built-in demo scene as a dataset
// folder (see demo_scene.hpp) and its ground truth as DIR/ground_truth.txt.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>

#include "demo_scene.hpp"
#include "pom/io/dataset_writer.hpp"

int main(int argc, char** argv) {
  std::string out;
  int width = 640, height = 480;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::cerr << "pom_demo_scene: " << a << " needs a value\n";
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--out") {
      out = value();
    } else if (a == "--width") {
      width = std::atoi(value().c_str());
    } else if (a == "--height") {
      height = std::atoi(value().c_str());
    } else {
      std::cerr << "usage: pom_demo_scene --out DIR [--width W] [--height H]\n";
      return a == "--help" ? 0 : 2;
    }
  }
  if (out.empty() || width < 64 || height < 48) {
    std::cerr << "usage: pom_demo_scene --out DIR [--width W >= 64] [--height H >= 48]\n";
    return 2;
  }
  try {
    const auto seq = pom::test::make_demo_sequence(width, height);
    pom::write_dataset(out, seq.intrinsics, seq.frames);
    std::ofstream gt(std::filesystem::path(out) / "ground_truth.txt");
    gt << "# instance category before(min max) after(min max); moved instance "
       << seq.moved_instance << " at frame " << seq.move_frame << "\n";
    for (const auto& o : seq.objects) {
      gt << o.instance << " " << o.category << " " << o.box_before.min.transpose() << " "
         << o.box_before.max.transpose() << " " << o.box_after.min.transpose() << " "
         << o.box_after.max.transpose() << "\n";
    }
    std::cout << "pom_demo_scene: wrote " << seq.frames.size() << " frames (" << width << "x"
              << height << ") to " << out << "; the " << seq.objects[seq.moved_instance - 1].category
              << " moves at frame " << seq.move_frame << "\n";
  } catch (const std::exception& e) {
    std::cerr << "pom_demo_scene: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
