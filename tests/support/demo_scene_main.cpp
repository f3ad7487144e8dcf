// pom_demo_scene --out DIR [--width W --height H]: writes the built-in demo scene as a dataset
// folder (see demo_scene.hpp) and its ground truth as DIR/ground_truth.txt.
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <string>

#include "demo_scene.hpp"
#include "pom/io/dataset_writer.hpp"
#include "pom/options/option_set.hpp"

int main(int argc, char** argv) {
  std::string out;
  int width = 640, height = 480;
  pom::options::OptionSet opts("pom_demo_scene",
                               "Writes the built-in demo scene as a dataset folder and its ground "
                               "truth as OUT/ground_truth.txt.");
  opts.app().option_defaults()->multi_option_policy(
      CLI::MultiOptionPolicy::TakeLast);  // as before: the last one wins
  opts.add_cli_only("out", out, "output folder (required)")->type_name("DIR");
  opts.add_cli_only("width", width, "image width, pixels (>= 64)");
  opts.add_cli_only("height", height, "image height, pixels (>= 48)");
  opts.plain_messages([](const std::string& arg) { return "unknown argument " + arg; });
  opts.check([&] {
    using pom::options::OptionError;
    if (out.empty()) throw OptionError("--out is required");
    if (width < 64) throw OptionError("--width must be >= 64");
    if (height < 48) throw OptionError("--height must be >= 48");
  });
  if (const std::optional<int> code = opts.parse(argc, argv)) return *code;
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
              << height << ") to " << out << "; the "
              << seq.objects[seq.moved_instance - 1].category << " moves at frame "
              << seq.move_frame << "\n";
  } catch (const std::exception& e) {
    std::cerr << "pom_demo_scene: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
