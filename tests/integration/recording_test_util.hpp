#pragma once
// What the recording, replay and launcher tests share besides the test support's TempDir and
// Process: an independent reader of LCM event logs (to check the files are plain LCM logs and
// to compare payloads byte for byte), and a field-by-field comparison of two memories.

#include <gtest/gtest.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "memory_compare.hpp"
#include "pom/memory/object_store.hpp"
#include "pom/memory/store_reader.hpp"
#include "process.hpp"
#include "temp_dir.hpp"

namespace pom::rectest {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

using pom::test::bin;
using pom::test::Process;
using pom::test::run;
using pom::test::TempDir;

inline std::string read_text(const std::string& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

// --------------------------------------------------------------------------------------------
//! One event of an LCM event log, read without liblcm (the format: big-endian sync word
//! 0xEDA1DA01, event number, timestamp in µs, channel length, data length, channel, data).
struct LcmEvent {
  std::int64_t number = 0, stamp_us = 0;
  std::string channel;
  std::string data;  //!< raw bytes
};

inline std::vector<LcmEvent> read_lcm(const std::string& path) {
  const std::string d = read_text(path);
  auto be = [&](std::size_t at, int n) {
    std::uint64_t v = 0;
    for (int i = 0; i < n; ++i) v = (v << 8) | std::uint8_t(d.at(at + std::size_t(i)));
    return v;
  };
  std::vector<LcmEvent> out;
  for (std::size_t p = 0; p < d.size();) {
    if (be(p, 4) != 0xEDA1DA01u)
      throw std::runtime_error(path + ": no sync word at " + std::to_string(p));
    LcmEvent e;
    e.number = std::int64_t(be(p + 4, 8));
    e.stamp_us = std::int64_t(be(p + 12, 8));
    const std::size_t cl = be(p + 20, 4), dl = be(p + 24, 4);
    e.channel = d.substr(p + 28, cl);
    e.data = d.substr(p + 28 + cl, dl);
    if (e.data.size() != dl)
      throw std::runtime_error(path + ": truncated event " + std::to_string(e.number));
    p += 28 + cl + dl;
    out.push_back(std::move(e));
  }
  return out;
}

//! The sample events of a recording by topic, in file order: channel "topic|type[|dispose]".
inline std::map<std::string, std::vector<LcmEvent>> samples_by_topic(
    const std::vector<LcmEvent>& events) {
  std::map<std::string, std::vector<LcmEvent>> out;
  for (const LcmEvent& e : events) {
    const auto bar = e.channel.find('|');
    if (bar != std::string::npos) out[e.channel.substr(0, bar)].push_back(e);
  }
  return out;
}

using pom::test::expect_same_memory;

}  // namespace pom::rectest
