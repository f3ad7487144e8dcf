#include "node.hpp"

#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <mutex>

#include "pom/options/install_paths.hpp"

namespace pom::node {
namespace {

std::atomic<bool> g_stop{false};

void on_signal(int) { g_stop = true; }

}  // namespace

void install_stop_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

bool stop_requested() { return g_stop.load(); }

void log(const std::string& node, const std::string& message) {
  static std::mutex m;
  std::lock_guard<std::mutex> lock(m);
  std::cerr << "[" << node << "] " << message << std::endl;
}

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

NodeArgs parse_args(int argc, char** argv, const std::string& name, const std::string& usage) {
  NodeArgs a;
  a.name = name;
  std::string dds_config;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::cerr << "pom_" << name << ": " << k << " needs a value\n" << usage;
        std::exit(2);
      }
      return argv[++i];
    };
    if (k == "--config") {
      a.config_path = value();
    } else if (k == "--domain") {
      const std::string v = value();
      char* end = nullptr;
      const long d = std::strtol(v.c_str(), &end, 10);
      if (*end || d < 0 || d > 232) {
        std::cerr << "pom_" << name << ": --domain must be 0..232, got " << v << "\n";
        std::exit(2);
      }
      a.domain = int(d);
    } else if (k == "--dds-config") {
      dds_config = value();
    } else if (k == "--mode") {
      a.mode = value();
      if (a.mode != "lossless" && a.mode != "realtime") {
        std::cerr << "pom_" << name << ": --mode must be lossless or realtime\n";
        std::exit(2);
      }
    } else if (k == "--help" || k == "-h") {
      std::cout << usage;
      std::exit(0);
    } else {
      a.rest.push_back(k);
    }
  }
  if (!a.config_path.empty()) {
    try {
      a.config = YAML::LoadFile(a.config_path);
    } catch (const std::exception& e) {
      std::cerr << "pom_" << name << ": config " << a.config_path << ": " << e.what() << "\n";
      std::exit(2);
    }
    if (a.config["mode"]) a.mode = a.config["mode"].as<std::string>();
  }
  if (dds_config.empty()) dds_config = options::config_path("dds.xml");
  if (!std::getenv("CYCLONEDDS_URI")) {
    setenv("CYCLONEDDS_URI", ("file://" + std::filesystem::absolute(dds_config).string()).c_str(), 1);
  }
  return a;
}

Health::Health(const Participant& p, std::string node)
    : node_(std::move(node)),
      topic_(p, &pom_msgs_Health_desc, topics::kHealth, QosProfile::kHealth),
      writer_(p, topic_) {}

void Health::processed(double latency_ms) {
  ++processed_;
  latencies_.push_back(latency_ms);
  if (latencies_.size() > 1000) latencies_.pop_front();
}

void Health::rejected(const std::string& why) {
  ++rejected_;
  last_error_ = why;
}

void Health::tick() {
  const auto now = std::chrono::steady_clock::now();
  if (now - last_ < std::chrono::seconds(1)) return;
  last_ = now;
  std::vector<double> l(latencies_.begin(), latencies_.end());
  std::sort(l.begin(), l.end());
  auto pct = [&](double p) { return l.empty() ? 0.0 : l[std::min(l.size() - 1, std::size_t(p * l.size()))]; };
  pom_msgs_Health h{};
  h.node = const_cast<char*>(node_.c_str());
  h.pid = int(getpid());
  h.stamp_ns = now_ns();
  h.processed = processed_;
  h.dropped = dropped_;
  h.rejected = rejected_;
  h.last_error = const_cast<char*>(last_error_.c_str());
  h.latency = {pct(0.5), pct(0.9), pct(0.99), l.empty() ? 0.0 : l.back(), std::uint32_t(l.size())};
  h.memory_version = version_;
  writer_.write(h);
}

}  // namespace pom::node
