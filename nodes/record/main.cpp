// pom_record: writes DDS samples of POM topics into a recording (recording.hpp: an LCM event log
// of serialized samples), or imports a dataset folder as a recording of pom/frame (with the
// folder's oracle detections) and pom/narration samples.

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "convert.hpp"
#include "node.hpp"
#include "pom/io/dataset.hpp"
#include "pom/memory/errors.hpp"
#include "pom/memory/state_rules.hpp"
#include "raw_dds.hpp"
#include "recording.hpp"
#include "topic_registry.hpp"

using namespace pom;
using namespace pom::node;

namespace {

constexpr const char* kUsage =
    "usage: pom_record --topics T1,T2,...|all --out FILE [--duration S] [--domain N]\n"
    "       pom_record --import DIR --out FILE [--narrations FILE] [--max-frames N]\n"
    "  Records every sample of the named topics (pom/frame, pom/detections, pom/observations,\n"
    "  pom/narration, pom/memory_update/{reid,relations,state}, pom/update_ack, pom/object,\n"
    "  pom/frame_record,\n"
    "  pom/health) as serialized CDR into FILE, an LCM event log, until SIGINT/SIGTERM or S\n"
    "  seconds. --import turns a dataset folder (POM layout of pom_demo_scene / the simulator,\n"
    "  TUM RGB-D, TUM keyframes) into a recording of pom/frame samples with the folder's oracle\n"
    "  detections, plus pom/narration from DIR/narrations.jsonl when present (one JSON object a\n"
    "  line: {\"frame\": 12, \"stamp_ns\": ..., \"text\": \"...\", \"verb\": \"pick\", "
    "\"objects\": [\"mug\"]}).\n"
    "  Replay with pom_replay FILE.\n";

std::int64_t wall_us() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string summary(const RecordingWriter& w) {
  std::ostringstream s;
  s << w.events() << " samples";
  if (!w.counts().empty()) {
    s << " (";
    bool first = true;
    for (const auto& [t, n] : w.counts()) {
      s << (first ? "" : ", ") << t << " " << n;
      first = false;
    }
    s << ")";
  }
  return s.str();
}

// --------------------------------------------------------------------------------------------
int record(const NodeOptions& args, const std::string& topic_list, const std::string& out_path,
           double duration_s) {
  const std::vector<const TopicInfo*> topics = parse_topic_list(topic_list);
  Participant p(args.domain);
  std::vector<std::unique_ptr<RawReader>> readers;
  WaitSet ws(p);
  for (const TopicInfo* t : topics) {
    readers.push_back(std::make_unique<RawReader>(p, *t));
    ws.attach(readers.back()->get());
  }
  RecordingWriter out(out_path, topics, {{"source", "record"}, {"domain", args.domain}});
  std::string names;
  for (const TopicInfo* t : topics) names += std::string(names.empty() ? "" : ",") + t->name;
  log("record",
      "recording " + names + " on domain " + std::to_string(args.domain) + " to " + out_path);
  const auto start = std::chrono::steady_clock::now();
  auto last_flush = start;
  auto drain = [&]() {
    for (auto& r : readers) {
      r->take([&](const RawSample& s) {
        out.write(r->info(), s.dispose, wall_us(), s.bytes.data(), s.bytes.size());
      });
    }
  };
  while (!stop_requested()) {
    ws.wait(std::chrono::milliseconds(100));
    drain();
    const auto now = std::chrono::steady_clock::now();
    if (now - last_flush > std::chrono::seconds(1)) {
      out.flush();  // a killed recorder loses at most the last second
      last_flush = now;
    }
    if (duration_s > 0 && now - start >= std::chrono::duration<double>(duration_s)) break;
  }
  drain();  // what arrived while stopping
  out.close();
  const double secs =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::cout << "pom_record: wrote " << summary(out) << " to " << out_path << " in " << secs << " s"
            << std::endl;
  return 0;
}

// --------------------------------------------------------------------------------------------
struct NarrationLine {
  std::size_t frame = 0;
  std::int64_t stamp_ns = -1;  //!< -1: the frame's stamp
  std::string text, verb;
  std::vector<std::string> objects;
};

//! DIR/narrations.jsonl: {"frame", "stamp_ns", "text", "verb", "objects"} per line ("frame" is
//! the 0-based frame index of the dataset, as in detections.jsonl; "text" is required).
std::vector<NarrationLine> read_narrations(const std::string& path, std::size_t frames) {
  std::vector<NarrationLine> out;
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open");
  std::string line;
  for (int no = 1; std::getline(in, line); ++no) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::string where = path + ":" + std::to_string(no) + ": ";
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(line);
    } catch (const std::exception& e) {
      throw InputError(where + "not JSON (" + e.what() + ")");
    }
    if (!j.is_object()) throw InputError(where + "not a JSON object");
    NarrationLine n;
    if (!j.contains("frame") || !j["frame"].is_number_integer() ||
        j["frame"].get<long long>() < 0) {
      throw InputError(where + "\"frame\" must be a frame index >= 0");
    }
    n.frame = std::size_t(j["frame"].get<long long>());
    if (n.frame >= frames) {
      throw InputError(where + "frame " + std::to_string(n.frame) + " is past the dataset's " +
                       std::to_string(frames) + " frames");
    }
    if (!j.contains("text") || !j["text"].is_string())
      throw InputError(where + "\"text\" must be a string");
    n.text = j["text"].get<std::string>();
    if (j.contains("stamp_ns")) {
      if (!j["stamp_ns"].is_number_integer())
        throw InputError(where + "\"stamp_ns\" must be an integer");
      n.stamp_ns = j["stamp_ns"].get<std::int64_t>();
    }
    if (j.contains("verb")) {
      if (!j["verb"].is_string()) throw InputError(where + "\"verb\" must be a string");
      n.verb = j["verb"].get<std::string>();
    }
    if (j.contains("objects")) {
      if (!j["objects"].is_array())
        throw InputError(where + "\"objects\" must be an array of strings");
      for (const auto& o : j["objects"]) {
        if (!o.is_string()) throw InputError(where + "\"objects\" must be an array of strings");
        n.objects.push_back(o.get<std::string>());
      }
      Narration named;  // its nouns, held to the bounds of every narration reader
      named.objects = n.objects;
      check_narration(named, where + "narration");
    }
    out.push_back(std::move(n));
  }
  std::stable_sort(out.begin(), out.end(), [](const NarrationLine& a, const NarrationLine& b) {
    return a.frame < b.frame;
  });
  return out;
}

