// bench_view: the browser view at N objects in headless chromium. bench_tools writes a synthetic
// memory of N objects (an apartment of 20 x 20 m, furniture with small objects on it, relations)
// to a store, a memory owner reloads it and publishes it on pom/object, pom_view serves it, and
// chromium (headless; without a GPU its WebGL runs on SwiftShader, on the CPU) opens the page.
// Prints how long until the page held all N objects, and the page's frame rate over a few
// seconds while it draws them (orbiting the camera, so that every frame is drawn anew).
//   bench_view [--objects 10000] [--seconds 5] [--domain 105] [--screenshot PNG] [--store DB]
// --store serves a copy of an existing memory.db instead (e.g. out/demo/memory.db of the demo:
// how the README's picture is taken).
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <thread>

#include "pom/memory/store_reader.hpp"
#include "process.hpp"
#include "temp_dir.hpp"
#include "webdriver.hpp"

namespace {

using namespace pom::test;
using namespace std::chrono_literals;

struct Args {
  int objects = 10000;
  int seconds = 5;
  int domain = 105;
  std::string screenshot, store;
};

Args parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i];
    if (k == "--objects") {
      a.objects = std::atoi(argv[i + 1]);
    } else if (k == "--seconds") {
      a.seconds = std::atoi(argv[i + 1]);
    } else if (k == "--domain") {
      a.domain = std::atoi(argv[i + 1]);
    } else if (k == "--store") {
      a.store = argv[i + 1];
    } else if (k == "--screenshot") {
      a.screenshot = argv[i + 1];
    } else {
      std::fprintf(stderr, "bench_view: unknown option %s\n", k.c_str());
      std::exit(2);
    }
  }
  return a;
}

}  // namespace

int main(int argc, char** argv) {
  const Args a = parse(argc, argv);
  if (const std::string missing = browser_missing(); !missing.empty()) {
    std::fprintf(stderr, "bench_view: %s\n", missing.c_str());
    return 2;
  }
  TempDir dir("bench_view");
  const std::string db = dir / "memory.db";
  std::size_t objects = std::size_t(a.objects);
  if (!a.store.empty()) {
    std::filesystem::copy_file(a.store, db);
    objects = pom::StoreReader(db).load().entries.size();
  } else if (run(POM_BENCH_DIR "/bench_tools",
                 {"--objects", std::to_string(a.objects), "--frames", "100", "--calls", "1",
                  "--only", "inventory", "--keep-db", db},
                 dir / "bench_tools.log", std::chrono::seconds(600)) != 0) {
    std::fprintf(stderr, "bench_view: bench_tools failed (%s)\n",
                 (dir / "bench_tools.log").c_str());
    return 1;
  }
  const std::string d = std::to_string(a.domain);
  Process owner(bin("pom_memory_owner"), {"--db", db, "--domain", d}, dir / "owner.log");
  Process view(bin("pom_view"),
               {"--domain", d, "--port", "0", "--port-file", dir / "port", "--store", db},
               dir / "view.log");
  const int port = read_port(dir / "port", 20s);
  if (port == 0) {
    std::fprintf(stderr, "bench_view: pom_view did not start\n");
    return 1;
  }
  Browser browser(dir.str());
  const auto t0 = std::chrono::steady_clock::now();
  browser.open("http://127.0.0.1:" + std::to_string(port) + "/");
  nlohmann::json last;
  const std::string all = "return pomView.count === " + std::to_string(objects) +
                          " && pomView.instances === " + std::to_string(objects) + ";";
  if (!browser.wait_for(all, 180s, &last)) {
    std::fprintf(stderr, "bench_view: the page holds %s objects after 180 s\n",
                 browser.eval("return pomView.count;").dump().c_str());
    return 1;
  }
  const double load_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!a.screenshot.empty()) {
    std::this_thread::sleep_for(1s);  // the keyframe thumbnail
    cv::imwrite(a.screenshot, browser.screenshot());
  }
  // Orbit the camera: every frame redraws all the boxes and moves every label.
  browser.eval(
      "const loop = () => { pomView.orbit(performance.now() / 3000); "
      "requestAnimationFrame(loop); }; requestAnimationFrame(loop); return true;");
  std::this_thread::sleep_for(2s);  // warm-up
  double sum = 0, worst = 1e9;
  for (int s = 0; s < a.seconds; ++s) {
    std::this_thread::sleep_for(1s);
    const double fps = browser.eval("return pomView.fps;").get<double>();
    sum += fps;
    worst = std::min(worst, fps);
  }
  std::printf(
      "bench_view: %d objects, page loaded in %.1f s; %.1f frames/s mean, %.1f worst second "
      "(headless chromium, WebGL on SwiftShader, %s labels)\n",
      int(objects), load_s, sum / a.seconds, worst,
      browser.eval("return String(pomView.labels);").get<std::string>().c_str());
  return 0;
}
