// pom_fuzz_seeds OUT: valid inputs for the fuzz targets, made by the code that writes them, so
// the fuzzers start from real samples rather than from nothing:
//   OUT/idl/<topic>-<n>        registry index byte + a serialized sample of that topic
//   OUT/recording/seed.lcm     a closed recording of those samples
//   OUT/dataset/<file>         selector byte + the valid text of each dataset file
// (the YAML target's seeds are config/*.yaml).
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "convert.hpp"
#include "demo_scene.hpp"
#include "pom/memory/memory_updater.hpp"
#include "raw_dds.hpp"
#include "recording.hpp"
#include "topic_registry.hpp"

namespace fs = std::filesystem;
using namespace pom;
using namespace pom::node;

namespace {

struct Seed {
  const TopicInfo* topic;
  std::vector<std::uint8_t> bytes;
};

// The registry index of `t` (an entry of topic_registry()).
std::size_t index_of(const TopicInfo& t) { return std::size_t(&t - topic_registry().data()); }

template <typename Msg>
Seed serialize(const Participant& p, const char* topic, Msg& m) {
  const TopicInfo& info = find_topic(topic);
  const Topic keep = make_topic(p, topic);
  const SerdataPtr d(ddsi_serdata_from_sample(domain_sertype(p, info), SDK_DATA, &m));
  Seed s{&info, serdata_bytes(d.get())};
  dds_sample_free(&m, info.descriptor, DDS_FREE_CONTENTS);
  return s;
}

void write_file(const fs::path& p, const std::vector<std::uint8_t>& bytes) {
  std::ofstream(p, std::ios::binary)
      .write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: pom_fuzz_seeds OUT\n");
    return 2;
  }
  const fs::path out = argv[1];
  for (const char* d : {"idl", "recording", "dataset"}) fs::create_directories(out / d);
  setenv("CYCLONEDDS_URI", "file://" POM_SOURCE_DIR "/config/dds.xml", 0);
  const Participant p(std::getenv("POM_FUZZ_DOMAIN") ? std::atoi(std::getenv("POM_FUZZ_DOMAIN"))
                                                     : 229);

  // Two frames of the demo scene, small, processed into a memory.
  const test::DemoSequence seq = test::make_demo_sequence(64, 48, 2);
  Memory memory;
  MemoryUpdater updater(UpdaterConfig{});
  for (const FrameInput& f : seq.frames) updater.process(f, memory, nullptr);

  std::vector<Seed> seeds;
  {
    pom_msgs_Frame m{};
    to_msg(seq.frames.front(), m);
    seeds.push_back(serialize(p, topics::kFrame, m));
  }
  {
    pom_msgs_Detections m{};
    const FrameInput& f = seq.frames.front();
    to_msg(f.frame_id, f.stamp, f.detections, f.rgb.size(), m);
    seeds.push_back(serialize(p, topics::kDetections, m));
  }
  for (const auto& [id, e] : memory.entries()) {
    pom_msgs_ObjectEntry m{};
    to_msg(e, memory.version(), m);
    seeds.push_back(serialize(p, topics::kObject, m));
    if (seeds.size() > 6) break;
  }
  if (!memory.frames().empty()) {
    pom_msgs_FrameRecord m{};
    to_msg(memory.frames().back(), m);
    seeds.push_back(serialize(p, topics::kFrameRecord, m));
    MemoryUpdate u;
    u.update_id = make_update_id(Role::kReid, 1, 1);
    u.frame = memory.frames().back();
    pom_msgs_MemoryUpdate mu{};
    to_msg(u, 1, 1, mu);
    seeds.push_back(serialize(p, topics::kMemoryUpdateReid, mu));
  }

  std::vector<const TopicInfo*> recorded;
  for (std::size_t i = 0; i < seeds.size(); ++i) {
    std::vector<std::uint8_t> bytes = {std::uint8_t(index_of(*seeds[i].topic))};
    bytes.insert(bytes.end(), seeds[i].bytes.begin(), seeds[i].bytes.end());
    write_file(out / "idl" / ("seed-" + std::to_string(i)), bytes);
    bool known = false;
    for (const TopicInfo* t : recorded) known = known || t == seeds[i].topic;
    if (!known) recorded.push_back(seeds[i].topic);
  }
  {
    RecordingWriter w((out / "recording" / "seed.lcm").string(), recorded,
                      nlohmann::json{{"source", "record"}});
    std::int64_t us = 1'700'000'000'000'000;
    for (const Seed& s : seeds) w.write(*s.topic, false, us++, s.bytes.data(), s.bytes.size());
    w.close();
  }
  // The dataset target's files, in its selector order.
  const char* files[] = {
      ("{\"frame\": 0, \"detections\": [{\"category\": \"mug\", \"score\": 0.9, \"box\": [1, 1, "
       "3, 2], \"mask\": \"masks/m.png\"}]}\n"),
      "0.0 0 0 1 0 0 0 1\n0.1 0.1 0 1 0 0 0 1\n", "0.0 rgb/0.png\n0.1 rgb/1.png\n",
      "0.0 depth/0.png\n0.1 depth/1.png\n",
      "width: 8\nheight: 6\ndepth_scale: 1000\nhfov_deg: 60\n"};
  for (std::size_t i = 0; i < 5; ++i) {
    std::vector<std::uint8_t> bytes = {std::uint8_t(i)};
    bytes.insert(bytes.end(), files[i], files[i] + std::string(files[i]).size());
    write_file(out / "dataset" / ("seed-" + std::to_string(i)), bytes);
  }
  std::printf("pom_fuzz_seeds: %zu samples in %s\n", seeds.size(), out.c_str());
  return 0;
}
