// The recording format's per-sample checksums (nodes/record/recording.hpp, version 2): a
// flipped byte anywhere in a sample is found and the sample named, the samples after it are
// still read; a version 1 file (no checksums) is still read and says it cannot be checked.
#include "recording.hpp"

#include <arpa/inet.h>
#include <gtest/gtest.h>

#include <fstream>
#include <iterator>

#include "temp_dir.hpp"
#include "topic_registry.hpp"

namespace pom::node {
namespace {

std::vector<std::uint8_t> payload(std::size_t n, std::uint8_t seed) {
  std::vector<std::uint8_t> b(n);
  for (std::size_t i = 0; i < n; ++i) b[i] = std::uint8_t(seed + 31 * i);
  return b;
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

void spit(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

std::vector<RecordedEvent> read_all(const std::string& path) {
  RecordingReader r(path);
  std::vector<RecordedEvent> out;
  RecordedEvent e;
  while (r.next(e)) out.push_back(e);
  return out;
}

TEST(RecordingChecksums, AFlippedByteIsFoundNamedAndTheRestStillRead) {
  test::TempDir d("recording_crc");
  const std::string file = d / "three.lcm";
  const TopicInfo& t = find_topic(topics::kNarration);
  const auto a = payload(1000, 1), b = payload(5000, 2), c = payload(300, 3);
  {
    RecordingWriter w(file, {&t}, {{"source", "test"}});
    w.write(t, false, 10, a.data(), a.size());
    w.write(t, false, 20, b.data(), b.size());
    w.write(t, false, 30, c.data(), c.size());
  }
  {
    RecordingReader r(file);
    EXPECT_EQ(r.version(), 2);
    EXPECT_TRUE(r.has_checksums());
    EXPECT_EQ(r.header().value("checksum", ""), "crc32");
  }
  const auto clean = read_all(file);
  ASSERT_EQ(clean.size(), 3u);
  for (const RecordedEvent& e : clean) EXPECT_TRUE(e.intact()) << e.damage;
  EXPECT_EQ(clean[1].bytes, b);  // the checksum is not part of the sample

  // Flip 2,000 bytes in the middle of the second sample: the CDR would still parse.
  std::string bytes = slurp(file);
  const std::string needle(reinterpret_cast<const char*>(b.data()), 64);
  const std::size_t at = bytes.find(needle);
  ASSERT_NE(at, std::string::npos);
  for (std::size_t i = 1000; i < 3000; ++i) bytes[at + i] = char(~bytes[at + i]);
  spit(file, bytes);
  const auto damaged = read_all(file);
  ASSERT_EQ(damaged.size(), 3u);
  EXPECT_TRUE(damaged[0].intact());
  EXPECT_FALSE(damaged[1].intact());
  EXPECT_EQ(damaged[1].event, 2);
  EXPECT_NE(damaged[1].damage.find("checksum"), std::string::npos) << damaged[1].damage;
  EXPECT_NE(damaged[1].damage.find("5000 bytes"), std::string::npos) << damaged[1].damage;
  EXPECT_GT(damaged[1].offset, damaged[0].offset);
  EXPECT_TRUE(damaged[2].intact());
  EXPECT_EQ(damaged[2].bytes, c);

  // A flipped byte in the checksum itself is found too.
  std::string fresh;
  {
    RecordingWriter w(d / "one.lcm", {&t}, {{"source", "test"}});
    w.write(t, false, 10, a.data(), a.size());
  }
  fresh = slurp(d / "one.lcm");
  const std::size_t crc_at = fresh.find(std::string(reinterpret_cast<const char*>(a.data()), 64));
  ASSERT_NE(crc_at, std::string::npos);
  fresh[crc_at + a.size() + 2] = char(fresh[crc_at + a.size() + 2] ^ 0x10);
  spit(d / "one.lcm", fresh);
  const auto one = read_all(d / "one.lcm");
  ASSERT_EQ(one.size(), 1u);
  EXPECT_FALSE(one[0].intact());
}

TEST(RecordingChecksums, AVersionOneFileIsReadWithoutChecks) {
  test::TempDir d("recording_v1");
  const TopicInfo& t = find_topic(topics::kNarration);
  const auto a = payload(700, 9);
  // A version 1 file as the earlier recorder wrote it: the header without "checksum", samples
  // without the 4 trailing bytes.
  lcm_eventlog_t* log = lcm_eventlog_create((d / "v1.lcm").c_str(), "w");
  ASSERT_NE(log, nullptr);
  auto put = [&](const std::string& channel, const void* data, std::size_t size) {
    lcm_eventlog_event_t e{};
    e.timestamp = 1;
    e.channellen = std::int32_t(channel.size());
    e.datalen = std::int32_t(size);
    e.channel = const_cast<char*>(channel.c_str());
    e.data = const_cast<void*>(data);
    ASSERT_EQ(lcm_eventlog_write_event(log, &e), 0);
  };
  const std::string header =
      R"({"format": "pom.recording", "version": 1, "created_ns": 1, "source": "record", )"
      R"("topics": [{"topic": "pom/narration", "type": "pom_msgs::Narration"}]})";
  put(kRecordingHeaderChannel, header.data(), header.size());
  put(sample_channel(t, false), a.data(), a.size());
  const std::string end = R"({"events": 1, "counts": {"pom/narration": 1}})";
  put(kRecordingEndChannel, end.data(), end.size());
  lcm_eventlog_destroy(log);

  RecordingReader r(d / "v1.lcm");
  EXPECT_EQ(r.version(), 1);
  EXPECT_FALSE(r.has_checksums());
  RecordedEvent e;
  ASSERT_TRUE(r.next(e));
  EXPECT_TRUE(e.intact());
  EXPECT_EQ(e.bytes, a);
  EXPECT_FALSE(r.next(e));
  EXPECT_TRUE(r.closed_cleanly());
}

TEST(RecordingChecksums, AnUnknownVersionIsRefusedNamingTheOnesRead) {
  test::TempDir d("recording_v9");
  lcm_eventlog_t* log = lcm_eventlog_create((d / "v9.lcm").c_str(), "w");
  ASSERT_NE(log, nullptr);
  const std::string header = R"({"format": "pom.recording", "version": 9})";
  lcm_eventlog_event_t e{};
  e.channellen = std::int32_t(std::string(kRecordingHeaderChannel).size());
  e.datalen = std::int32_t(header.size());
  e.channel = const_cast<char*>(kRecordingHeaderChannel);
  e.data = const_cast<char*>(header.data());
  ASSERT_EQ(lcm_eventlog_write_event(log, &e), 0);
  lcm_eventlog_destroy(log);
  try {
    RecordingReader r(d / "v9.lcm");
    ADD_FAILURE() << "version 9 was read";
  } catch (const RecordingError& x) {
    EXPECT_NE(std::string(x.what()).find("versions 1 to 2"), std::string::npos) << x.what();
  }
}

}  // namespace
}  // namespace pom::node
