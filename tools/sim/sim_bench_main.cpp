// pom_sim_bench [--frames N] [--width W] [--height H] [--seed S] [--scenario NAME]: rendering
// speed of the apartment simulator on one core (run it under `taskset -c 0`). Renders the
// first N frames of a scenario's camera path and prints frames per second, the time per frame
// (median, p95), the ray tests per pixel, and for comparison the cost of the oracle detections
// and of encoding the PNGs pom_sim writes.
#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <iomanip>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <optional>
#include <string>
#include <vector>

#include "pom/options/option_set.hpp"
#include "pom/sim/renderer.hpp"
#include "pom/sim/scenario.hpp"
#include "pom/sim/simulator.hpp"

int main(int argc, char** argv) {
  using namespace pom::sim;
  int frames = 150, width = 640, height = 480;
  std::uint64_t seed = 11;
  std::string scenario = "static_walkthrough";
  pom::options::OptionSet opts("pom_sim_bench",
                               "Rendering speed of the apartment simulator on one core (run it "
                               "under taskset -c 0).");
  opts.add_cli_only("frames", frames, "frames of the camera path to render (>= 1)");
  opts.add_cli_only("width", width, "image width, pixels (>= 32)");
  opts.add_cli_only("height", height, "image height, pixels (>= 24)");
  opts.add_cli_only("seed", seed, "apartment seed");
  opts.add_cli_only("scenario", scenario, "scripted scenario");
  opts.plain_messages([](const std::string& arg) { return "unknown argument " + arg; });
  opts.check([&] {
    using pom::options::OptionError;
    if (frames < 1) throw OptionError("--frames must be >= 1");
    if (width < 32) throw OptionError("--width must be >= 32");
    if (height < 24) throw OptionError("--height must be >= 24");
    if (!find_scenario(scenario))
      throw OptionError("--scenario: unknown scenario '" + scenario + "'");
  });
  if (const std::optional<int> code = opts.parse(argc, argv)) return *code;
  using Clock = std::chrono::steady_clock;
  const Apartment apt = generate_apartment(seed);
  const Script script = build_script(apt, scenario, seed);
  const World world(apt, script);
  const pom::Intrinsics K = pom::Intrinsics::from_hfov(width, height, 70.0 * M_PI / 180.0);
  frames = std::min(frames, script.frames());
  std::vector<double> ms;
  double det_s = 0, png_s = 0;
  long long tests = 0, prims = 0;
  std::vector<Primitive> scene;
  for (int f = 0; f < frames; ++f) {
    world.primitives(f, scene);
    RenderStats st;
    const auto t0 = Clock::now();
    const Render r = render_primitives(scene, K, script.camera[f].pose, {}, &st);
    const auto t1 = Clock::now();
    ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    tests += st.ray_tests;
    prims += st.primitives_drawn;
    std::vector<int> ids;
    const auto dets = oracle_detections_with_ids(r, apt, 100 * width * height / (640 * 480), ids);
    const auto t2 = Clock::now();
    det_s += std::chrono::duration<double>(t2 - t1).count();
    if (f % 10 == 0) {  // PNG cost, sampled
      std::vector<uchar> buf;
      const std::vector<int> params = {cv::IMWRITE_PNG_COMPRESSION, 1};
      cv::Mat mm;
      r.depth.convertTo(mm, CV_16UC1, 1000.0);
      cv::imencode(".png", r.rgb, buf, params);
      cv::imencode(".png", mm, buf, params);
      for (const auto& d : dets) cv::imencode(".png", d.mask, buf, params);
      png_s += 10 * std::chrono::duration<double>(Clock::now() - t2).count();
    }
  }
  std::vector<double> sorted = ms;
  std::sort(sorted.begin(), sorted.end());
  double total = 0;
  for (double x : ms) total += x;
  std::cout << std::fixed << std::setprecision(2) << "pom_sim_bench: " << scenario << " seed "
            << seed << ", " << frames << " frames at " << width << "x" << height << ", "
            << scene.size() << " primitives in the scene\n"
            << "  render: " << 1000.0 * frames / total << " frames/s, median "
            << sorted[sorted.size() / 2] << " ms, p95 "
            << sorted[std::size_t(0.95 * (sorted.size() - 1))] << " ms, max " << sorted.back()
            << " ms\n"
            << "  " << double(prims) / frames << " primitives drawn per frame, "
            << double(tests) / (double(frames) * width * height) << " ray tests per pixel\n"
            << "  oracle detections: " << 1000.0 * det_s / frames
            << " ms/frame; PNG encoding (rgb, depth, masks, level 1): " << 1000.0 * png_s / frames
            << " ms/frame\n";
  return 0;
}
