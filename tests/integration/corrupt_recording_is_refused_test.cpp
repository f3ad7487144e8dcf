// A corrupt or truncated recording gives a clear error (exit 4, a message naming the file, the
// event and the byte offset), never a crash (a damaged sample is caught by its checksum, and a
// damaged one whose checksum was made to match by the CDR check); a recording that merely lacks its
// end event (the recorder was killed) replays its complete events with a warning. Also: the
// importer turns a small POM dataset folder with narrations.jsonl into pom/frame and pom/narration
// samples.
#include <opencv2/imgcodecs.hpp>

#include "recording.hpp"
#include "recording_test_util.hpp"

namespace pom::rectest {
namespace {

constexpr int kDomain = 42;

//! A POM-layout dataset folder of `n` 64x48 frames with one box detection each and two
//! narrations.
void write_tiny_dataset(const fs::path& dir, int n) {
  fs::create_directories(dir / "rgb");
  fs::create_directories(dir / "depth");
  std::ofstream(dir / "intrinsics.yaml")
      << "width: 64\nheight: 48\ndepth_scale: 1000\nfx: 50\nfy: 50\ncx: 32\ncy: 24\n";
  std::ofstream rgb(dir / "rgb.txt"), depth(dir / "depth.txt"), poses(dir / "poses.txt"),
      dets(dir / "detections.jsonl"), narr(dir / "narrations.jsonl");
  for (int i = 0; i < n; ++i) {
    const std::string stamp = std::to_string(100 + i) + ".000000";
    cv::Mat c(48, 64, CV_8UC3, cv::Scalar(10 * i, 100, 200));
    cv::Mat z(48, 64, CV_16UC1, cv::Scalar(1500 + 10 * i));
    cv::imwrite((dir / "rgb" / (std::to_string(i) + ".png")).string(), c);
    cv::imwrite((dir / "depth" / (std::to_string(i) + ".png")).string(), z);
    rgb << stamp << " rgb/" << i << ".png\n";
    depth << stamp << " depth/" << i << ".png\n";
    poses << stamp << " 0 0 " << 0.01 * i << " 0 0 0 1\n";
    dets << "{\"frame\": " << i
         << ", \"detections\": [{\"category\": \"box\", \"box\": [20, 14, 16, 12]}]}\n";
  }
  narr << "{\"frame\": 1, \"text\": \"#C C opens the box\", \"verb\": \"open\", \"objects\": "
          "[\"box\"]}\n"
       << "{\"frame\": 2, \"stamp_ns\": 102500000000, \"text\": \"#C C closes the box\", \"verb\": "
          "\"close\"}\n";
}

std::string bytes_of(const std::string& path) { return read_text(path); }

void write_bytes(const std::string& path, const std::string& b) {
  std::ofstream(path, std::ios::binary) << b;
}

struct Outcome {
  int code;
  std::string log;
};

Outcome replay(const TempDir& d, const std::string& file, const std::vector<std::string>& extra) {
  static int n = 0;
  const std::string log = d / ("replay" + std::to_string(n++) + ".log");
  std::vector<std::string> args = {
      file, "--domain", std::to_string(kDomain), "--readers", "0", "--timeout", "5"};
  args.insert(args.end(), extra.begin(), extra.end());
  const int code = run(bin("pom_replay"), args, log, 60s);
  return {code, read_text(log)};
}

TEST(CorruptRecording, IsRefusedWithAClearErrorAndNeverCrashes) {
  TempDir d("rec_corrupt");
  write_tiny_dataset(d.path / "tiny", 3);
  ASSERT_EQ(
      run(bin("pom_record"), {"--import", d / "tiny", "--out", d / "good.lcm"}, d / "import.log"),
      0)
      << read_text(d / "import.log");

  // The import: 3 frames and 2 narrations, in frame order.
  const auto events = read_lcm(d / "good.lcm");
  std::vector<std::string> channels;
  for (const LcmEvent& e : events) channels.push_back(e.channel);
  EXPECT_EQ(channels, (std::vector<std::string>{
                          "pom/recording", "pom/frame|pom_msgs::Frame", "pom/frame|pom_msgs::Frame",
                          "pom/narration|pom_msgs::Narration", "pom/frame|pom_msgs::Frame",
                          "pom/narration|pom_msgs::Narration", "pom/recording/end"}));
  EXPECT_EQ(events[1].stamp_us, 100'000'000);  // the frame stamp, in µs
  EXPECT_EQ(events[5].stamp_us, 102'500'000);  // the narration's own stamp_ns
  EXPECT_NE(events[3].data.find("#C C opens the box"), std::string::npos);
  EXPECT_NE(events[0].data.find("\"source\":\"import\""), std::string::npos);

  Outcome ok = replay(d, d / "good.lcm", {"--check"});
  EXPECT_EQ(ok.code, 0) << ok.log;
  ok = replay(d, d / "good.lcm", {"--rate", "50"});
  EXPECT_EQ(ok.code, 0) << ok.log;
  EXPECT_NE(ok.log.find("5 samples published (3 frames"), std::string::npos) << ok.log;

  const std::string good = bytes_of(d / "good.lcm");
  const std::size_t end_event =
      good.size() - (28 + events.back().channel.size() + events.back().data.size());
  const std::size_t frame2_at = 28 + events[0].channel.size() + events[0].data.size() + 28 +
                                events[1].channel.size() + events[1].data.size();

  struct Case {
    std::string name, bytes;
    std::vector<std::string> expect;  //!< substrings of the message
  };
  std::string bad_cdr = good;
  // In the first frame's CDR, the rgb image's encoding string "bgr8" (length 5 with its NUL,
  // little endian, just before it) now claims 2 GB.
  const std::size_t cdr =
      28 + events[0].channel.size() + events[0].data.size() + 28 + events[1].channel.size();
  const std::size_t enc = events[1].data.find(std::string("\x05\0\0\0bgr8", 8));
  ASSERT_NE(enc, std::string::npos);
  for (int i = 0; i < 4; ++i) bad_cdr[cdr + enc + std::size_t(i)] = char(i == 3 ? 0x7f : 0xff);
  // The sample's CRC-32 (its last 4 bytes, big-endian) catches that first; with a CRC made
  // for the damaged bytes, the CDR check must catch it.
  std::string bad_cdr_resummed = bad_cdr;
  const std::size_t sample = events[1].data.size() - 4;
  const std::uint32_t crc =
      node::sample_checksum(reinterpret_cast<const std::uint8_t*>(bad_cdr.data() + cdr), sample);
  for (int i = 0; i < 4; ++i)
    bad_cdr_resummed[cdr + sample + std::size_t(i)] = char(crc >> (24 - 8 * i));
  std::string garbage = good;
  for (std::size_t i = frame2_at; i < frame2_at + 12; ++i) garbage[i] = 'x';
  std::string renamed = good;
  renamed.replace(28, 13, "lcm/somethin_");  // the header channel of another program's log
  std::string other_type = good;             // the header says pom/frame had another definition
  const std::size_t hash_at = other_type.find("\"type_hash\":\"");
  ASSERT_NE(hash_at, std::string::npos);
  other_type[hash_at + 13] = other_type[hash_at + 13] == '0' ? '1' : '0';
  const std::vector<Case> cases = {
      {"another IDL", other_type, {"another definition of pom_msgs::Frame", "the IDL changed"}},
      {"truncated mid-event", good.substr(0, good.size() / 2), {"truncated", "bad.lcm", "event 2"}},
      {"truncated in a header", good.substr(0, frame2_at + 10), {"truncated", "event 2"}},
      {"garbage over an event header", garbage, {"corrupt", "event 2"}},
      {"invalid CDR", bad_cdr, {"checksum", "event 1 at byte", "(pom/frame)"}},
      {"invalid CDR with a matching checksum",
       bad_cdr_resummed,
       {"not a valid", "pom_msgs::Frame", "event 1"}},
      {"not a POM recording", renamed, {"not a POM recording"}},
      {"not an LCM log", "hello, this is not a recording\n", {"not an LCM event log"}},
      {"empty file", "", {"not an LCM event log"}},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    write_bytes(d / "bad.lcm", c.bytes);
    for (const auto& mode : std::vector<std::vector<std::string>>{{"--check"}, {"--rate", "50"}}) {
      const Outcome o = replay(d, d / "bad.lcm", mode);
      EXPECT_EQ(o.code, 4) << mode[0] << ":\n" << o.log;  // not 128 + a signal: no crash
      for (const std::string& s : c.expect)
        EXPECT_NE(o.log.find(s), std::string::npos) << s << " in:\n" << o.log;
    }
  }

  // Without its end event (a killed recorder): the complete events replay, with a warning;
  // --check says the file was not closed.
  write_bytes(d / "unclosed.lcm", good.substr(0, end_event));
  Outcome o = replay(d, d / "unclosed.lcm", {"--rate", "50"});
  EXPECT_EQ(o.code, 0) << o.log;
  EXPECT_NE(o.log.find("no end event"), std::string::npos) << o.log;
  EXPECT_NE(o.log.find("5 samples published"), std::string::npos) << o.log;
  o = replay(d, d / "unclosed.lcm", {"--check"});
  EXPECT_EQ(o.code, 4) << o.log;
  EXPECT_NE(o.log.find("not closed"), std::string::npos) << o.log;

  // A missing file, a bad option, an unknown topic.
  o = replay(d, d / "missing.lcm", {});
  EXPECT_EQ(o.code, 4) << o.log;
  EXPECT_NE(o.log.find("missing.lcm: cannot open"), std::string::npos) << o.log;
  EXPECT_EQ(run(bin("pom_record"), {"--topics", "pom/nope", "--out", d / "x.lcm"}, d / "r.log"), 2);
  EXPECT_NE(read_text(d / "r.log").find("unknown topic 'pom/nope'"), std::string::npos)
      << read_text(d / "r.log");
  EXPECT_EQ(replay(d, d / "good.lcm", {"--rate", "-1"}).code, 2);
}

}  // namespace
}  // namespace pom::rectest
