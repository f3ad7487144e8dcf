#include "pom/sim/simulator.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "pom/io/dataset_writer.hpp"
#include "pom/memory/relations.hpp"
#include "pom/memory/up_axis.hpp"
#include "pom/sim/renderer.hpp"

namespace pom::sim {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

template <typename T>
void extend(std::vector<GtSegment<T>>& segs, FrameId f, const T& value) {
  if (!segs.empty() && segs.back().to == f - 1 && segs.back().value == value) {
    segs.back().to = f;
  } else {
    segs.push_back({f, f, value});
  }
}

int scaled_pixels(int at_vga, int w, int h) {
  const double s = double(w) * h / (640.0 * 480.0);
  return std::max(2, int(std::lround(at_vga * s)));
}

}  // namespace

std::vector<Detection> oracle_detections_with_ids(const Render& r, const Apartment& apt,
                                                  int min_pixels, std::vector<int>& ids) {
  const int n = int(apt.objects.size()) + 1;
  std::vector<int> count(n, 0), x0(n, r.instance.cols), y0(n, r.instance.rows), x1(n, -1),
      y1(n, -1);
  for (int v = 0; v < r.instance.rows; ++v) {
    const int* row = r.instance.ptr<int>(v);
    for (int u = 0; u < r.instance.cols; ++u) {
      const int id = row[u];
      if (id <= 0 || id >= n) continue;
      ++count[id];
      x0[id] = std::min(x0[id], u);
      x1[id] = std::max(x1[id], u);
      y0[id] = std::min(y0[id], v);
      y1[id] = std::max(y1[id], v);
    }
  }
  std::vector<Detection> out;
  ids.clear();
  for (int id = 1; id < n; ++id) {
    if (count[id] < min_pixels) continue;
    Detection d;
    d.category = apt.object(id).category;
    d.score = 1.0;
    d.box = cv::Rect(x0[id], y0[id], x1[id] - x0[id] + 1, y1[id] - y0[id] + 1);
    d.mask = cv::Mat::zeros(r.instance.size(), CV_8UC1);
    cv::Mat roi = d.mask(d.box);
    roi.setTo(255, r.instance(d.box) == id);
    out.push_back(std::move(d));
    ids.push_back(id);
  }
  return out;
}

std::vector<std::vector<RelatedObject>> true_relations(const std::vector<Aabb>& boxes,
                                                       const std::vector<bool>& in_hand) {
  const RelationConfig rc;  // the engine's defaults: z up, 5 cm contact
  const UpAxis up = UpAxis::parse(rc.up_axis);
  const std::size_t n = boxes.size();
  std::vector<std::vector<RelatedObject>> out(n);
  for (std::size_t a = 1; a < n; ++a) {
    if (in_hand[a]) continue;
    const Aabb near = boxes[a].grown(rc.contact_tolerance);
    for (std::size_t b = 1; b < n; ++b) {
      if (b == a || in_hand[b] || !near.intersects(boxes[b])) continue;
      const ObjectId other = ObjectId(b);
      if (is_in(boxes[a], boxes[b])) {
        out[a].push_back({Relation::kIn, other});
      } else if (is_in(boxes[b], boxes[a])) {
        out[a].push_back({Relation::kContain, other});
      } else if (is_on(boxes[a], boxes[b], up, rc.contact_tolerance)) {
        out[a].push_back({Relation::kOn, other});
      } else if (is_on(boxes[b], boxes[a], up, rc.contact_tolerance)) {
        out[a].push_back({Relation::kUphold, other});
      }
    }
    std::sort(out[a].begin(), out[a].end());
  }
  return out;
}

