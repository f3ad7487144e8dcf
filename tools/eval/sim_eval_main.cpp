// pom_sim_eval: the scenario table over many seeds, in one process. For every scenario, noise
// preset and seed it simulates the sequence, runs the offline pipeline on each frame as it is
// rendered (MemoryUpdater::process plus the built-in STATE rules on the narrations, as
// pom_offline does; depth is rounded to millimetres as the dataset's 16-bit PNGs store it) and
// scores the memory with pom::evaluate. It prints the mean and the worst seed of each metric per
// scenario and preset, and with --json every run.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "pom/eval/evaluation.hpp"
#include "pom/memory/config.hpp"
#include "pom/memory/errors.hpp"
#include "pom/memory/memory_updater.hpp"
#include "pom/memory/state_rules.hpp"
#include "pom/options/option_set.hpp"
#include "pom/sim/apartment.hpp"
#include "pom/sim/scenario.hpp"
#include "pom/sim/simulator.hpp"

namespace {

struct Run {
  std::string scenario, noise;
  std::uint64_t seed = 0;
  std::string error;
  nlohmann::json scores;  // evaluation_to_json without "objects"
};

// id switches per moved object: the switches of the GT objects that moved, over their number.
std::optional<double> switches_per_moved(const pom::Evaluation& e) {
  int moved = 0, switches = 0;
  for (const pom::GtObjectEvaluation& o : e.objects) {
    if (!o.moved || o.observations == 0) continue;
    ++moved;
    switches += o.id_switches;
  }
  if (moved == 0) return std::nullopt;
  return double(switches) / moved;
}

Run run_one(const std::string& scenario, const std::string& noise, std::uint64_t seed,
            const pom::UpdaterConfig& config) {
  Run run{scenario, noise, seed, {}, {}};
  try {
    pom::sim::SimOptions opts;
    opts.scenario = scenario;
    opts.seed = seed;
    opts.noise = noise;
    // The narrations are known before the frames: the script is a function of the seed.
    const pom::sim::Apartment apt = pom::sim::generate_apartment(seed);
    const pom::sim::Script script = pom::sim::build_script(apt, scenario, seed);
    std::multimap<pom::FrameId, pom::Narration> narrations;
    for (const pom::sim::Narration& n : script.narrations) {
      narrations.emplace(n.frame, pom::Narration{n.frame, n.stamp, n.text, n.verb, n.objects, {}});
    }
    pom::Memory memory(config.index);
    pom::MemoryUpdater updater(config);
    const pom::sim::SimOutput out = pom::sim::simulate(opts, [&](const pom::sim::SimFrame& f) {
      pom::FrameInput frame = f.input;
      cv::Mat mm;
      frame.depth.convertTo(mm, CV_16UC1, 1000.0);
      mm.convertTo(frame.depth, CV_32FC1, 1.0 / 1000.0);
      try {
        updater.process(frame, memory);
      } catch (const pom::InputError&) {
        return;  // counted by pom_offline as a bad frame; the sim never writes one
      }
      const auto range = narrations.equal_range(frame.frame_id);
      for (auto it = range.first; it != range.second; ++it) {
        const pom::MemoryUpdate u = pom::state_update_from_narration(it->second, memory);
        if (!u.ops.empty()) memory.apply(u);
      }
    });
    const pom::Evaluation e = pom::evaluate(out.ground_truth, memory.snapshot(), true);
    run.scores = nlohmann::json::parse(pom::evaluation_to_json(e, -1));
    run.scores.erase("objects");
    const auto spm = switches_per_moved(e);
    run.scores["id_switches_per_moved"] = spm ? nlohmann::json(*spm) : nlohmann::json();
  } catch (const std::exception& ex) {
    run.error = ex.what();
  }
  return run;
}

struct Metric {
  const char* key;
  bool higher_is_better;
};

const std::vector<Metric>& metrics() {
  static const std::vector<Metric> m = {
      {"precision", true},
      {"recall", true},
      {"receptacle_recall", true},
      {"purity", true},
      {"fragmentation", false},
      {"id_switches_per_moved", false},
      {"dynamic_reid_rate", true},
      {"dynamic_accuracy_over_time", true},
      {"state_accuracy", true},
      {"state_accuracy_over_time", true},
      {"relation_precision", true},
      {"relation_recall", true},
      {"relation_precision_over_time", true},
      {"relation_recall_over_time", true},
      {"where_is_success", true},
      {"false_dynamic", false},
  };
  return m;
}

std::string cell(const std::vector<const Run*>& runs, const Metric& m) {
  double sum = 0;
  int n = 0;
  std::optional<double> worst;
  for (const Run* r : runs) {
    const auto it = r->scores.find(m.key);
    if (it == r->scores.end() || !it->is_number()) continue;
    const double v = it->get<double>();
    sum += v;
    ++n;
    if (!worst || (m.higher_is_better ? v < *worst : v > *worst)) worst = v;
  }
  if (n == 0) return "n/a";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.3f / %.3f", sum / n, *worst);
  return buf;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> scenario_names, noises = {"none", "realistic"};
  int seeds = 10, jobs = int(std::max(1u, std::thread::hardware_concurrency()));
  std::string config_path, json_path;
  pom::options::OptionSet opts(
      "pom_sim_eval",
      "Scores the default pipeline on every scenario, noise preset and seed, in one process,\n"
      "and prints mean / worst seed per metric. Seed k of a scenario is its default seed + k.");
  opts.add_cli_only("scenario", scenario_names, "scenarios (default: all; repeat the flag)")
      ->type_name("NAME");
  opts.add_cli_only("noise", noises, "noise presets (default: none and realistic)")
      ->type_name("PRESET");
  opts.add_cli_only("seeds", seeds, "seeds per scenario (>= 1)");
  opts.add_cli_only("jobs", jobs, "runs in parallel (>= 1)");
  opts.add_cli_only("config", config_path, "engine config (config/memory.yaml's keys)")
      ->type_name("FILE");
  opts.add_cli_only("json", json_path, "write every run's scores here")->type_name("FILE");
  opts.plain_messages([](const std::string& arg) { return "unknown option " + arg; });
  opts.check([&] {
    using pom::options::OptionError;
    if (seeds < 1) throw OptionError("--seeds must be >= 1");
    if (jobs < 1) throw OptionError("--jobs must be >= 1");
    for (const std::string& s : scenario_names) {
      if (!pom::sim::find_scenario(s))
        throw OptionError("--scenario: unknown scenario '" + s + "'");
    }
    for (const std::string& n : noises) {
      const auto& known = pom::sim::NoiseConfig::preset_names();
      if (std::find(known.begin(), known.end(), n) == known.end()) {
        throw OptionError("--noise: unknown preset '" + n + "'");
      }
    }
  });
  if (const std::optional<int> code = opts.parse(argc, argv)) return *code;
  pom::UpdaterConfig config;
  try {
    if (!config_path.empty()) config = pom::load_updater_config(config_path);
  } catch (const std::exception& e) {
    std::cerr << "pom_sim_eval: " << e.what() << "\n";
    return 2;
  }
  if (scenario_names.empty()) {
    for (const auto& s : pom::sim::scenarios()) scenario_names.push_back(s.name);
  }
  std::vector<Run> runs;
  for (const std::string& s : scenario_names) {
    const std::uint64_t base = pom::sim::find_scenario(s)->default_seed;
    for (const std::string& n : noises) {
      for (int k = 0; k < seeds; ++k) runs.push_back({s, n, base + std::uint64_t(k), {}, {}});
    }
  }
  std::atomic<std::size_t> next{0};
  std::mutex io;
  std::vector<std::thread> pool;
  for (int j = 0; j < jobs; ++j) {
    pool.emplace_back([&] {
      for (std::size_t i; (i = next++) < runs.size();) {
        runs[i] = run_one(runs[i].scenario, runs[i].noise, runs[i].seed, config);
        std::lock_guard<std::mutex> lock(io);
        std::cerr << "pom_sim_eval: " << runs[i].scenario << " " << runs[i].noise << " seed "
                  << runs[i].seed << (runs[i].error.empty() ? "" : ": " + runs[i].error) << "\n";
      }
    });
  }
  for (std::thread& t : pool) t.join();

  int failed = 0;
  std::cout << "| scenario | noise |";
  for (const Metric& m : metrics()) std::cout << " " << m.key << " |";
  std::cout << "\n|---|---|";
  for (std::size_t i = 0; i < metrics().size(); ++i) std::cout << "---|";
  std::cout << "\n";
  for (const std::string& s : scenario_names) {
    for (const std::string& n : noises) {
      std::vector<const Run*> group;
      for (const Run& r : runs) {
        if (r.scenario != s || r.noise != n) continue;
        if (!r.error.empty()) {
          ++failed;
          continue;
        }
        group.push_back(&r);
      }
      std::cout << "| " << s << " | " << n << " |";
      for (const Metric& m : metrics()) std::cout << " " << cell(group, m) << " |";
      std::cout << "\n";
    }
  }
  std::cout << "\ncells: mean / worst over " << seeds << " seeds per row\n";
  if (!json_path.empty()) {
    nlohmann::json all = nlohmann::json::array();
    for (const Run& r : runs) {
      all.push_back({{"scenario", r.scenario},
                     {"noise", r.noise},
                     {"seed", r.seed},
                     {"error", r.error},
                     {"scores", r.scores}});
    }
    std::ofstream(json_path) << all.dump(1) << "\n";
  }
  if (failed) std::cerr << "pom_sim_eval: " << failed << " runs failed\n";
  return failed ? 1 : 0;
}
