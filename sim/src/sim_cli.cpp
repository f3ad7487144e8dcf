#include "pom/sim/sim_cli.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdlib>

#include "pom/sim/noise.hpp"
#include "pom/sim/scenario.hpp"

namespace pom::sim {
namespace {

bool parse_u64(const std::string& s, std::uint64_t& v) {
  if (s.empty() || s[0] == '-' || s[0] == '+') return false;
  char* end = nullptr;
  errno = 0;
  const unsigned long long x = std::strtoull(s.c_str(), &end, 10);
  if (errno != 0 || *end != '\0') return false;
  v = x;
  return true;
}

bool parse_int(const std::string& s, int lo, int hi, int& v) {
  char* end = nullptr;
  errno = 0;
  const long x = std::strtol(s.c_str(), &end, 10);
  if (s.empty() || errno != 0 || *end != '\0' || x < lo || x > hi) return false;
  v = int(x);
  return true;
}

bool parse_double(const std::string& s, double lo, double hi, double& v) {
  char* end = nullptr;
  errno = 0;
  const double x = std::strtod(s.c_str(), &end);
  if (s.empty() || errno != 0 || *end != '\0' || !(x > lo && x < hi)) return false;
  v = x;
  return true;
}

}  // namespace

std::string sim_usage() {
  std::string names;
  for (const ScenarioInfo& s : scenarios()) names += "  " + s.name + "\n";
  return "usage: pom_sim --scenario NAME [--seed N] [--noise none|realistic|hard] --out DIR\n"
         "               [--width W] [--height H] [--hfov DEG] [--quiet]\n"
         "       pom_sim --list\n"
         "Renders a scripted scenario in a procedural apartment and writes DIR: a dataset in "
         "POM's\n"
         "layout, narrations.jsonl, ground_truth.json and scenario.txt. --seed changes the\n"
         "apartment and the placements (default: the scenario's own seed); --noise defaults to "
         "the\n"
         "scenario's preset. Scenarios:\n" +
         names;
}

SimCli parse_sim_cli(const std::vector<std::string>& args) {
  SimCli c;
  bool have_scenario = false;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&](std::string& v) {
      if (i + 1 >= args.size() || args[i + 1].rfind("--", 0) == 0) {
        c.error = a + " needs a value";
        return false;
      }
      v = args[++i];
      return true;
    };
    std::string v;
    if (a == "--help" || a == "-h") {
      c.help = true;
    } else if (a == "--list") {
      c.list = true;
    } else if (a == "--quiet") {
      c.quiet = true;
    } else if (a == "--scenario") {
      if (!value(v)) return c;
      if (!find_scenario(v)) {
        c.error = "--scenario: unknown scenario '" + v + "' (pom_sim --list shows them)";
        return c;
      }
      c.options.scenario = v;
      have_scenario = true;
    } else if (a == "--seed") {
      if (!value(v)) return c;
      std::uint64_t s = 0;
      if (!parse_u64(v, s)) {
        c.error = "--seed: '" + v + "' is not a non-negative integer";
        return c;
      }
      c.options.seed = s;
    } else if (a == "--noise") {
      if (!value(v)) return c;
      const auto& names = NoiseConfig::preset_names();
      if (std::find(names.begin(), names.end(), v) == names.end()) {
        c.error = "--noise: unknown preset '" + v + "' (none, realistic, hard)";
        return c;
      }
      c.options.noise = v;
    } else if (a == "--out") {
      if (!value(v)) return c;
      c.out = v;
    } else if (a == "--width" || a == "--height") {
      if (!value(v)) return c;
      int x = 0;
      if (!parse_int(v, a == "--width" ? 32 : 24, 4096, x)) {
        c.error =
            a + ": '" + v + "' is not an integer in [" + (a == "--width" ? "32" : "24") + ", 4096]";
        return c;
      }
      (a == "--width" ? c.options.width : c.options.height) = x;
    } else if (a == "--hfov") {
      if (!value(v)) return c;
      double x = 0;
      if (!parse_double(v, 10, 170, x)) {
        c.error = "--hfov: '" + v + "' is not a number of degrees in (10, 170)";
        return c;
      }
      c.options.hfov_deg = x;
    } else {
      c.error = "unknown argument '" + a + "'";
      return c;
    }
  }
  if (c.help || c.list) return c;
  if (!have_scenario) {
    c.error = "--scenario is required";
  } else if (c.out.empty()) {
    c.error = "--out is required";
  }
  return c;
}

}  // namespace pom::sim
