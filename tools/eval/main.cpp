// pom_eval: scores a memory against the ground truth of a simulated sequence (issue 3).
//   pom_eval --ground-truth FILE --memory DB_OR_JSON [--json OUT] [--at-frame N] [--iou X]
//            [--any-category] [--move-threshold M] [--radius M] [--per-object] [--quiet]
// The metrics are defined in libmemory/include/pom/memory/evaluation.hpp.

#include <cstdlib>
#include <fstream>
#include <iostream>
#include <optional>
#include <string>

#include "pom/eval/evaluation.hpp"
#include "pom/eval/ground_truth.hpp"
#include "pom/memory/errors.hpp"
#include "pom/options/option_set.hpp"

namespace {

struct Args {
  std::string ground_truth, memory, json;
  pom::EvaluationConfig config;
  bool per_object = false, quiet = false;
};

double parse_double(const std::string& k, const std::string& v) {
  char* end = nullptr;
  const double d = std::strtod(v.c_str(), &end);
  if (v.empty() || *end) throw pom::options::OptionError(k + " needs a number, got '" + v + "'");
  return d;
}

// The command line; nullopt: run, else the exit code (0 after --help, 2 after a bad argument).
std::optional<int> parse(int argc, char** argv, Args& a) {
  pom::options::OptionSet opts(
      "pom_eval",
      "Scores a memory (POM SQLite file, or pom_offline's memory.json, which lacks the\n"
      "per-frame observations the identity metrics need) against ground_truth.json and prints\n"
      "a table; --json writes every figure. A match needs an IoU of --iou and the same\n"
      "category unless --any-category; evaluated at the last GT frame unless --at-frame.\n"
      "Exit codes: 0 scored, 1 bad ground truth or memory, 2 bad arguments.");
  // Numbers are read as text and converted as before (base 10, the whole text).
  std::string at_frame, iou, move_threshold, radius;
  bool any_category = false;
  opts.add_cli_only("ground_truth", a.ground_truth, "ground_truth.json of the sequence (required)")
      ->type_name("FILE");
  opts.add_cli_only("memory", a.memory, "memory.db or memory.json (required)")
      ->type_name("DB_OR_JSON");
  opts.add_cli_only("json", a.json, "write every figure to this JSON file")->type_name("OUT");
  opts.add_cli_only("at_frame", at_frame, "evaluation frame (default: the last GT frame)")
      ->type_name("N");
  opts.add_cli_only("iou", iou, "minimum 3D IoU of a match, in (0, 1]")
      ->type_name("X")
      ->default_str("0.25");
  opts.add_flag("any_category", any_category, "a match need not have the same category");
  opts.add_cli_only("move_threshold", move_threshold, "displacement that makes a move, m")
      ->type_name("M")
      ->default_str("0.3");
  opts.add_cli_only("radius", radius, "\"where is X\" success radius, m")
      ->type_name("M")
      ->default_str("0.5");
  opts.add_flag("per_object", a.per_object, "list every GT object in the table");
  opts.add_flag("quiet", a.quiet, "no table on stdout");
  opts.plain_messages([](const std::string& arg) { return "unknown option " + arg; });
  opts.check([&] {
    using pom::options::OptionError;
    if (opts.given("at_frame")) {
      char* end = nullptr;
      a.config.at_frame = std::strtoll(at_frame.c_str(), &end, 10);
      if (at_frame.empty() || *end || a.config.at_frame < 0) {
        throw OptionError("--at-frame must be a frame number >= 0, got '" + at_frame + "'");
      }
    }
    if (opts.given("iou")) {
      a.config.match_iou = parse_double("--iou", iou);
      if (!(a.config.match_iou > 0 && a.config.match_iou <= 1)) {
        throw OptionError("--iou must be in (0, 1]");
      }
    }
    if (any_category) a.config.match_same_category = false;
    if (opts.given("move_threshold")) {
      a.config.move_threshold_m = parse_double("--move-threshold", move_threshold);
      if (!(a.config.move_threshold_m > 0)) throw OptionError("--move-threshold must be > 0");
    }
    if (opts.given("radius")) {
      a.config.where_is_radius_m = parse_double("--radius", radius);
      if (!(a.config.where_is_radius_m > 0)) throw OptionError("--radius must be > 0");
    }
    if (a.ground_truth.empty() || a.memory.empty()) {
      throw OptionError("--ground-truth and --memory are required");
    }
  });
  return opts.parse(argc, argv);
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  if (const std::optional<int> code = parse(argc, argv, args)) return *code;
  try {
    const pom::GroundTruth gt = pom::read_ground_truth(args.ground_truth);
    const pom::LoadedMemory memory = pom::load_memory(args.memory);
    const pom::Evaluation ev =
        pom::evaluate(gt, memory.snapshot, memory.has_observations, args.config);
    if (!args.quiet) {
      std::cout << "pom_eval: ground truth " << args.ground_truth << " ("
                << (gt.scenario.empty() ? "no scenario" : "scenario " + gt.scenario)
                << (gt.noise.empty() ? "" : ", noise " + gt.noise) << ", " << gt.frames.size()
                << " frames, " << gt.objects.size() << " objects)\n"
                << "          memory " << args.memory << " (" << memory.kind << ", "
                << memory.snapshot.entries.size() << " objects, " << memory.snapshot.frames.size()
                << " frames)\n\n"
                << pom::evaluation_table(ev, args.per_object);
    }
    if (!args.json.empty()) {
      std::ofstream out(args.json, std::ios::binary | std::ios::trunc);
      out << pom::evaluation_to_json(ev) << "\n";
      out.flush();
      if (!out) throw pom::InputError("cannot write " + args.json);
    }
  } catch (const std::exception& e) {  // InputError, StoreError: a bad file, named in the message
    std::cerr << "pom_eval: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
