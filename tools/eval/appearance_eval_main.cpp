// pom_appearance_eval: how well the built-in feature backends tell objects apart, measured on the
// simulator. For every scenario and seed it renders the sequence, takes every oracle detection
// of a ground-truth object that lifting would keep (the border rule of LiftingConfig) and its
// crop as lifting takes it (the unpadded 2D box of the mask, clipped to the image), and encodes
// the crop with each backend. Per object it keeps --crops evenly spaced crops (in frame order),
// then draws pairs with a fixed-seed generator, within one run (one apartment):
//  - same object: two crops of one object, at most --pairs per object;
//  - same category: crops of two different objects of one category, at most --pairs per pair of
//    objects;
//  - different category: a crop of an object and one of a random object of another category,
//    --pairs per object.
// For each pairing (OBJ slot builtin_color with each DINO-slot backend, by default the old
// builtin_texture and the new builtin_appearance) it prints the C.1 visual score of those pairs
// (0.15 sigmoid(20 (cos_obj - 0.925)) + 0.85 cos_dino): mean, 5th / 50th / 95th percentile and
// the share at or above the re-ID gate 0.45; for all objects and for the pickable ones only.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "pom/memory/feature.hpp"
#include "pom/memory/image_encoder.hpp"
#include "pom/memory/lifting.hpp"
#include "pom/memory/visual.hpp"
#include "pom/options/option_set.hpp"
#include "pom/sim/apartment.hpp"
#include "pom/sim/noise.hpp"
#include "pom/sim/rng.hpp"
#include "pom/sim/scenario.hpp"
#include "pom/sim/simulator.hpp"

