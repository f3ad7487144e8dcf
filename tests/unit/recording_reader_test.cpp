// What the recording fuzzer found, kept as tests: a header of the wrong JSON shape is a
// RecordingError (it escaped as a JSON type error and ended the process), and a refused
// recording does not leave its file open.
#include <gtest/gtest.h>
#include <lcm/eventlog.h>

#include <filesystem>
#include <string>

#include "recording.hpp"
#include "temp_dir.hpp"

namespace pom::node {
namespace {

namespace fs = std::filesystem;

// An LCM log whose event 0 is a recording header with `json` as its data.
void write_header_only(const fs::path& path, const std::string& json) {
  lcm_eventlog_t* log = lcm_eventlog_create(path.c_str(), "w");
  ASSERT_NE(log, nullptr);
  std::string channel = kRecordingHeaderChannel;
  lcm_eventlog_event_t e{};
  e.eventnum = 0;
  e.timestamp = 1;
  e.channellen = std::int32_t(channel.size());
  e.channel = channel.data();
  e.datalen = std::int32_t(json.size());
  e.data = const_cast<char*>(json.data());
  ASSERT_EQ(lcm_eventlog_write_event(log, &e), 0);
  lcm_eventlog_destroy(log);
}

std::size_t open_files() {
  return std::size_t(std::distance(fs::directory_iterator("/proc/self/fd"), {}));
}

TEST(RecordingReader, AHeaderOfTheWrongShapeIsARecordingError) {
  const test::TempDir dir("recording_reader");
  for (const std::string json :
       {R"({"format": [], "version": 1})", R"({"format": "pom.recording", "version": 1,
          "topics": [[1, 2]]})",
        R"({"format": "pom.recording", "version": 1, "topics": [{"topic": 5}]})", R"([1, 2, 3])"}) {
    const fs::path p = dir.path / "bad.lcm";
    write_header_only(p, json);
    try {
      RecordingReader r(p.string());
      ADD_FAILURE() << "accepted " << json;
    } catch (const RecordingError& e) {
      EXPECT_NE(std::string(e.what()).find(p.string()), std::string::npos) << e.what();
    }
  }
}

TEST(RecordingReader, ARefusedRecordingLeavesNoFileOpen) {
  const test::TempDir dir("recording_reader");
  const fs::path p = dir.path / "bad.lcm";
  write_header_only(p, R"({"format": "something else"})");
  const std::size_t before = open_files();
  for (int i = 0; i < 200; ++i) {
    EXPECT_THROW(RecordingReader r(p.string()), RecordingError);
  }
  EXPECT_EQ(open_files(), before);
}

}  // namespace
}  // namespace pom::node
