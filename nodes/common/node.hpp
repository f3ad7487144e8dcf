#pragma once
// What every POM node shares: command line (--config, --domain, --dds-config), its YAML config,
// SIGINT/SIGTERM stop, logging, and the Health heartbeat with latency percentiles.

#include <yaml-cpp/yaml.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <string>
#include <vector>

#include "dds.hpp"
#include "pom.h"

namespace pom::node {

struct NodeArgs {
  std::string name;         //!< e.g. "reid"
  std::string config_path;  //!< YAML of this node ("" = defaults)
  YAML::Node config;        //!< its content (a map, maybe empty)
  int domain = 0;
  std::string mode = "lossless";  //!< lossless | realtime
  std::vector<std::string> rest;  //!< arguments the node parses itself
};

//! Parses the common options; points CYCLONEDDS_URI at --dds-config (default: the repository's
//! config/dds.xml) unless the environment already sets it. Exits 2 with a message on a bad
//! option. `usage` is printed for --help.
NodeArgs parse_args(int argc, char** argv, const std::string& name, const std::string& usage);

//! SIGINT / SIGTERM set the stop flag (and wake `ws` when given).
void install_stop_handlers();
bool stop_requested();

void log(const std::string& node, const std::string& message);

//! Topic names of the graph (README, "Topics").
namespace topics {
constexpr const char* kFrame = "pom/frame";
constexpr const char* kDetections = "pom/detections";
constexpr const char* kObservations = "pom/observations";
constexpr const char* kNarration = "pom/narration";
constexpr const char* kMemoryUpdate = "pom/memory_update";
constexpr const char* kUpdateAck = "pom/update_ack";
constexpr const char* kObject = "pom/object";
constexpr const char* kFrameRecord = "pom/frame_record";
constexpr const char* kHealth = "pom/health";
}  // namespace topics

//! Counts and latencies of a node, published once a second on pom/health.
class Health {
 public:
  Health(const Participant& p, std::string node);
  void processed(double latency_ms);
  void dropped(std::uint64_t n = 1) { dropped_ += n; }
  void rejected(const std::string& why);
  void set_memory_version(std::uint64_t v) { version_ = v; }
  //! Publishes when a second has passed since the last heartbeat (call from the main loop).
  void tick();
  std::uint64_t processed_count() const { return processed_; }
  std::uint64_t rejected_count() const { return rejected_; }
  std::uint64_t dropped_count() const { return dropped_; }

 private:
  std::string node_;
  Topic topic_;
  Writer<pom_msgs_Health> writer_;
  std::uint64_t processed_ = 0, dropped_ = 0, rejected_ = 0, version_ = 0;
  std::string last_error_;
  std::deque<double> latencies_;  //!< the last 1000
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
};

std::int64_t now_ns();  //!< CLOCK_REALTIME in ns (frame stamps are wall-clock in realtime mode)

}  // namespace pom::node