SimOutput simulate(const SimOptions& options, const std::function<void(const SimFrame&)>& sink) {
  const ScenarioInfo* info = find_scenario(options.scenario);
  if (!info) {
    std::string known;
    for (const ScenarioInfo& s : scenarios()) known += (known.empty() ? "" : ", ") + s.name;
    throw std::invalid_argument("unknown scenario '" + options.scenario + "' (known: " + known +
                                ")");
  }
  if (options.width < 32 || options.height < 24) {
    throw std::invalid_argument("image size " + std::to_string(options.width) + "x" +
                                std::to_string(options.height) + " is below 32x24");
  }
  if (!(options.hfov_deg > 10 && options.hfov_deg < 170)) {
    throw std::invalid_argument("hfov " + std::to_string(options.hfov_deg) +
                                " deg is outside (10, 170)");
  }
  const auto t_start = Clock::now();
  SimOutput out;
  out.seed = options.seed.value_or(info->default_seed);
  out.noise = NoiseConfig::preset(options.noise.empty() ? info->default_noise : options.noise);
  out.apartment = generate_apartment(out.seed);
  out.script = build_script(out.apartment, info->name, out.seed);
  const Apartment& apt = out.apartment;
  const Script& script = out.script;
  const World world(apt, script);
  const Intrinsics K =
      Intrinsics::from_hfov(options.width, options.height, options.hfov_deg * M_PI / 180.0);
  out.intrinsics = K;
  NoiseModel noise(out.noise, out.seed, script.timing.hz);
  const int min_visible = scaled_pixels(options.min_visible_pixels, K.width, K.height);
  const int min_detection = scaled_pixels(options.min_detection_pixels, K.width, K.height);
  const std::vector<std::string> categories = apt.categories();

  GroundTruth& gt = out.ground_truth;
  gt.scenario = info->name;
  gt.noise = out.noise.name;
  gt.up_axis = "z";
  gt.seed = long(out.seed);
  for (const SimObject& o : apt.objects) {
    GtObject g;
    g.id = o.id;
    g.name = o.name;
    g.category = o.category;
    g.kind = std::string(to_string(o.kind));
    gt.objects.push_back(g);
  }
  for (const SimEvent& e : script.events) {
    GtEvent g;
    g.frame = e.frame;
    g.type = e.type;
    g.object = e.object;
    g.receptacle = e.receptacle;
    g.actor = e.actor;
    g.narration = e.narration;
    gt.events.push_back(g);
  }

  SimStats& st = out.stats;
  std::vector<Primitive> prims;
  const std::size_t n = apt.objects.size() + 1;
  std::vector<Aabb> boxes(n);
  std::vector<bool> in_hand(n, false);
  for (FrameId f = 0; f < script.frames(); ++f) {
    auto t0 = Clock::now();
    world.primitives(f, prims);
    const Pose& true_pose = script.camera[std::size_t(f)].pose;
    const Render r = render_primitives(prims, K, true_pose);
    st.render_s += seconds_since(t0);

    t0 = Clock::now();
    FrameInput in;
    in.frame_id = f;
    in.stamp = StampNs(std::llround(double(f) * 1e9 / script.timing.hz));
    in.intrinsics = K;
    in.rgb = r.rgb;
    std::vector<int> ids;
    in.detections = oracle_detections_with_ids(r, apt, min_detection, ids);
    GtFrame gf;
    gf.frame = f;
    gf.stamp = in.stamp;
    {
      std::vector<int> count(n, 0);
      for (int v = 0; v < r.instance.rows; ++v) {
        const int* row = r.instance.ptr<int>(v);
        for (int u = 0; u < r.instance.cols; ++u) {
          if (row[u] > 0 && std::size_t(row[u]) < n) ++count[std::size_t(row[u])];
        }
      }
      for (std::size_t id = 1; id < n; ++id) {
        if (count[id] >= min_visible) gf.visible.push_back(int(id));
      }
    }
    st.detect_s += seconds_since(t0);

    t0 = Clock::now();
    in.pose = noise.next_pose(true_pose);
    in.depth = r.depth.clone();
    noise.corrupt_depth(f, in.depth);
    noise.corrupt_detections(f, cv::Size(K.width, K.height), in.detections, ids, categories);
    gf.detections = ids;
    st.noise_s += seconds_since(t0);
    st.detections += static_cast<long long>(in.detections.size());

    t0 = Clock::now();
    for (const SimObject& o : apt.objects) {
      const ObjectPlacement p = world.at(o.id, f);
      boxes[o.id] = object_box(o, p.anchor, p.door_angle);
      in_hand[o.id] = p.state == ObjectState::kInHand;
      extend(gt.objects[o.id - 1].boxes, f, boxes[o.id]);
      extend(gt.objects[o.id - 1].states, f, p.state);
    }
    const auto rel = true_relations(boxes, in_hand);
    for (std::size_t id = 1; id < n; ++id) extend(gt.objects[id - 1].relations, f, rel[id]);
    gt.frames.push_back(gf);
    st.ground_truth_s += seconds_since(t0);

    if (sink) {
      t0 = Clock::now();
      sink(SimFrame{in, ids, r, true_pose, gt.frames.back()});
      st.sink_s += seconds_since(t0);
    }
    ++st.frames;
  }
  st.total_s = seconds_since(t_start);
  return out;
}

void write_narrations(const Script& script, const std::string& path) {
  std::ofstream os(path);
  if (!os) throw std::runtime_error("cannot write " + path);
  for (const Narration& n : script.narrations) {
    nlohmann::ordered_json j;
    j["frame"] = n.frame;
    j["stamp_ns"] = n.stamp;
    j["text"] = n.text;
    j["verb"] = n.verb;
    j["objects"] = n.objects;
    j["object_ids"] = n.object_ids;
    os << j.dump() << "\n";
  }
  if (!os) throw std::runtime_error("writing " + path + " failed");
}

SimOutput write_scenario(const SimOptions& options, const std::string& dir) {
  // Replace what an earlier run left (a longer run's extra masks would be confusing).
  for (const char* sub : {"rgb", "depth", "masks"}) fs::remove_all(fs::path(dir) / sub);
  for (const char* f : {"rgb.txt", "depth.txt", "poses.txt", "detections.jsonl", "intrinsics.yaml",
                        "narrations.jsonl", "ground_truth.json", "scenario.txt"}) {
    fs::remove(fs::path(dir) / f);
  }
  fs::create_directories(dir);
  std::unique_ptr<DatasetWriter> writer;
  SimOutput out = simulate(options, [&](const SimFrame& f) {
    if (!writer)
      writer = std::make_unique<DatasetWriter>(dir, f.input.intrinsics, options.png_compression);
    writer->write(f.input, &f.detection_ids);
  });
  if (writer) writer->close();
  write_ground_truth(out.ground_truth, (fs::path(dir) / "ground_truth.json").string());
  write_narrations(out.script, (fs::path(dir) / "narrations.jsonl").string());
  std::ofstream plan(fs::path(dir) / "scenario.txt");
  plan << "# pom_sim scenario " << out.script.scenario << ", seed " << out.seed << ", noise "
       << out.noise.name << ", " << out.script.frames() << " frames at " << out.script.timing.hz
       << " Hz, " << options.width << "x" << options.height << "\n";
  plan << "# apartment: ";
  for (const Room& r : out.apartment.rooms) {
    plan << r.name << " [" << r.min.x() << ", " << r.min.y() << "]-[" << r.max.x() << ", "
         << r.max.y() << "]  ";
  }
  plan << "\n# objects: " << out.apartment.objects.size() << "\n";
  for (const std::string& line : out.script.plan) plan << line << "\n";
  if (!plan) throw std::runtime_error("cannot write scenario.txt in " + dir);
  return out;
}

}  // namespace pom::sim
