// pom_offline over a dataset folder with hostile frames, as a user would meet them: a pose with
// a non-unit quaternion, a translation of 1e300 m, 5,000 detections in one frame, a mask path
// "../../etc/passwd", a 10 MB category name and an image whose header claims 16000x16000
// pixels. Each such frame is refused with its reason on stderr and counted; the other frames
// make the memory. An out-of-range config value stops the run at start, naming the key.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <vector>

#include "process.hpp"
#include "temp_dir.hpp"

namespace pom::test {
namespace {

namespace fs = std::filesystem;

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<std::string> lines_of(const std::string& path) {
  std::vector<std::string> out;
  std::ifstream in(path);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

void write_lines(const std::string& path, const std::vector<std::string>& lines) {
  std::ofstream out(path);
  for (const std::string& l : lines) out << l << "\n";
}

//! Line `frame` of poses.txt (after its comment) with column `col` (1 = tx, ..., 7 = qw) set.
void set_pose_value(const std::string& poses, std::size_t frame, int col, const std::string& v) {
  std::vector<std::string> lines = lines_of(poses);
  std::size_t seen = 0;
  for (std::string& l : lines) {
    if (l.empty() || l[0] == '#') continue;
    if (seen++ != frame) continue;
    std::istringstream ss(l);
    std::vector<std::string> cols;
    for (std::string c; ss >> c;) cols.push_back(c);
    cols.at(std::size_t(col)) = v;
    l.clear();
    for (const std::string& c : cols) l += (l.empty() ? "" : " ") + c;
  }
  write_lines(poses, lines);
}

//! A PNG signature and an IHDR chunk for w x h, and no pixel data.
void write_png_header(const std::string& path, std::uint32_t w, std::uint32_t h) {
  auto be32 = [](std::uint32_t v) {
    return std::string{char(v >> 24), char(v >> 16), char(v >> 8), char(v)};
  };
  std::ofstream(path, std::ios::binary)
      << std::string("\x89PNG\r\n\x1a\n", 8) << be32(13) << "IHDR" << be32(w) << be32(h)
      << std::string("\x08\x02\x00\x00\x00", 5) << be32(0);
}

//! The demo scene at 320x240 as a dataset folder d/data.
std::string demo_dataset(const TempDir& d) {
  const std::string data = d / "data";
  const int code = run(bin("pom_demo_scene"), {"--out", data, "--width", "320", "--height", "240"},
                       d / "scene.log");
  EXPECT_EQ(code, 0) << read_text(d / "scene.log");
  return data;
}

TEST(HostileDataset, EachBadFrameIsRefusedNamedAndCountedAndTheRestMakeTheMemory) {
  TempDir d("hostile_dataset");
  const std::string data = demo_dataset(d), out = d / "out";
  const std::size_t frames = lines_of(data + "/rgb.txt").size() - 1;  // one comment line
  ASSERT_GT(frames, 20u);

  for (int col : {4, 5, 6}) set_pose_value(data + "/poses.txt", 3, col, "0");
  set_pose_value(data + "/poses.txt", 3, 7, "1.1");    // |q| = 1.1
  set_pose_value(data + "/poses.txt", 5, 1, "1e300");  // tx
  // Frame 7's own detections (line 8 of detections.jsonl) and 5,000 more.
  const std::string frame7 = lines_of(data + "/detections.jsonl").at(7);
  std::size_t had = 0;
  for (auto at = frame7.find("\"category\""); at != std::string::npos;
       at = frame7.find("\"category\"", at + 1)) {
    ++had;
  }
  std::ofstream dets(data + "/detections.jsonl", std::ios::app);
  dets << "{\"frame\": 7, \"detections\": [";
  for (int k = 0; k < 5000; ++k)
    dets << (k ? ", " : "") << "{\"category\": \"mug\", \"box\": [1, 1, 5, 5]}";
  dets << "]}\n";
  dets << "{\"frame\": 9, \"detections\": [{\"category\": \"mug\", \"box\": [1, 1, 5, 5], "
          "\"mask\": \"../../etc/passwd\"}]}\n";
  dets << "{\"frame\": 11, \"detections\": [{\"category\": \"" << std::string(10 << 20, 'x')
       << "\", \"box\": [1, 1, 5, 5]}]}\n";
  dets.close();
  write_png_header(data + "/rgb/000013.png", 16000, 16000);

  const std::string log = d / "offline.log";
  EXPECT_EQ(run(bin("pom_offline"), {"--dataset", data, "--out", out}, log), 3);
  const std::string text = read_text(log);
  auto refused = [&](int frame, std::initializer_list<const char*> why) {
    const std::string head = "skipped frame " + std::to_string(frame) + ": ";
    const auto at = text.find(head);
    ASSERT_NE(at, std::string::npos) << head << "\n" << text.substr(0, 4000);
    const std::string line = text.substr(at, text.find('\n', at) - at);
    for (const char* w : why) EXPECT_NE(line.find(w), std::string::npos) << line;
    EXPECT_LT(line.size(), 600u) << "a refusal quotes its input by its start only";
  };
  refused(3, {"poses.txt:5", "quaternion", "norm 1.1", "must be 1 within 0.001"});
  refused(5, {"poses.txt:7", "translation (1e+300, ", "at most 10000 m"});
  const std::string too_many =
      std::to_string(5000 + had) + " detections in one frame (at most 4096)";
  refused(7, {"detections.jsonl:8: frame 7: ", too_many.c_str()});
  refused(9, {"'../../etc/passwd' resolves to", "/etc/passwd'", "outside the dataset folder"});
  refused(11, {"category 'xxxx", "has 10485760 bytes (at most 128)"});
  refused(13, {"000013.png", "16000x16000 (its header)", "320x240"});
  const std::string count =
      "pom_offline: " + std::to_string(frames - 6) + "/" + std::to_string(frames) + " frames";
  EXPECT_NE(text.find(count), std::string::npos) << count << "\n" << text.substr(0, 4000);
  // The other frames were processed: the demo scene's objects are in the memory.
  std::ifstream json(out + "/memory.json");
  ASSERT_TRUE(json.good());
  EXPECT_GE(nlohmann::json::parse(json).size(), 5u);
}

TEST(HostileDataset, AnOutOfRangeConfigValueStopsTheRunAtStartNamingTheKey) {
  TempDir d("hostile_config");
  const std::string data = demo_dataset(d);
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"static_reid: {iou_gate: -1}\n",
       "key 'static_reid.iou_gate' must be a number in [0, 1], got -1"},
      {"dynamic_reid: {volsim_gate: 100}\n",
       "key 'dynamic_reid.volsim_gate' must be a number in [0, 1], got 100"},
      {"visual: {clip_weight: .nan}\n",
       "key 'visual.clip_weight' must be a number in [0, 1], got .nan"},
      {"segmentation: {plane_max_iterations: -5}\n",
       "key 'segmentation.plane_max_iterations' must be an integer in [1, 100000], got -5"},
      {"lifting: {outlier_mean_k: 0}\n",
       "key 'lifting.outlier_mean_k' must be an integer in [1, 1000], got 0"},
  };
  for (const auto& [yaml, message] : bad) {
    const std::string config = d / "bad.yaml", out = d / "out", log = d / "offline.log";
    std::ofstream(config) << yaml;
    fs::remove(log);
    EXPECT_EQ(run(bin("pom_offline"), {"--dataset", data, "--config", config, "--out", out}, log),
              1)
        << yaml;
    const std::string text = read_text(log);
    EXPECT_NE(text.find(message), std::string::npos) << yaml << " -> " << text;
    EXPECT_EQ(text.find("frame 0"), std::string::npos) << "it ran: " << text;
    EXPECT_FALSE(fs::exists(out + "/memory.db")) << yaml;
  }
}

}  // namespace
}  // namespace pom::test