int import(const NodeOptions& args, const std::string& dir, const std::string& out_path,
           std::string narrations_path, long max_frames) {
  namespace fs = std::filesystem;
  const Dataset ds = Dataset::open(dir);
  const std::size_t n =
      max_frames >= 0 ? std::min<std::size_t>(ds.size(), std::size_t(max_frames)) : ds.size();
  if (narrations_path.empty() && fs::exists(fs::path(dir) / "narrations.jsonl")) {
    narrations_path = (fs::path(dir) / "narrations.jsonl").string();
  }
  const std::vector<NarrationLine> narrations = narrations_path.empty()
                                                    ? std::vector<NarrationLine>{}
                                                    : read_narrations(narrations_path, ds.size());
  // The serializer is the sertype of a real writer (nothing is published): the bytes are the
  // ones pom_replay --dataset would put on the wire for the same frame.
  Participant p(args.domain);
  const TopicInfo& frame_topic = find_topic(topics::kFrame);
  const TopicInfo& narration_topic = find_topic(topics::kNarration);
  RawWriter frames(p, frame_topic);
  RawWriter narration_writer(p, narration_topic);
  std::vector<const TopicInfo*> listed = {&frame_topic};
  if (!narrations.empty()) listed.push_back(&narration_topic);
  RecordingWriter out(out_path, listed,
                      {{"source", "import"},
                       {"dataset", fs::absolute(dir).string()},
                       {"layout", ds.layout()},
                       {"frames", n}});
  std::size_t next_narration = 0, skipped = 0;
  const auto start = std::chrono::steady_clock::now();
  for (std::size_t i = 0; i < n && !stop_requested(); ++i) {
    StampNs stamp = ds.spec(i).stamp;
    try {
      const FrameInput f = ds.load(i);
      stamp = f.stamp;
      Msg<pom_msgs_Frame> m(&pom_msgs_Frame_desc);
      to_msg(f, *m, ds.depth_scale());  // depth as 16UC1 at the folder's scale, as the sensor
      const std::vector<std::uint8_t> bytes = frames.serialize(&*m);
      out.write(frame_topic, false, f.stamp / 1000, bytes.data(), bytes.size());
    } catch (const InputError& e) {
      log("record", std::string("import: skipping frame ") + std::to_string(i) + ": " + e.what());
      ++skipped;
    }
    for (; next_narration < narrations.size() && narrations[next_narration].frame == i;
         ++next_narration) {
      const NarrationLine& l = narrations[next_narration];
      Msg<pom_msgs_Narration> m(&pom_msgs_Narration_desc);
      m->frame_id = FrameId(i);
      m->stamp_ns = l.stamp_ns >= 0 ? l.stamp_ns : stamp;
      m->text = dup(l.text);
      m->verb = dup(l.verb);
      m->objects._length = m->objects._maximum = std::uint32_t(l.objects.size());
      m->objects._release = true;
      m->objects._buffer = l.objects.empty()
                               ? nullptr
                               : static_cast<char**>(dds_alloc(sizeof(char*) * l.objects.size()));
      for (std::size_t k = 0; k < l.objects.size(); ++k) m->objects._buffer[k] = dup(l.objects[k]);
      const std::vector<std::uint8_t> bytes = narration_writer.serialize(&*m);
      out.write(narration_topic, false, m->stamp_ns / 1000, bytes.data(), bytes.size());
    }
  }
  out.close();
  const double secs =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::cout << "pom_record: imported " << ds.layout() << " dataset " << dir << " (" << n - skipped
            << "/" << n << " frames) as " << summary(out) << " to " << out_path << " in " << secs
            << " s" << std::endl;
  return skipped == 0 ? 0 : 3;
}

}  // namespace

