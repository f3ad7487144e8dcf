// pom_sim --scenario NAME [--seed N] [--noise PRESET] --out DIR: renders a scripted scenario in a
// procedural apartment (see simulator.hpp) and writes it as a dataset folder with its ground
// truth. Exit codes: 0 done, 1 failure while simulating or writing, 2 bad arguments.
#include <iomanip>
#include <iostream>
#include <string>
#include <vector>

#include "pom/sim/sim_cli.hpp"

int main(int argc, char** argv) {
  using namespace pom::sim;
  const SimCli cli = parse_sim_cli(std::vector<std::string>(argv + 1, argv + argc));
  if (!cli.error.empty()) {
    std::cerr << "pom_sim: " << cli.error << "\n(pom_sim --help lists the options)\n";
    return 2;
  }
  if (cli.help) {
    std::cout << sim_usage();
    return 0;
  }
  if (cli.list) {
    for (const ScenarioInfo& s : scenarios()) {
      std::cout << std::left << std::setw(24) << s.name << " seed " << std::setw(3)
                << s.default_seed << " noise " << std::setw(10) << s.default_noise << s.summary
                << "\n";
    }
    return 0;
  }
  try {
    const SimOutput out = write_scenario(cli.options, cli.out);
    const SimStats& st = out.stats;
    if (!cli.quiet) {
      for (const std::string& line : out.script.plan) std::cout << "  " << line << "\n";
    }
    int pickable = 0;
    for (const SimObject& o : out.apartment.objects) pickable += o.kind == ObjectKind::kPickable;
    std::cout << std::fixed << std::setprecision(1) << "pom_sim: " << out.script.scenario
              << " seed " << out.seed << " noise " << out.noise.name << ": " << st.frames
              << " frames " << cli.options.width << "x" << cli.options.height << ", "
              << out.apartment.objects.size() << " objects (" << pickable << " small), "
              << out.script.events.size() << " events, " << st.detections << " detections -> "
              << cli.out << "\n"
              << "pom_sim: render " << st.frames / std::max(1e-9, st.render_s) << " frames/s ("
              << 1000.0 * st.render_s / std::max(1, st.frames) << " ms/frame), detections "
              << 1000.0 * st.detect_s / std::max(1, st.frames) << " ms, noise "
              << 1000.0 * st.noise_s / std::max(1, st.frames) << " ms, ground truth "
              << 1000.0 * st.ground_truth_s / std::max(1, st.frames) << " ms, writing "
              << 1000.0 * st.sink_s / std::max(1, st.frames) << " ms; total " << st.total_s
              << " s\n";
  } catch (const std::invalid_argument& e) {
    std::cerr << "pom_sim: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "pom_sim: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
