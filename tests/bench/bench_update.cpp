// bench_update: one frame's memory update (Algorithm 4: lift 20 masks at 640x480, split,
// re-ID, merge, dedup, relations) against a memory of N objects. N is the benchmark argument.
//   bench_update [--benchmark_format=json] [--benchmark_filter=...]
// Counters: p50_ms / p99_ms per frame, kB_per_1k_objects (heap the N objects take, per
// thousand, entries + index), peak_rss_MB (of the whole process so far), in_view (objects in
// the view frustum, i.e. tested by the split), detections (masks in the frame).
#include <benchmark/benchmark.h>
#include <malloc.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <memory>
#include <random>
#include <string>

#include "box_scene.hpp"
#include "demo_scene.hpp"
#include "pom/memory/memory_updater.hpp"
#include "pom/memory/object_store.hpp"
#include "pom/memory/surface_tracker.hpp"

namespace {

using namespace pom;

long peak_rss_kb() {
  std::ifstream in("/proc/self/status");
  std::string key;
  long value = 0;
  while (in >> key) {
    if (key == "VmHWM:") {
      in >> value;
      return value;
    }
    in.ignore(4096, '\n');
  }
  return 0;
}

// A 640x480 frame looking at 20 small objects on a floor, with oracle masks.
FrameInput make_frame() {
  const Intrinsics K = Intrinsics::from_hfov(640, 480, 70 * M_PI / 180);
  std::vector<test::SceneBox> scene = test::room(-3, -3, 3, 3);
  std::map<int, std::string> categories;
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> size(0.08, 0.25);
  const char* names[] = {"mug", "book", "bowl", "vase", "box"};
  for (int i = 0; i < 20; ++i) {
    const double x = 0.5 + 0.5 * (i % 5), y = -0.95 + 0.55 * (i / 5), s = size(rng);
    test::SceneBox b;
    b.instance = i + 1;
    b.category = names[i % 5];
    b.box = {Eigen::Vector3d(x, y, 0.0), Eigen::Vector3d(x + s, y + s, s)};
    b.colour = cv::Vec3b(40 + 10 * i, 200 - 8 * i, 60 + 9 * i);
    scene.push_back(b);
    categories[b.instance] = b.category;
  }
  const Pose pose = look_at(Eigen::Vector3d(-0.9, -0.1, 1.9), Eigen::Vector3d(1.5, -0.1, 0));
  const test::Render r = test::render(scene, K, pose);
  FrameInput f;
  f.intrinsics = K;
  f.pose = pose;
  f.rgb = r.rgb;
  f.depth = r.depth;
  f.detections = test::oracle_detections(r, categories, 50);
  return f;
}

const FrameInput& frame() {
  static const FrameInput f = make_frame();
  return f;
}

// Bytes the allocator has handed out (not returned), independent of page reuse.
double heap_in_use() { return double(mallinfo2().uordblks) + double(mallinfo2().hblkhd); }

Feature random_feature(const std::string& model, int dim, std::mt19937& rng) {
  std::normal_distribution<float> g;
  Feature f{model, std::vector<float>(std::size_t(dim))};
  for (float& v : f.values) v = g(rng);
  return f;
}

// N − 20 more objects at a density of 2 per square metre around the view; with features when
// the updater makes them (so that the memory per object is that of a real run).
void populate(Memory& memory, long n, const UpdaterConfig& config) {
  int dims[3] = {0, 0, 0};
  std::string models[3];
  if (config.compute_features) {
    const EncoderConfig* e[3] = {&config.obj_encoder, &config.dino_encoder, &config.ctx_encoder};
    for (int k = 0; k < 3; ++k) {
      const auto enc = make_encoder(*e[k]);
      dims[k] = enc->dimension();
      models[k] = enc->model_name();
    }
  }
  std::mt19937 rng(2);
  const double side = std::sqrt(std::max<double>(double(n), 1.0) / 2.0);
  std::uniform_real_distribution<double> pos(-side / 2, side / 2), size(0.05, 0.4);
  MemoryUpdate u;
  u.update_id = "populate";
  u.role = Role::kReid;
  for (long i = 0; i < n; ++i) {
    MemoryOp op;
    op.kind = OpKind::kCreate;
    op.object_id = -(i + 1);
    ObjectEntry& e = op.entry;
    const double x = pos(rng), y = pos(rng), s = size(rng);
    e.category = i % 2 ? "chair" : "plant";
    e.category_votes[e.category] = 1;
    e.box = {Eigen::Vector3d(x, y, 0), Eigen::Vector3d(x + s, y + s, 2 * s)};
    e.observation_count = e.box_observation_count = 1;
    if (dims[0]) {
      e.obj_feat = random_feature(models[0], dims[0], rng);
      e.dino_feat = random_feature(models[1], dims[1], rng);
      e.ctx_feat = random_feature(models[2], dims[2], rng);
    }
    u.ops.push_back(std::move(op));
  }
  memory.apply(u);
}

void run(benchmark::State& state, bool features, bool with_store = false) {
  const long n = state.range(0);
  Memory memory;
  UpdaterConfig config;
  config.compute_features = features;
  config.segment_boxes = false;  // masks are given
  MemoryUpdater updater(config);
  const std::string db = "/tmp/pom_bench_update_" + std::to_string(::getpid()) + ".db";
  for (const char* suffix : {"", "-wal", "-shm"}) std::remove((db + suffix).c_str());
  std::unique_ptr<ObjectStore> store;
  if (with_store) store = std::make_unique<ObjectStore>(db);
  FrameInput f = frame();
  f.frame_id = 0;
  updater.process(f, memory);  // the 20 objects of the view
  const double heap0 = heap_in_use();
  populate(memory, n - long(memory.size()), config);
  const double heap1 = heap_in_use();
  if (store) store->save(memory.snapshot());
  for (int warm = 1; warm <= 5; ++warm) {
    f.frame_id = warm;
    updater.process(f, memory);
  }
  std::vector<double> ms;
  FrameId id = 100;
  for (auto _ : state) {
    f.frame_id = id++;
    f.stamp = f.frame_id;
    const auto t0 = std::chrono::steady_clock::now();
    const FrameReport r = updater.process(f, memory, store.get());
    ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    benchmark::DoNotOptimize(r.version);
  }
  std::sort(ms.begin(), ms.end());
  state.counters["p50_ms"] = ms[ms.size() / 2];
  state.counters["p99_ms"] = ms[std::min(ms.size() - 1, ms.size() * 99 / 100)];
  state.counters["objects"] = double(memory.size());
  state.counters["kB_per_1k_objects"] = (heap1 - heap0) / 1024.0 / (double(n - 20) / 1000.0);
  state.counters["peak_rss_MB"] = double(peak_rss_kb()) / 1024.0;
  state.counters["in_view"] = double(
      memory.index()
          .query_frustum(f.intrinsics, f.pose, config.split.min_depth, config.split.max_depth)
          .size());
  state.counters["detections"] = double(f.detections.size());
  store.reset();
  for (const char* suffix : {"", "-wal", "-shm"}) std::remove((db + suffix).c_str());
}

void BM_FrameUpdate(benchmark::State& state) { run(state, false); }
void BM_FrameUpdateWithFeatures(benchmark::State& state) { run(state, true); }
// As pom_offline runs it: every batch is also written to SQLite (file in /tmp, WAL).
void BM_FrameUpdateWithStore(benchmark::State& state) { run(state, true, true); }

// The pose refinement alone (drift_correction.method surface): a camera walking a circle in a
// furnished room at 640x480, 3 mm and 0.05 degrees of drift per frame (ten times the realistic
// preset's), so that every frame is aligned, corrected and (moving) added to the map. 60 frames
// rendered once, then looped.
void BM_SurfaceTracker(benchmark::State& state) {
  const Intrinsics K = Intrinsics::from_hfov(640, 480, 70 * M_PI / 180);
  std::vector<test::SceneBox> scene = test::room(-3, -3, 3, 3);
  for (int i = 0; i < 6; ++i) {
    test::SceneBox b;
    const double a = i * M_PI / 3;
    b.box = {Eigen::Vector3d(2.0 * std::cos(a) - 0.3, 2.0 * std::sin(a) - 0.3, 0.0),
             Eigen::Vector3d(2.0 * std::cos(a) + 0.3, 2.0 * std::sin(a) + 0.3, 0.4 + 0.2 * i)};
    b.colour = cv::Vec3b(60 + 30 * i, 120, 180 - 20 * i);
    scene.push_back(b);
  }
  struct View {
    Pose truth;
    cv::Mat depth;
  };
  std::vector<View> views;
  for (int i = 0; i < 60; ++i) {
    const double a = 2 * M_PI * i / 60;
    const Eigen::Vector3d at(0.8 * std::cos(a), 0.8 * std::sin(a), 1.5);
    const Pose pose =
        look_at(at, Eigen::Vector3d(2.5 * std::cos(a + 0.6), 2.5 * std::sin(a + 0.6), 0.3));
    views.push_back({pose, test::render(scene, K, pose).depth});
  }
  SurfaceTracker tracker(SurfaceTrackerConfig{});
  std::vector<double> ms;
  long frame = 0;
  int used = 0;
  for (auto _ : state) {
    const View& v = views[frame % long(views.size())];
    Pose given = v.truth;  // the pose source drifts steadily
    given.t += Eigen::Vector3d(0.003, -0.002, 0.0) * double(frame);
    given.R = Eigen::AngleAxisd(0.05 * M_PI / 180 * double(frame), Eigen::Vector3d::UnitZ())
                  .toRotationMatrix() *
              given.R;
    ++frame;
    const auto t0 = std::chrono::steady_clock::now();
    const SurfaceAlignment a = tracker.track(given, v.depth, K);
    ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    used += a.used;
  }
  std::sort(ms.begin(), ms.end());
  state.counters["p50_ms"] = ms[ms.size() / 2];
  state.counters["p99_ms"] = ms[std::min(ms.size() - 1, ms.size() * 99 / 100)];
  state.counters["used_share"] = double(used) / double(frame);
  state.counters["voxels"] = double(tracker.voxels());
}

BENCHMARK(BM_SurfaceTracker)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_FrameUpdate)
    ->Arg(1000)
    ->Arg(10000)
    ->Arg(100000)
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0);
BENCHMARK(BM_FrameUpdateWithFeatures)
    ->Arg(1000)
    ->Arg(100000)
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0);
BENCHMARK(BM_FrameUpdateWithStore)->Arg(1000)->Unit(benchmark::kMillisecond)->MinTime(2.0);

}  // namespace

BENCHMARK_MAIN();