int main(int argc, char** argv) {
  NodeOptions args;
  args.name = "record";
  std::string topic_list, out_path, import_dir, narrations;
  double duration_s = 0;
  long max_frames = -1;
  options::OptionSet set("pom_record", kUsage);
  declare_common(set, args);
  set.add_cli_only("topics", topic_list, "topics to record (T1,T2,... or all)");
  set.add_cli_only("out", out_path, "the recording to write")->required();
  set.add_cli_only("duration", duration_s, "stop after S seconds (0: on SIGINT/SIGTERM)")
      ->check(CLI::NonNegativeNumber);
  set.add_cli_only("import", import_dir, "a dataset folder to turn into a recording");
  set.add_cli_only("narrations", narrations, "narrations.jsonl of the imported dataset");
  set.add_cli_only("max_frames", max_frames, "import at most N frames (-1: all)");
  set.check([&] {
    if (import_dir.empty() == topic_list.empty()) {
      throw options::OptionError("give either --topics or --import");
    }
    if (!topic_list.empty()) {
      try {
        parse_topic_list(topic_list);  // unknown names are usage errors
      } catch (const std::exception& e) {
        throw options::OptionError(std::string("--topics: ") + e.what());
      }
    }
  });
  if (const auto code = set.parse(argc, argv)) return *code;
  use_dds_config(args);
  install_stop_handlers();
  try {
    if (!import_dir.empty()) return import(args, import_dir, out_path, narrations, max_frames);
    use_security(args);
    return record(args, topic_list, out_path, duration_s);
  } catch (const std::exception& e) {
    std::cerr << "pom_record: " << e.what() << std::endl;
    return 1;
  }
}
