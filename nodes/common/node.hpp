#pragma once
// What every POM node shares: the common options (--config, --domain, --dds-config, --mode),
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
#include "pom/options/option_set.hpp"
#include "pom/options/stop.hpp"
#include "topic_registry.hpp"

namespace pom::node {

enum class Mode { kLossless, kRealtime };

//! The options every node takes: --config FILE (its YAML), --domain N, --dds-config FILE,
//! --mode lossless|realtime (also the YAML key `mode`; the flag wins) and DDS Security's
//! --security on|off, --security-dir DIR and --identity NAME (security.hpp).
struct NodeOptions {
  std::string name;         //!< e.g. "reid"
  std::string config_path;  //!< YAML of this node ("" = defaults)
  int domain = 0;           //!< DDS domain id, 0..232
  std::string dds_config;   //!< Cyclone XML; "" = the installed config/dds.xml
  Mode mode = Mode::kLossless;
  std::string security;      //!< "on" | "off"; default $POM_SECURITY, else "on"
  std::string security_dir;  //!< default default_security_dir()
  std::string identity;      //!< default the node's name

  bool realtime() const { return mode == Mode::kRealtime; }
  //! A path named in the node's YAML: relative paths are taken from the YAML's folder.
  std::string resolve(const std::string& path) const;
};

//! Declares the common options on `set` (the node then adds its own).
void declare_common(options::OptionSet& set, NodeOptions& o);
//! Which Cyclone configuration a process uses, and what to say about it: an explicit
//! --dds-config wins over CYCLONEDDS_URI (with a warning naming both); without it the
//! environment's CYCLONEDDS_URI is used (as Cyclone does), said once in the log; with neither,
//! the installed config/dds.xml.
struct DdsConfigChoice {
  std::string uri;      //!< what CYCLONEDDS_URI is set to
  std::string message;  //!< a log line ("" when the installed default is used)
};
//! `flag`: --dds-config ("" = not given); `env`: CYCLONEDDS_URI (null = unset); `installed`:
//! the path of the installed config/dds.xml.
DdsConfigChoice choose_dds_config(const std::string& flag, const char* env,
                                  const std::string& installed);
//! Sets CYCLONEDDS_URI for this process as choose_dds_config decides and logs its message.
void use_dds_config(const NodeOptions& o);
//! Makes every participant of this process use `o`'s security identity (or plain DDS with
//! --security off, said in the log). Throws InputError naming a missing certificate file.
void use_security(const NodeOptions& o);

//! SIGINT / SIGTERM set the stop flag; request_stop() ends the loop as a signal would.
using options::install_stop_handlers;
using options::request_stop;
using options::stop_requested;

void log(const std::string& node, const std::string& message);

//! Counts and latencies of a node, published once a second on pom/health.
class Health {
 public:
  Health(const Participant& p, const Topic& topic, std::string node);
  void processed(double latency_ms);
  void dropped(std::uint64_t n = 1) { dropped_ += n; }
  //! Realtime mode: the node is about to process frame `id` and no frame in between the
  //! previous one it processed and this one: those are counted as dropped (stale), whether DDS
  //! replaced them in the reader's keep-last history or the node passed over them. A frame id
  //! lower than the previous one (a recording's next lap) starts the count again.
  void processing_frame(std::int64_t id);
  //! Inputs the node holds (published with the next heartbeat).
  void set_queued(std::size_t n) { queued_ = n; }
  void rejected(const std::string& why);
  //! A frame passed on without an update because an upstream stage refused it.
  void skipped(std::uint64_t n = 1) { skipped_ += n; }
  void set_memory_version(std::uint64_t v) { version_ = v; }
  //! Publishes when a second has passed since the last heartbeat (call from the main loop).
  void tick();
  std::uint64_t processed_count() const { return processed_; }
  std::uint64_t rejected_count() const { return rejected_; }
  std::uint64_t dropped_count() const { return dropped_; }
  std::uint64_t skipped_count() const { return skipped_; }

 private:
  std::string node_;
  Writer<pom_msgs_Health> writer_;
  std::uint64_t processed_ = 0, dropped_ = 0, rejected_ = 0, skipped_ = 0, version_ = 0;
  std::int64_t last_frame_ = -1;
  std::size_t queued_ = 0;
  std::string last_error_;
  std::deque<double> latencies_;  //!< the last 1000
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
};

std::int64_t now_ns();
//! CPU time (user + system, every thread) this process has used, in seconds, from
//! /proc/self/stat (what a benchmark reads of the other processes from /proc/PID/stat).
double process_cpu_seconds();
//! Milliseconds since `t0` (steady clock), for Health::processed.
double since_ms(std::chrono::steady_clock::time_point
                    t0);  //!< CLOCK_REALTIME in ns (frame stamps are wall-clock in realtime mode)

}  // namespace pom::node
