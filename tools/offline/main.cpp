// pom_offline: the whole memory pipeline (Algorithm 4) in one process over a dataset folder.
//   pom_offline --dataset DIR [--config FILE] --out DIR [--overwrite | --resume] [--max-frames N]
//               [--detector auto|oracle|geometry|onnx] [--draw FRAME:FILE] [--quiet]
// Each frame is detected by the backend of the config's detector section (libmemory
// detector.hpp; auto: the oracle when the dataset carries detections, else geometry).
// Writes DIR/memory.db (SQLite, written frame by frame) and DIR/memory.json. A DIR that already
// holds a memory is refused unless --overwrite (replace it) or --resume (continue it) says what
// to do with it.

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <optional>
#include <set>
#include <string>

#include "pom/io/dataset.hpp"
#include "pom/io/memory_json.hpp"
#include "pom/io/overlay.hpp"
#include "pom/memory/config.hpp"
#include "pom/memory/detector.hpp"
#include "pom/memory/errors.hpp"
#include "pom/memory/memory_updater.hpp"
#include "pom/memory/object_store.hpp"
#include "pom/memory/state_rules.hpp"
#include "pom/options/option_set.hpp"

namespace {

struct Args {
  std::string dataset, config, out;
  std::string detector;           //!< overrides detector.type of the config
  std::vector<std::string> draw;  //!< FRAME:FILE pictures of the final memory
  long max_frames = -1;
  bool quiet = false;
  bool print = false;
  bool trace = false;
  bool overwrite = false;  //!< replace the memory OUT holds
  bool resume = false;     //!< continue the memory OUT holds
};

void print_memory(const pom::Memory& memory) {
  std::printf("%4s  %-12s %-8s %-22s %-20s %s\n", "id", "category", "state", "centre (m)",
              "size (m)", "related objects");
  for (const auto& [id, e] : memory.entries()) {
    const Eigen::Vector3d c = e.box.center(), s = e.box.extent();
    std::string rel;
    for (const pom::RelatedObject& r : e.related) {
      rel += (rel.empty() ? "" : ", ") + std::string(pom::to_string(r.relation)) + " " +
             std::to_string(r.other_id);
    }
    char centre[64], size[64];
    std::snprintf(centre, sizeof centre, "%6.2f %6.2f %6.2f", c.x(), c.y(), c.z());
    std::snprintf(size, sizeof size, "%5.2f %5.2f %5.2f", s.x(), s.y(), s.z());
    std::printf("%4lld  %-12s %-8s %-22s %-20s %s%s\n", static_cast<long long>(id),
                e.category.c_str(), std::string(pom::to_string(e.state)).c_str(), centre, size,
                rel.c_str(), e.dynamic ? "  [dynamic: not where last seen]" : "");
  }
}

// The command line; nullopt: run, else the exit code (0 after --help, 2 after a bad argument).
std::optional<int> parse(int argc, char** argv, Args& a) {
  pom::options::OptionSet opts(
      "pom_offline",
      "Runs the persistent object memory over a dataset folder (POM, TUM RGB-D or TUM keyframe\n"
      "layout) and writes OUT/memory.db and OUT/memory.json. Without --config the paper's\n"
      "values are used (config/memory.yaml lists them). --print lists the final memory.\n"
      "An OUT that already holds a memory (memory.db) is refused: --overwrite replaces it,\n"
      "--resume continues it (frames whose id the memory has recorded are skipped; run it with\n"
      "the same dataset and config). Neither works while another process has the memory open.");
  std::string max_frames;
  opts.add_cli_only("dataset", a.dataset, "dataset folder (required)")->type_name("DIR");
  opts.add_cli_only("config", a.config, "engine config (config/memory.yaml's keys)")
      ->type_name("FILE");
  opts.add_cli_only("out", a.out, "output folder (required)")->type_name("DIR");
  opts.add_flag("overwrite", a.overwrite,
                "replace the memory OUT holds (refused while another process has it open)");
  opts.add_flag("resume", a.resume,
                "continue the memory OUT holds: load it, skip the frames it has recorded, "
                "process the others");
  opts.add_cli_only("max_frames", max_frames, "process only the first N frames (default: all)")
      ->type_name("N");
  opts.add_cli_only("detector", a.detector,
                    "detector backend: auto, oracle, geometry or onnx (default: the config's "
                    "detector.type, auto: oracle when the dataset carries detections, else "
                    "geometry)")
      ->type_name("TYPE");
  opts.add_cli_only("draw", a.draw,
                    "after the run, draw the memory's boxes on frame FRAME (0-based) into FILE "
                    "(PNG or JPEG); may be repeated")
      ->type_name("FRAME:FILE");
  opts.add_flag("quiet", a.quiet, "no progress lines");
  opts.add_flag("print", a.print, "list the final memory");
  opts.add_flag("trace", a.trace, "one line per frame: what re-ID did with its observations");
  opts.plain_messages([](const std::string& arg) { return "unknown option " + arg; });
  opts.check([&] {
    if (opts.given("max_frames")) {
      char* end = nullptr;
      a.max_frames = std::strtol(max_frames.c_str(), &end, 10);
      if (*end || a.max_frames < 0) {
        throw pom::options::OptionError("--max-frames must be >= 0, got " + max_frames);
      }
    }
    if (a.dataset.empty() || a.out.empty()) {
      throw pom::options::OptionError("--dataset and --out are required");
    }
    for (const std::string& d : a.draw) {
      const auto colon = d.find(':');
      if (colon == 0 || colon == std::string::npos || colon + 1 == d.size() ||
          d.find_first_not_of("0123456789") != colon) {
        throw pom::options::OptionError(
            "--draw must be FRAME:FILE (FRAME a 0-based frame index), got " + d);
      }
    }
    if (a.overwrite && a.resume) {
      throw pom::options::OptionError("--overwrite and --resume exclude each other");
    }
  });
  return opts.parse(argc, argv);
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  if (const std::optional<int> code = parse(argc, argv, args)) return *code;
  try {
    namespace fs = std::filesystem;
    pom::UpdaterConfig config =
        args.config.empty() ? pom::UpdaterConfig{} : pom::load_updater_config(args.config);
    if (!args.detector.empty()) config.detector.type = args.detector;
    const pom::Dataset dataset = pom::Dataset::open(args.dataset);
    for (const std::string& d : args.draw) {
      if (std::stoul(d.substr(0, d.find(':'))) >= dataset.size()) {
        throw pom::InputError("--draw " + d + ": the dataset has " +
                              std::to_string(dataset.size()) + " frames");
      }
    }
    // "auto": the oracle when any frame of the dataset carries detections, else geometry.
    bool labelled = false;
    for (std::size_t i = 0; i < dataset.size() && !labelled; ++i)
      labelled = !dataset.spec(i).detections.empty();
    const std::unique_ptr<pom::Detector> detector = pom::make_detector(config.detector, labelled);
    fs::create_directories(args.out);
    const fs::path db_path = fs::path(args.out) / "memory.db";
    const bool holds_memory = pom::ObjectStore::exists(db_path.string());
    if (holds_memory && !args.overwrite && !args.resume) {
      throw pom::InputError(args.out + " already holds a memory (" + db_path.string() +
                            "): --resume continues it, --overwrite replaces it, or choose "
                            "another --out");
    }
    if (args.resume && !holds_memory) {
      throw pom::InputError("--resume: " + args.out + " holds no memory to continue (no " +
                            db_path.string() + ")");
    }
    // The store's lock first: --overwrite deletes the old file only once no one else has it.
    using Mode = pom::ObjectStore::OpenMode;
    pom::ObjectStore store(db_path.string(), args.overwrite ? Mode::kReplace
                                             : args.resume  ? Mode::kOpenOrCreate
                                                            : Mode::kCreateNew);
    pom::Memory memory(config.index);
    pom::MemoryUpdater updater(config);
    // --resume: the frames the memory has recorded (by id, with their stamps) are skipped.
    std::map<pom::FrameId, pom::StampNs> recorded;
    if (args.resume) {
      pom::MemorySnapshot snapshot = store.load();
      for (const pom::FrameRecord& f : snapshot.frames) recorded[f.frame_id] = f.stamp;
      memory.load(std::move(snapshot));
      if (const auto k = store.last_keyframe_stamp()) updater.continue_keyframes_after(*k);
    }
    const std::size_t n = args.max_frames >= 0
                              ? std::min<std::size_t>(dataset.size(), std::size_t(args.max_frames))
                              : dataset.size();
    std::cerr << "pom_offline: " << dataset.layout() << " dataset " << args.dataset << ", " << n
              << " frames, " << dataset.intrinsics().width << "x" << dataset.intrinsics().height
              << (args.config.empty() ? ", default config" : ", config " + args.config)
              << ", detector " << detector->name() << "\n";
    if (args.resume) {
      std::cerr << "pom_offline: resuming " << db_path.string() << ": " << memory.size()
                << " objects, " << recorded.size() << " frames recorded, version "
                << memory.version() << "\n";
    }
    // Narrations (narrations.jsonl, when the folder has one) set STATE with the built-in rules
    // after the frame they belong to, as the vlm_state node does.
    std::multimap<long long, pom::Narration> narrations;
    if (fs::exists(fs::path(args.dataset) / "narrations.jsonl")) {
      std::ifstream in(fs::path(args.dataset) / "narrations.jsonl");
      int line_no = 0;
      for (std::string line; std::getline(in, line);) {
        ++line_no;
        if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
        try {
          const auto j = nlohmann::json::parse(line);
          pom::Narration n;
          n.frame = j.at("frame").get<long long>();
          n.stamp = j.value("stamp_ns", 0LL);
          n.text = j.value("text", std::string());
          n.verb = j.value("verb", std::string());
          n.objects = j.value("objects", std::vector<std::string>{});
          pom::check_narration(n, "narration");
          narrations.emplace(n.frame, n);
        } catch (const std::exception& e) {
          throw pom::InputError("narrations.jsonl:" + std::to_string(line_no) + ": " + e.what());
        }
      }
    }
    int state_changes = 0;
    const bool tty = isatty(STDERR_FILENO);
    std::map<std::string, int> rejected;
    int bad_frames = 0, resumed = 0, detections = 0, lifted = 0, dynamic_matches = 0,
        duplicates = 0;
    double update_seconds = 0, detect_seconds = 0;
    const auto t0 = std::chrono::steady_clock::now();
    for (std::size_t i = 0; i < n; ++i) {
      const pom::DatasetFrameSpec& spec = dataset.spec(i);
      if (const auto it = recorded.find(spec.frame_id); it != recorded.end()) {
        if (it->second != spec.stamp) {
          throw pom::InputError("--resume: frame " + std::to_string(spec.frame_id) +
                                " of the memory has stamp " + std::to_string(it->second) +
                                " ns, the dataset's has " + std::to_string(spec.stamp) +
                                ": the memory was not made from this dataset");
        }
        ++resumed;
        continue;
      }
      // The frame's batches (re-ID, relations, narrations) reach the file together: a run
      // killed half-way stops between two frames, where --resume goes on.
      pom::ObjectStore::Group group(store);
      pom::FrameInput frame;
      try {
        frame = dataset.load(i);
        const auto td = std::chrono::steady_clock::now();
        frame.detections = detector->detect(frame);
        const auto t = std::chrono::steady_clock::now();
        detect_seconds += std::chrono::duration<double>(t - td).count();
        const pom::FrameReport r = updater.process(frame, memory, &store);
        update_seconds +=
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
        detections += r.detections;
        lifted += r.lifted;
        dynamic_matches += r.dynamic_matches;
        duplicates += r.duplicates_merged;
        for (const auto& [why, count] : r.rejected) rejected[why] += count;
        if (args.trace) {
          const Eigen::Vector3d shift =
              r.correction.R * frame.pose.t + r.correction.t - frame.pose.t;
          const Eigen::AngleAxisd aa(r.correction.R);
          const Eigen::Vector3d turn = aa.angle() * 180.0 / M_PI * aa.axis();
          std::fprintf(
              stderr,
              "frame %lld: lifted %d, static %d, carried %d, dynamic %d (late %d), "
              "created %d, duplicates %d, newly dynamic %d, revalidated %d, "
              "confirmed %d, dropped %d, absent %d; drift anchors %d, surface %d of %d in %d "
              "steps (%s, %.1f mm %.2f deg, %d unmeasured), correction at the camera (%.3f, %.3f, "
              "%.3f) m, "
              "rotation (%.2f, %.2f, %.2f) deg\n",
              static_cast<long long>(r.frame_id), r.lifted, r.static_matches, r.carried_matches,
              r.dynamic_matches, r.late_dynamic_matches, r.created, r.duplicates_merged,
              r.newly_dynamic, r.revalidated, r.confirmed, r.dropped_tentative, r.became_absent,
              r.drift_anchors, r.surface.inliers, r.surface.samples, r.surface.iterations,
              r.surface.used ? "used" : "kept", 1e3 * r.surface.change_m, r.surface.change_deg,
              r.surface.degenerate, shift.x(), shift.y(), shift.z(), turn.x(), turn.y(), turn.z());
        }
        const auto range = narrations.equal_range(frame.frame_id);
        for (auto it = range.first; it != range.second; ++it) {
          const pom::MemoryUpdate u = pom::state_update_from_narration(it->second, memory);
          if (u.ops.empty()) continue;
          const pom::PreparedUpdate p = memory.prepare(u);
          store.commit(p);
          memory.commit(p);
          ++state_changes;
        }
      } catch (const pom::InputError& e) {
        ++bad_frames;
        std::cerr << (tty ? "\r" : "") << "pom_offline: skipped frame " << i << ": " << e.what()
                  << "\n";
        group.commit();  // what the frame changed before the error is in the memory: keep it
        continue;
      }
      group.commit();
      if (!args.quiet && (tty || (i + 1) % 25 == 0 || i + 1 == n)) {
        std::fprintf(stderr, "%sframe %zu/%zu  objects %zu  dynamic %zu  version %llu%s",
                     tty ? "\r" : "", i + 1, n, memory.size(), memory.dynamic_ids().size(),
                     static_cast<unsigned long long>(memory.version()), tty ? "   " : "\n");
      }
    }
    if (tty && !args.quiet) std::fprintf(stderr, "\n");
    const double total =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    {
      std::ofstream json(fs::path(args.out) / "memory.json");
      json << pom::memory_to_json(memory) << "\n";
      if (!json)
        throw pom::StoreError("cannot write " + (fs::path(args.out) / "memory.json").string());
    }
    std::map<std::string, int> by_category;
    for (const auto& [id, e] : memory.entries()) ++by_category[e.category];
    const std::size_t updated = n - std::size_t(bad_frames) - std::size_t(resumed);
    std::cout << "pom_offline: " << updated << "/" << n << " frames in " << total << " s (update "
              << (updated > 0 ? 1000.0 * update_seconds / double(updated) : 0.0)
              << " ms/frame, detector " << detector->name() << " "
              << (updated > 0 ? 1000.0 * detect_seconds / double(updated) : 0.0)
              << " ms/frame); detections " << detections << ", lifted " << lifted
              << ", dynamic re-IDs " << dynamic_matches << ", duplicates merged " << duplicates
              << ", state changes " << state_changes << "\n";
    for (const auto& [why, count] : rejected)
      std::cout << "  dropped (" << why << "): " << count << "\n";
    if (args.resume) {
      std::cout << "  resumed: " << resumed << " frames the memory had recorded were skipped\n";
    }
    std::cout << "  memory: " << memory.size() << " objects (" << memory.dynamic_ids().size()
              << " dynamic), version " << memory.version() << ":";
    for (const auto& [c, k] : by_category) std::cout << " " << c << " x" << k;
    std::cout << "\n";
    if (args.print) {
      std::cout << std::flush;
      print_memory(memory);
      std::fflush(stdout);
    }
    for (const std::string& d : args.draw) {
      const std::size_t f = std::stoul(d.substr(0, d.find(':')));
      const std::string file = d.substr(d.find(':') + 1);
      const pom::FrameInput frame = dataset.load(f);
      int drawn = 0;
      const cv::Mat picture =
          pom::draw_memory_boxes(frame.rgb, frame.intrinsics, frame.pose, memory, &drawn);
      if (!cv::imwrite(file, picture)) throw pom::StoreError("--draw: cannot write " + file);
      std::cout << "  drew " << drawn << " boxes of the memory on frame " << f << " into " << file
                << "\n";
    }
    std::cout << "  wrote " << db_path.string() << " and "
              << (fs::path(args.out) / "memory.json").string() << "\n";
    return bad_frames == 0 ? 0 : 3;
  } catch (const std::exception& e) {
    std::cerr << "pom_offline: " << e.what() << "\n";
    return 1;
  }
}
