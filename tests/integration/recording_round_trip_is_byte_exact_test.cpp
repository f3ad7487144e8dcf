// A recording round trip is byte-exact: pom_record takes the samples a publisher writes (frames
// of several hundred kB, narrations, keyed transient-local object entries and a disposal) as
// the CDR bytes the publisher serialized; pom_replay of that file, recorded again, gives the
// same bytes, topic by topic, sample by sample, at the recorded pace.
#include <algorithm>
#include <csignal>
#include <set>

#include "recording_test_util.hpp"

namespace pom::rectest {
namespace {

constexpr int kDomainFirst = 40;   // publisher -> first recording
constexpr int kDomainSecond = 41;  // replay of the first -> second recording

const char* kTopics = "pom/frame,pom/narration,pom/object";

bool is_dispose(const LcmEvent& e) {
  return e.channel.size() > 8 && e.channel.compare(e.channel.size() - 8, 8, "|dispose") == 0;
}

//! The samples of one topic by instance: DDS keeps the order of the samples of an instance,
//! not across instances. pom/object is keyed by its int64 id, the first field (after the 4-byte
//! encapsulation header, in samples and in disposal keys alike); the other topics are keyless.
std::map<std::int64_t, std::vector<const LcmEvent*>> by_instance(
    const std::string& topic, const std::vector<LcmEvent>& samples) {
  std::map<std::int64_t, std::vector<const LcmEvent*>> out;
  for (const LcmEvent& e : samples) {
    std::int64_t id = 0;
    if (topic == "pom/object") std::memcpy(&id, e.data.data() + 4, sizeof id);
    out[id].push_back(&e);
  }
  return out;
}

void expect_same_samples(const std::string& topic, const std::vector<LcmEvent>& a,
                         const std::vector<LcmEvent>& b) {
  SCOPED_TRACE(topic);
  const auto x = by_instance(topic, a), y = by_instance(topic, b);
  ASSERT_EQ(x.size(), y.size());
  for (const auto& [id, xs] : x) {
    SCOPED_TRACE("instance " + std::to_string(id));
    ASSERT_TRUE(y.count(id));
    const std::vector<const LcmEvent*>& xv = xs;
    const std::vector<const LcmEvent*>& yv = y.at(id);
    ASSERT_EQ(xv.size(), yv.size());
    for (std::size_t i = 0; i < xv.size(); ++i) {
      EXPECT_EQ(xv[i]->channel, yv[i]->channel) << "sample " << i;
      EXPECT_TRUE(xv[i]->data == yv[i]->data) << "sample " << i << " differs";
    }
  }
}

TEST(RecordingRoundTrip, ReplayedRecordingHasTheRecordedBytesAndThoseAreThePublishedOnes) {
  TempDir d("rec_roundtrip");
  const auto t0 = std::chrono::steady_clock::now();
  {
    Process rec(
        bin("pom_record"),
        {"--topics", kTopics, "--out", d / "first.lcm", "--domain", std::to_string(kDomainFirst)},
        d / "record1.log");
    ASSERT_EQ(run(bin("pom_test_publisher"),
                  {"--originals", d / "originals.lcm", "--domain", std::to_string(kDomainFirst)},
                  d / "publisher.log", 30s),
              0)
        << read_text(d / "publisher.log");
    std::this_thread::sleep_for(200ms);  // the writers' disposals at their deletion
    EXPECT_EQ(rec.stop(SIGINT), 0) << read_text(d / "record1.log");
  }
  {
    Process rec(
        bin("pom_record"),
        {"--topics", kTopics, "--out", d / "second.lcm", "--domain", std::to_string(kDomainSecond)},
        d / "record2.log");
    ASSERT_EQ(run(bin("pom_replay"),
                  {d / "first.lcm", "--rate", "1", "--readers", "1", "--domain",
                   std::to_string(kDomainSecond), "--timeout", "20"},
                  d / "replay.log", 60s),
              0)
        << read_text(d / "replay.log");
    std::this_thread::sleep_for(200ms);
    EXPECT_EQ(rec.stop(SIGINT), 0) << read_text(d / "record2.log");
  }
  std::cout << "round trip took "
            << std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()
            << " s\n";

  const auto originals = samples_by_topic(read_lcm(d / "originals.lcm"));
  const auto first_events = read_lcm(d / "first.lcm");
  const auto first = samples_by_topic(first_events);
  const auto second_events = read_lcm(d / "second.lcm");
  const auto second = samples_by_topic(second_events);

  // Plain LCM logs: event numbers from 0, the header first, the end event last.
  ASSERT_GE(first_events.size(), 3u);
  for (std::size_t i = 0; i < first_events.size(); ++i)
    EXPECT_EQ(first_events[i].number, std::int64_t(i));
  EXPECT_EQ(first_events.front().channel, "pom/recording");
  EXPECT_EQ(first_events.back().channel, "pom/recording/end");
  EXPECT_NE(first_events.front().data.find("\"format\":\"pom.recording\""), std::string::npos);
  for (std::size_t i = 1; i < first_events.size(); ++i) {
    EXPECT_GE(first_events[i].stamp_us, first_events[i - 1].stamp_us) << "event " << i;
  }

  // Replayed and recorded again: the same bytes, topic by topic, instance by instance, in order.
  ASSERT_EQ(first.size(), 3u);
  ASSERT_EQ(second.size(), first.size());
  for (const auto& [topic, samples] : first) {
    ASSERT_EQ(second.at(topic).size(), samples.size()) << topic;
    expect_same_samples(topic, samples, second.at(topic));
  }
  EXPECT_EQ(first.at("pom/frame")[0].channel, "pom/frame|pom_msgs::Frame");
  EXPECT_GT(first.at("pom/frame")[1].data.size(), 2'000'000u);  // the 640x480 frame

  // And they are the bytes the publisher serialized, disposal keys included. Deleting the
  // publisher's writer disposes nothing (the state profile turns autodispose off), so the
  // recording holds exactly the originals.
  for (const auto& [topic, samples] : originals) {
    const std::vector<LcmEvent>& recorded = first.at(topic);
    if (topic == "pom/object") {
      const auto inst = by_instance(topic, recorded);
      for (std::int64_t id : {1, 3}) {
        ASSERT_TRUE(inst.count(id)) << "object " << id;
        EXPECT_FALSE(is_dispose(*inst.at(id).back())) << "object " << id;
      }
    }
    expect_same_samples(topic, recorded, samples);
  }

  // At the recorded pace: the replay spans about as long as the original.
  auto span = [](const std::map<std::string, std::vector<LcmEvent>>& m) {
    std::int64_t lo = INT64_MAX, hi = INT64_MIN;
    for (const auto& [t, v] : m)
      for (const LcmEvent& e : v) lo = std::min(lo, e.stamp_us), hi = std::max(hi, e.stamp_us);
    return double(hi - lo) / 1e6;
  };
  EXPECT_GT(span(second), 0.8 * span(first)) << span(first) << " s recorded";

  // The file checks out.
  EXPECT_EQ(run(bin("pom_replay"), {d / "second.lcm", "--check"}, d / "check.log"), 0)
      << read_text(d / "check.log");
  EXPECT_NE(read_text(d / "check.log").find("pom/frame: 3"), std::string::npos)
      << read_text(d / "check.log");
}

}  // namespace
}  // namespace pom::rectest