namespace {

constexpr double kGate = 0.45;  // ReidConfig::visual_gate and C.3's visual_threshold
const char* const kKinds[] = {"same object", "same category", "different category"};
constexpr int kKindCount = 3;

struct Pairing {
  std::string obj, dino;
  std::size_t obj_index = 0, dino_index = 0;  // into the list of backend types
  std::string label() const { return obj + " + " + dino; }
};

//! Scores of one pairing, per pair kind, for all objects and for pickable ones.
struct Scores {
  std::vector<double> all[kKindCount], pickable[kKindCount];
  std::map<std::string, std::vector<double>> same_category;  // by category
};

struct Run {
  std::string scenario, noise;
  std::uint64_t seed = 0;
  std::string error;
  int objects = 0;  // with at least one crop
  long long crops = 0;
  std::vector<Scores> scores;  // one per pairing
};

//! One crop's features, one per backend type.
using Crop = std::vector<pom::Feature>;

struct ObjectCrops {
  int id = 0;
  std::string category;
  bool pickable = false;
  std::vector<Crop> crops;
};

//! `k` indices spread evenly over [0, n) (all of them when n <= k).
std::vector<std::size_t> evenly(std::size_t n, std::size_t k) {
  std::vector<std::size_t> out;
  if (n <= k) {
    for (std::size_t i = 0; i < n; ++i) out.push_back(i);
    return out;
  }
  for (std::size_t i = 0; i < k; ++i) out.push_back((2 * i + 1) * n / (2 * k));
  return out;
}

Run run_one(Run run, const std::vector<std::string>& types, const std::vector<Pairing>& pairings,
            int crops_per_object, int pairs_per_unit) {
  try {
    pom::sim::SimOptions opts;
    opts.scenario = run.scenario;
    opts.seed = run.seed;
    opts.noise = run.noise;
    std::vector<std::unique_ptr<pom::ImageEncoder>> encoders;
    for (const std::string& t : types) {
      encoders.push_back(pom::make_encoder(pom::EncoderConfig::builtin(t)));
    }
    const double border = pom::LiftingConfig{}.border_fraction;
    // Every kept detection's features, per GT id, in frame order. The encoders run in the sink
    // (the image is only valid there); one encode per backend and crop, shared by the pairings.
    std::map<int, std::vector<Crop>> by_id;
    const pom::sim::SimOutput out = pom::sim::simulate(opts, [&](const pom::sim::SimFrame& f) {
      const cv::Mat& rgb = f.input.rgb;
      const cv::Rect image(0, 0, rgb.cols, rgb.rows);
      for (std::size_t i = 0; i < f.input.detections.size(); ++i) {
        const int id = f.detection_ids[i];
        if (id <= 0) continue;  // spurious
        const cv::Rect box = f.input.detections[i].box & image;
        if (box.empty() || pom::touches_border(box, rgb.cols, rgb.rows, border)) continue;
        const cv::Mat crop = rgb(box);
        Crop c;
        for (const auto& e : encoders) c.push_back(e->encode(crop));
        by_id[id].push_back(std::move(c));
      }
    });
    std::vector<ObjectCrops> objects;
    for (auto& [id, crops] : by_id) {
      ObjectCrops o;
      o.id = id;
      o.category = out.apartment.object(id).category;
      o.pickable = out.apartment.object(id).kind == pom::sim::ObjectKind::kPickable;
      for (std::size_t k : evenly(crops.size(), std::size_t(crops_per_object))) {
        o.crops.push_back(std::move(crops[k]));
      }
      run.crops += (long long)o.crops.size();
      objects.push_back(std::move(o));
    }
    run.objects = int(objects.size());

    // The sampled pairs: (object a, crop i, object b, crop j, kind).
    struct Pair {
      std::size_t a, i, b, j;
      int kind;
    };
    std::vector<Pair> pairs;
    pom::sim::Rng rng(pom::sim::hash_seed(run.seed, pom::sim::hash_name(run.scenario),
                                          pom::sim::hash_name("appearance_eval")));
    const std::size_t cap = std::size_t(pairs_per_unit);
    auto take = [&](std::vector<Pair> cands) {
      rng.shuffle(cands);
      if (cands.size() > cap) cands.resize(cap);
      pairs.insert(pairs.end(), cands.begin(), cands.end());
    };
    for (std::size_t a = 0; a < objects.size(); ++a) {
      const std::size_t na = objects[a].crops.size();
      std::vector<Pair> same;
      for (std::size_t i = 0; i < na; ++i) {
        for (std::size_t j = i + 1; j < na; ++j) same.push_back({a, i, a, j, 0});
      }
      take(std::move(same));
      for (std::size_t b = a + 1; b < objects.size(); ++b) {
        if (objects[b].category != objects[a].category) continue;
        std::vector<Pair> cat;
        for (std::size_t i = 0; i < na; ++i) {
          for (std::size_t j = 0; j < objects[b].crops.size(); ++j) cat.push_back({a, i, b, j, 1});
        }
        take(std::move(cat));
      }
      std::vector<std::size_t> others;
      for (std::size_t b = 0; b < objects.size(); ++b) {
        if (objects[b].category != objects[a].category) others.push_back(b);
      }
      if (!others.empty() && na > 0) {
        for (std::size_t k = 0; k < cap; ++k) {
          const std::size_t b = others[rng.index(others)];
          pairs.push_back({a, std::size_t(rng.index(objects[a].crops)), b,
                           std::size_t(rng.index(objects[b].crops)), 2});
        }
      }
    }
    run.scores.assign(pairings.size(), Scores{});
    for (const Pair& p : pairs) {
      const Crop& x = objects[p.a].crops[p.i];
      const Crop& y = objects[p.b].crops[p.j];
      const bool pickable = objects[p.a].pickable && objects[p.b].pickable;
      for (std::size_t k = 0; k < pairings.size(); ++k) {
        const Pairing& pr = pairings[k];
        const double s = pom::visual_similarity(x[pr.obj_index], x[pr.dino_index], y[pr.obj_index],
                                                y[pr.dino_index]);
        run.scores[k].all[p.kind].push_back(s);
        if (pickable) run.scores[k].pickable[p.kind].push_back(s);
        if (p.kind == 1) run.scores[k].same_category[objects[p.a].category].push_back(s);
      }
    }
  } catch (const std::exception& e) {
    run.error = e.what();
  }
  return run;
}

struct Summary {
  std::size_t n = 0;
  double mean = 0, p5 = 0, p50 = 0, p95 = 0, above = 0;
};

//! Percentiles by linear interpolation between order statistics.
Summary summarise(std::vector<double> v) {
  Summary s;
  s.n = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  auto q = [&](double p) {
    const double x = p * double(v.size() - 1);
    const std::size_t lo = std::size_t(std::floor(x));
    const std::size_t hi = std::min(lo + 1, v.size() - 1);
    return v[lo] + (x - double(lo)) * (v[hi] - v[lo]);
  };
  double sum = 0;
  std::size_t above = 0;
  for (double x : v) {
    sum += x;
    if (x >= kGate) ++above;
  }
  s.mean = sum / double(v.size());
  s.p5 = q(0.05);
  s.p50 = q(0.5);
  s.p95 = q(0.95);
  s.above = double(above) / double(v.size());
  return s;
}

nlohmann::json to_json(const Summary& s) {
  return {{"n", s.n},     {"mean", s.mean}, {"p5", s.p5},
          {"p50", s.p50}, {"p95", s.p95},   {"at_or_above_gate", s.above}};
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> scenario_names, dinos = {"builtin_texture", "builtin_appearance"};
  std::string noise, obj = "builtin_color", json_path;
  int seeds = 10, crops = 12, pairs = 20, jobs = 1;
  bool by_category = false;
  pom::options::OptionSet opts(
      "pom_appearance_eval",
      "Renders the simulator's scenarios and reports the C.1 visual score of crop pairs of one\n"
      "object, of two objects of one category and of two categories, per feature pairing.\n"
      "Seed k of a scenario is its default seed + k.");
  opts.add_cli_only("scenario", scenario_names, "scenarios (default: all; repeat the flag)")
      ->type_name("NAME");
  opts.add_cli_only("seeds", seeds, "seeds per scenario (>= 1)");
  opts.add_cli_only("noise", noise, "noise preset (default: each scenario's own)")
      ->type_name("PRESET");
  opts.add_cli_only("obj", obj, "OBJ-slot backend of every pairing")->type_name("TYPE");
  opts.add_cli_only("dino", dinos, "DINO-slot backends, one pairing each (repeat the flag)")
      ->type_name("TYPE");
  opts.add_cli_only("crops", crops, "crops kept per object, evenly spaced in time (>= 2)");
  opts.add_cli_only("pairs", pairs,
                    "pairs drawn per object (same object, different category) and per pair of "
                    "objects (same category) (>= 1)");
  opts.add_cli_only("jobs", jobs, "runs in parallel (>= 1)");
  opts.add_flag("by_category", by_category,
                "also the same-category pairs per category (mean and share >= 0.45)");
  opts.add_cli_only("json", json_path, "also write the summaries here")->type_name("FILE");
  opts.plain_messages([](const std::string& arg) { return "unknown option " + arg; });
  opts.check([&] {
    using pom::options::OptionError;
    if (seeds < 1) throw OptionError("--seeds must be >= 1");
    if (crops < 2) throw OptionError("--crops must be >= 2");
    if (pairs < 1) throw OptionError("--pairs must be >= 1");
    if (jobs < 1) throw OptionError("--jobs must be >= 1");
    for (const std::string& s : scenario_names) {
      if (!pom::sim::find_scenario(s)) {
        throw OptionError("--scenario: unknown scenario '" + s + "'");
      }
    }
    const auto& presets = pom::sim::NoiseConfig::preset_names();
    if (!noise.empty() && std::find(presets.begin(), presets.end(), noise) == presets.end()) {
      throw OptionError("--noise: unknown preset '" + noise + "'");
    }
    const std::vector<std::string> types = pom::encoder_types();
    auto check_type = [&](const std::string& flag, const std::string& t) {
      if (t == "onnx" || std::find(types.begin(), types.end(), t) == types.end()) {
        throw OptionError(flag + ": '" + t + "' is not a built-in encoder");
      }
    };
    check_type("--obj", obj);
    if (dinos.empty()) throw OptionError("--dino: at least one backend");
    for (const std::string& d : dinos) check_type("--dino", d);
  });
  if (const std::optional<int> code = opts.parse(argc, argv)) return *code;
  if (scenario_names.empty()) {
    for (const auto& s : pom::sim::scenarios()) scenario_names.push_back(s.name);
  }
  std::vector<std::string> types;
  auto type_index = [&](const std::string& t) {
    const auto it = std::find(types.begin(), types.end(), t);
    if (it != types.end()) return std::size_t(it - types.begin());
    types.push_back(t);
    return types.size() - 1;
  };
  std::vector<Pairing> pairings;
  for (const std::string& d : dinos) {
    Pairing p{obj, d};
    p.obj_index = type_index(obj);
    p.dino_index = type_index(d);
    pairings.push_back(p);
  }

  std::vector<Run> runs;
  for (const std::string& s : scenario_names) {
    const pom::sim::ScenarioInfo& info = *pom::sim::find_scenario(s);
    for (int k = 0; k < seeds; ++k) {
      Run r;
      r.scenario = s;
      r.noise = noise.empty() ? info.default_noise : noise;
      r.seed = info.default_seed + std::uint64_t(k);
      runs.push_back(std::move(r));
    }
  }
  std::atomic<std::size_t> next{0};
  std::mutex io;
  std::vector<std::thread> pool;
  for (int j = 0; j < jobs; ++j) {
    pool.emplace_back([&] {
      for (std::size_t i; (i = next++) < runs.size();) {
        runs[i] = run_one(std::move(runs[i]), types, pairings, crops, pairs);
        std::lock_guard<std::mutex> lock(io);
        std::cerr << "pom_appearance_eval: " << runs[i].scenario << " " << runs[i].noise << " seed "
                  << runs[i].seed << ": "
                  << (runs[i].error.empty() ? std::to_string(runs[i].objects) + " objects, " +
                                                  std::to_string(runs[i].crops) + " crops"
                                            : runs[i].error)
                  << "\n";
      }
    });
  }
  for (std::thread& t : pool) t.join();

  int failed = 0;
  long long objects = 0, crop_count = 0;
  for (const Run& r : runs) {
    if (!r.error.empty()) ++failed;
    objects += r.objects;
    crop_count += r.crops;
  }
  nlohmann::json json = {{"seeds", seeds},
                         {"scenarios", scenario_names},
                         {"crops_per_object", crops},
                         {"pairs_per_unit", pairs},
                         {"gate", kGate},
                         {"objects", objects},
                         {"crops", crop_count},
                         {"pairings", nlohmann::json::array()}};
  for (const bool pickable_only : {false, true}) {
    std::cout << (pickable_only ? "\npickable objects only\n" : "all objects\n");
    std::cout << "| pairing (obj + dino) | pairs | n | mean | p5 | p50 | p95 | >= 0.45 |\n"
              << "|---|---|---|---|---|---|---|---|\n";
    for (std::size_t k = 0; k < pairings.size(); ++k) {
      nlohmann::json pj;
      if (!pickable_only) {
        pj = {{"obj", pairings[k].obj}, {"dino", pairings[k].dino}};
      }
      for (int kind = 0; kind < kKindCount; ++kind) {
        std::vector<double> v;
        for (const Run& r : runs) {
          if (!r.error.empty()) continue;
          const std::vector<double>& s =
              pickable_only ? r.scores[k].pickable[kind] : r.scores[k].all[kind];
          v.insert(v.end(), s.begin(), s.end());
        }
        const Summary s = summarise(std::move(v));
        char line[256];
        std::snprintf(line, sizeof line, "| %s | %s | %zu | %.3f | %.3f | %.3f | %.3f | %.3f |\n",
                      pairings[k].label().c_str(), kKinds[kind], s.n, s.mean, s.p5, s.p50, s.p95,
                      s.above);
        std::cout << line;
        if (!pickable_only) {
          pj["all"][kKinds[kind]] = to_json(s);
        } else {
          json["pairings"][k]["pickable"][kKinds[kind]] = to_json(s);
        }
      }
      if (!pickable_only) json["pairings"].push_back(pj);
    }
  }
  if (by_category) {
    std::cout << "\nsame-category pairs by category: n, then mean / share >= 0.45 per pairing\n"
              << "| category | n |";
    for (const Pairing& p : pairings) std::cout << " " << p.dino << " |";
    std::cout << "\n|---|---|";
    for (std::size_t k = 0; k < pairings.size(); ++k) std::cout << "---|";
    std::cout << "\n";
    std::map<std::string, std::vector<std::vector<double>>> cats;
    for (const Run& r : runs) {
      if (!r.error.empty()) continue;
      for (std::size_t k = 0; k < pairings.size(); ++k) {
        for (const auto& [cat, v] : r.scores[k].same_category) {
          auto& per = cats[cat];
          per.resize(pairings.size());
          per[k].insert(per[k].end(), v.begin(), v.end());
        }
      }
    }
    for (const auto& [cat, per] : cats) {
      std::cout << "| " << cat << " | " << per[0].size() << " |";
      for (const std::vector<double>& v : per) {
        const Summary s = summarise(v);
        char buf[64];
        std::snprintf(buf, sizeof buf, " %.3f / %.3f |", s.mean, s.above);
        std::cout << buf;
      }
      std::cout << "\n";
    }
  }
  std::cout << "\n"
            << runs.size() << " runs (" << scenario_names.size() << " scenarios x " << seeds
            << " seeds), " << objects << " objects, " << crop_count << " crops kept\n";
  if (!json_path.empty()) std::ofstream(json_path) << json.dump(1) << "\n";
  if (failed) std::cerr << "pom_appearance_eval: " << failed << " runs failed\n";
  return failed ? 1 : 0;
}
