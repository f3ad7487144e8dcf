#include "pom/sim/sim_cli.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <optional>
#include <sstream>

#include "pom/options/option_set.hpp"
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

// The flags as text, checked by the validators (the messages name the value) and converted
// after the parse with the same functions.
struct Text {
  std::string scenario, seed, noise, width, height, hfov;
};

void declare(pom::options::OptionSet& opts, SimCli& c, Text& t) {
  std::string names;
  for (const ScenarioInfo& s : scenarios()) names += "  " + s.name + "\n";
  opts.app().footer("Scenarios:\n" + names);
  opts.add_cli_only("scenario", t.scenario, "scripted scenario (required; --list shows them)")
      ->type_name("NAME")
      ->check([](const std::string& v) -> std::string {
        if (find_scenario(v)) return "";
        return "unknown scenario '" + v + "' (pom_sim --list shows them)";
      });
  opts.add_cli_only("seed", t.seed, "apartment and placements (default: the scenario's seed)")
      ->type_name("N")
      ->check([](const std::string& v) -> std::string {
        std::uint64_t s = 0;
        return parse_u64(v, s) ? "" : "'" + v + "' is not a non-negative integer";
      });
  opts.add_cli_only("noise", t.noise, "noise preset (default: the scenario's)")
      ->type_name("none|realistic|hard")
      ->check([](const std::string& v) -> std::string {
        const auto& names = NoiseConfig::preset_names();
        if (std::find(names.begin(), names.end(), v) != names.end()) return "";
        return "unknown preset '" + v + "' (none, realistic, hard)";
      });
  opts.add_cli_only("out", c.out, "output folder (required)")->type_name("DIR");
  auto range = [](int lo) {
    return [lo](const std::string& v) -> std::string {
      int x = 0;
      if (parse_int(v, lo, 4096, x)) return "";
      return "'" + v + "' is not an integer in [" + std::to_string(lo) + ", 4096]";
    };
  };
  opts.add_cli_only("width", t.width, "image width, pixels")
      ->type_name("W")
      ->default_str(std::to_string(c.options.width))
      ->check(range(32), "[32, 4096]");
  opts.add_cli_only("height", t.height, "image height, pixels")
      ->type_name("H")
      ->default_str(std::to_string(c.options.height))
      ->check(range(24), "[24, 4096]");
  opts.add_cli_only("hfov", t.hfov, "horizontal field of view, degrees")
      ->type_name("DEG")
      ->default_str("70")
      ->check(
          [](const std::string& v) -> std::string {
            double x = 0;
            return parse_double(v, 10, 170, x)
                       ? ""
                       : "'" + v + "' is not a number of degrees in (10, 170)";
          },
          "(10, 170)");
  opts.add_flag("quiet", c.quiet, "no scenario plan on stdout");
  opts.add_flag("list", c.list, "list the scenarios and exit");
  opts.plain_messages([](const std::string& arg) { return "unknown argument '" + arg + "'"; });
}

constexpr const char* kDescription =
    "Renders a scripted scenario in a procedural apartment and writes DIR: a dataset in POM's\n"
    "layout, narrations.jsonl, ground_truth.json and scenario.txt. --seed changes the\n"
    "apartment and the placements (default: the scenario's own seed); --noise defaults to the\n"
    "scenario's preset.";

}  // namespace

std::string sim_usage() {
  SimCli c;
  Text t;
  pom::options::OptionSet opts("pom_sim", kDescription);
  declare(opts, c, t);
  return opts.app().help();
}

SimCli parse_sim_cli(const std::vector<std::string>& args) {
  SimCli c;
  Text t;
  pom::options::OptionSet opts("pom_sim", kDescription);
  declare(opts, c, t);
  opts.check([&] {
    using pom::options::OptionError;
    if (c.list) return;
    if (!opts.given("scenario")) throw OptionError("--scenario is required");
    if (c.out.empty()) throw OptionError("--out is required");
  });
  std::ostringstream out, err;
  opts.set_streams(out, err);
  const std::optional<int> code = opts.parse(args);
  if (code) {
    if (*code == 0) {
      c.help = true;
    } else {
      c.error = opts.error();
    }
    return c;
  }
  // The validators accepted every given value: convert them.
  if (opts.given("scenario")) c.options.scenario = t.scenario;
  if (opts.given("seed")) {
    std::uint64_t s = 0;
    parse_u64(t.seed, s);
    c.options.seed = s;
  }
  if (opts.given("noise")) c.options.noise = t.noise;
  if (opts.given("width")) parse_int(t.width, 32, 4096, c.options.width);
  if (opts.given("height")) parse_int(t.height, 24, 4096, c.options.height);
  if (opts.given("hfov")) parse_double(t.hfov, 10, 170, c.options.hfov_deg);
  return c;
}

}  // namespace pom::sim
