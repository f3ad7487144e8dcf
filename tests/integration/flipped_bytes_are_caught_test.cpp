// Corruption that keeps the CDR valid is caught (nodes/record/README.md, format version 2):
// 2,000 flipped pixel bytes in one frame of a recording make `pom_replay --check` fail (exit 4)
// naming the sample, and a replay publishes every other sample but never that one (counted,
// exit 4). A version 1 recording (no checksums) still replays, with a warning.
#include <algorithm>
#include <csignal>
#include <cstring>
#include <nlohmann/json.hpp>

#include "graph_fixture.hpp"
#include "recording_test_util.hpp"

namespace pom::rectest {
namespace {

constexpr int kDomainFlipped = 86;
constexpr int kDomainVersion1 = 88;

//! Byte offset of each event's data in an LCM log (28-byte header, then the channel).
std::vector<std::size_t> data_offsets(const std::string& bytes) {
  std::vector<std::size_t> out;
  auto be = [&](std::size_t at) {
    std::uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v = (v << 8) | std::uint8_t(bytes.at(at + std::size_t(i)));
    return v;
  };
  for (std::size_t p = 0; p + 28 <= bytes.size();) {
    const std::size_t cl = be(p + 20), dl = be(p + 24);
    out.push_back(p + 28 + cl);
    p += 28 + cl + dl;
  }
  return out;
}

void write_bytes(const std::string& path, const std::string& b) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << b;
}

//! The frame ids of the pom/frame samples of a recording (the int64 after the 4-byte
//! encapsulation header).
std::vector<std::int64_t> frame_ids(const std::string& path) {
  std::vector<std::int64_t> ids;
  const auto by_topic = samples_by_topic(read_lcm(path));
  if (!by_topic.count("pom/frame")) return ids;
  for (const LcmEvent& e : by_topic.at("pom/frame")) {
    std::int64_t id = 0;
    std::memcpy(&id, e.data.data() + 4, sizeof id);
    ids.push_back(id);
  }
  return ids;
}

//! `events` as an LCM event log in the version 1 format: the header says version 1 and names
//! no checksum, the samples lose their 4 trailing checksum bytes.
void write_version1(const std::string& path, const std::vector<LcmEvent>& events) {
  std::string out;
  auto be = [&](std::uint64_t v, int n) {
    for (int i = n - 1; i >= 0; --i) out.push_back(char((v >> (8 * i)) & 0xff));
  };
  for (const LcmEvent& e : events) {
    std::string data = e.data;
    if (e.channel == "pom/recording") {
      nlohmann::json h = nlohmann::json::parse(data);
      h["version"] = 1;
      h.erase("checksum");
      data = h.dump();
    } else if (e.channel != "pom/recording/end") {
      data.resize(data.size() - 4);
    }
    be(0xEDA1DA01u, 4);
    be(std::uint64_t(e.number), 8);
    be(std::uint64_t(e.stamp_us), 8);
    be(e.channel.size(), 4);
    be(data.size(), 4);
    out += e.channel;
    out += data;
  }
  write_bytes(path, out);
}

struct Outcome {
  int code;
  std::string out;
};

Outcome replay(const TempDir& d, const std::string& tag, std::vector<std::string> args) {
  const std::string log = d / (tag + ".log");
  const int code = run(bin("pom_replay"), args, log, 120s);
  return {code, read_text(log)};
}

//! Replays `file` at 8x the recorded pace into a recorder of pom/frame; returns the replay.
Outcome replay_into_recorder(const TempDir& d, const std::string& tag, const std::string& file,
                             int domain) {
  Process rec(bin("pom_record"),
              {"--topics", "pom/frame", "--out", d / (tag + "_seen.lcm"), "--domain",
               std::to_string(domain)},
              d / (tag + "_record.log"));
  Outcome r = replay(d, tag,
                     {file, "--rate", "8", "--readers", "1", "--domain", std::to_string(domain),
                      "--timeout", "20", "--report", d / (tag + ".json")});
  std::this_thread::sleep_for(300ms);
  EXPECT_EQ(rec.stop(SIGINT), 0) << read_text(d / (tag + "_record.log"));
  return r;
}

//! The reference dataset (the demo scene) imported as d/good.lcm.
void import_reference(const TempDir& d) {
  ASSERT_EQ(
      run(bin("pom_record"), {"--import", pom::test::reference().dataset, "--out", d / "good.lcm"},
          d / "import.log"),
      0)
      << read_text(d / "import.log");
}

TEST(FlippedBytes, FailTheCheckNamingTheSampleAndAreNeverPublished) {
  TempDir d("flipped");
  import_reference(d);
  const Outcome good = replay(d, "check_good", {d / "good.lcm", "--check"});
  EXPECT_EQ(good.code, 0) << good.out;
  EXPECT_NE(good.out.find("POM recording v2"), std::string::npos) << good.out;

  // 2,000 bytes of frame 10's colour image flipped: event 11 (event 0 is the header).
  std::string bytes = read_text(d / "good.lcm");
  const auto events = read_lcm(d / "good.lcm");
  const auto offsets = data_offsets(bytes);
  ASSERT_EQ(events[11].channel, "pom/frame|pom_msgs::Frame");
  ASSERT_GT(events[11].data.size(), 200'000u);  // 320x240 colour and depth
  const std::size_t pixels = offsets[11] + 50'000;
  for (std::size_t i = 0; i < 2000; ++i) bytes[pixels + i] = char(bytes[pixels + i] ^ 0x5a);
  write_bytes(d / "flipped.lcm", bytes);

  const Outcome check = replay(d, "check_flipped", {d / "flipped.lcm", "--check"});
  EXPECT_EQ(check.code, 4) << check.out;
  const std::string named = "event 11 at byte " +
                            std::to_string(offsets[11] - 28 - events[11].channel.size()) +
                            " (pom/frame): checksum";
  EXPECT_NE(check.out.find(named), std::string::npos) << check.out;
  EXPECT_NE(check.out.find("1 sample fails its checksum"), std::string::npos) << check.out;

  // Replayed: every frame but that one reaches the bus.
  const Outcome r = replay_into_recorder(d, "replay_flipped", d / "flipped.lcm", kDomainFlipped);
  EXPECT_EQ(r.code, 4) << r.out;
  EXPECT_NE(r.out.find("not published"), std::string::npos) << r.out;
  const auto report = nlohmann::json::parse(read_text(d / "replay_flipped.json"));
  EXPECT_EQ(report["refused"], 1) << report.dump();
  EXPECT_EQ(report["frames"], 73) << report.dump();
  const std::vector<std::int64_t> seen = frame_ids(d / "replay_flipped_seen.lcm");
  EXPECT_EQ(seen.size(), 73u);
  EXPECT_EQ(std::count(seen.begin(), seen.end(), 10), 0);
  EXPECT_EQ(std::count(seen.begin(), seen.end(), 11), 1);
}

TEST(FlippedBytes, AVersionOneRecordingStillReplaysWithAWarning) {
  TempDir d("version1");
  import_reference(d);
  // Written back as the version 1 recorder did: no "checksum" in the header, no trailing CRC.
  const auto events = read_lcm(d / "good.lcm");
  write_version1(d / "v1.lcm", events);
  const Outcome check = replay(d, "check_v1", {d / "v1.lcm", "--check"});
  EXPECT_EQ(check.code, 0) << check.out;
  EXPECT_NE(check.out.find("no per-sample checksums"), std::string::npos) << check.out;
  const Outcome r = replay_into_recorder(d, "replay_v1", d / "v1.lcm", kDomainVersion1);
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("no per-sample checksums"), std::string::npos) << r.out;
  EXPECT_EQ(frame_ids(d / "replay_v1_seen.lcm").size(), 74u);
}

}  // namespace
}  // namespace pom::rectest
