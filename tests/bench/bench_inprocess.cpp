// bench_inprocess: the in-process side of tests/bench/bench_realtime.sh. pom_offline's loop
// (detector, MemoryUpdater::process with the SQLite store, one store group per frame) over a
// dataset folder whose frames are all decoded first, so that the figures are the pipeline's
// and not the PNG decoder's: the same decoded frames the node graph gets from pom_replay.
// Prints one JSON object: frames, CPU seconds of the loop (user + system, /proc/self/stat),
// wall seconds, CPU per frame, objects and memory version at the end.
//   bench_inprocess --dataset DIR --out DIR [--max-frames N]

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include "pom/io/dataset.hpp"
#include "pom/memory/detector.hpp"
#include "pom/memory/errors.hpp"
#include "pom/memory/memory_updater.hpp"
#include "pom/memory/object_store.hpp"

namespace {

//! User + system CPU seconds of this process, as a benchmark reads other processes' from
//! /proc/PID/stat.
double cpu_seconds() {
  std::ifstream in("/proc/self/stat");
  const std::string stat((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::istringstream fields(stat.substr(stat.rfind(')') + 2));
  std::string skip;
  for (int i = 3; i < 14; ++i) fields >> skip;
  unsigned long long utime = 0, stime = 0;
  fields >> utime >> stime;
  return double(utime + stime) / double(sysconf(_SC_CLK_TCK));
}

}  // namespace

int main(int argc, char** argv) {
  std::string dataset_dir, out_dir;
  long max_frames = -1;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--dataset") {
      dataset_dir = argv[i + 1];
    } else if (a == "--out") {
      out_dir = argv[i + 1];
    } else if (a == "--max-frames") {
      max_frames = std::stol(argv[i + 1]);
    } else {
      std::cerr << "usage: bench_inprocess --dataset DIR --out DIR [--max-frames N]\n";
      return 2;
    }
  }
  if (dataset_dir.empty() || out_dir.empty()) {
    std::cerr << "usage: bench_inprocess --dataset DIR --out DIR [--max-frames N]\n";
    return 2;
  }
  try {
    const pom::Dataset ds = pom::Dataset::open(dataset_dir);
    const std::size_t n =
        max_frames >= 0 ? std::min<std::size_t>(ds.size(), std::size_t(max_frames)) : ds.size();
    std::vector<pom::FrameInput> frames;
    frames.reserve(n);
    for (std::size_t i = 0; i < n; ++i) frames.push_back(ds.load(i));
    bool labelled = false;
    for (const pom::FrameInput& f : frames) labelled = labelled || !f.detections.empty();
    const pom::UpdaterConfig config;  // the built-in values, as the graph's nodes without --engine
    const std::unique_ptr<pom::Detector> detector = pom::make_detector(config.detector, labelled);
    std::filesystem::create_directories(out_dir);
    const std::string db = (std::filesystem::path(out_dir) / "memory.db").string();
    pom::ObjectStore store(db, pom::ObjectStore::OpenMode::kReplace);
    pom::Memory memory(config.index);
    pom::MemoryUpdater updater(config);
    const double cpu0 = cpu_seconds();
    const auto t0 = std::chrono::steady_clock::now();
    std::size_t done = 0;
    for (pom::FrameInput& f : frames) {
      pom::ObjectStore::Group group(store);
      f.detections = detector->detect(f);
      updater.process(f, memory, &store);
      group.commit();
      ++done;
    }
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double cpu = cpu_seconds() - cpu0;
    std::printf(
        "{\"frames\": %zu, \"cpu_s\": %.3f, \"wall_s\": %.3f, \"cpu_ms_per_frame\": %.3f, "
        "\"objects\": %zu, \"memory_version\": %llu}\n",
        done, cpu, wall, done ? 1000.0 * cpu / double(done) : 0.0, memory.size(),
        static_cast<unsigned long long>(memory.version()));
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "bench_inprocess: " << e.what() << "\n";
    return 1;
  }
}
