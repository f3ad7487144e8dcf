// pom_eval: scores a memory against the ground truth of a simulated sequence (issue 3).
//   pom_eval --ground-truth FILE --memory DB_OR_JSON [--json OUT] [--at-frame N] [--iou X]
//            [--any-category] [--move-threshold M] [--radius M] [--per-object] [--quiet]
// The metrics are defined in libmemory/include/pom/memory/evaluation.hpp.

#include <cstdlib>
#include <fstream>
#include <iostream>
#include <string>

#include "pom/memory/errors.hpp"
#include "pom/eval/evaluation.hpp"
#include "pom/eval/ground_truth.hpp"

namespace {

constexpr const char* kUsage =
    "usage: pom_eval --ground-truth FILE --memory DB_OR_JSON [--json OUT] [--at-frame N]\n"
    "                [--iou X] [--any-category] [--move-threshold M] [--radius M]\n"
    "                [--per-object] [--quiet]\n"
    "  Scores a memory (POM SQLite file, or pom_offline's memory.json, which lacks the\n"
    "  per-frame observations the identity metrics need) against ground_truth.json and prints\n"
    "  a table; --json writes every figure. Defaults: --iou 0.25 (a match also needs the same\n"
    "  category unless --any-category), --move-threshold 0.3 m, --radius 0.5 m, evaluated at\n"
    "  the last GT frame. Exit codes: 0 scored, 1 bad ground truth or memory, 2 bad arguments.\n";

struct Args {
  std::string ground_truth, memory, json;
  pom::EvaluationConfig config;
  bool per_object = false, quiet = false;
};

double parse_double(const std::string& k, const std::string& v) {
  char* end = nullptr;
  const double d = std::strtod(v.c_str(), &end);
  if (v.empty() || *end) throw pom::InputError(k + " needs a number, got '" + v + "'");
  return d;
}

Args parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw pom::InputError("option " + k + " needs a value");
      return argv[++i];
    };
    if (k == "--ground-truth") {
      a.ground_truth = value();
    } else if (k == "--memory") {
      a.memory = value();
    } else if (k == "--json") {
      a.json = value();
    } else if (k == "--at-frame") {
      const std::string v = value();
      char* end = nullptr;
      a.config.at_frame = std::strtoll(v.c_str(), &end, 10);
      if (v.empty() || *end || a.config.at_frame < 0) {
        throw pom::InputError("--at-frame must be a frame number >= 0, got '" + v + "'");
      }
    } else if (k == "--iou") {
      a.config.match_iou = parse_double(k, value());
      if (!(a.config.match_iou > 0 && a.config.match_iou <= 1)) {
        throw pom::InputError("--iou must be in (0, 1]");
      }
    } else if (k == "--any-category") {
      a.config.match_same_category = false;
    } else if (k == "--move-threshold") {
      a.config.move_threshold_m = parse_double(k, value());
      if (!(a.config.move_threshold_m > 0)) throw pom::InputError("--move-threshold must be > 0");
    } else if (k == "--radius") {
      a.config.where_is_radius_m = parse_double(k, value());
      if (!(a.config.where_is_radius_m > 0)) throw pom::InputError("--radius must be > 0");
    } else if (k == "--per-object") {
      a.per_object = true;
    } else if (k == "--quiet") {
      a.quiet = true;
    } else if (k == "--help" || k == "-h") {
      std::cout << kUsage;
      std::exit(0);
    } else {
      throw pom::InputError("unknown option " + k);
    }
  }
  if (a.ground_truth.empty() || a.memory.empty()) {
    throw pom::InputError("--ground-truth and --memory are required");
  }
  return a;
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  try {
    args = parse(argc, argv);
  } catch (const std::exception& e) {
    std::cerr << "pom_eval: " << e.what() << "\n" << kUsage;
    return 2;
  }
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
