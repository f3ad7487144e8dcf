#include "node.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <mutex>
#include <sstream>

#include "pom/options/install_paths.hpp"
#include "security.hpp"

namespace pom::node {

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

void Health::processing_frame(std::int64_t id) {
  if (last_frame_ >= 0 && id > last_frame_ + 1) dropped_ += std::uint64_t(id - last_frame_ - 1);
  last_frame_ = id;
}

double process_cpu_seconds() {
  std::ifstream in("/proc/self/stat");
  std::string stat((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // Fields 14 and 15 (utime, stime) in clock ticks; the command name (field 2) may hold spaces,
  // so count from the closing parenthesis.
  const std::size_t close = stat.rfind(')');
  if (close == std::string::npos) return 0;
  std::istringstream fields(stat.substr(close + 2));
  std::string skip;
  for (int i = 3; i < 14; ++i) fields >> skip;
  unsigned long long utime = 0, stime = 0;
  fields >> utime >> stime;
  return double(utime + stime) / double(sysconf(_SC_CLK_TCK));
}

double since_ms(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

std::string NodeOptions::resolve(const std::string& path) const {
  std::filesystem::path p = path;
  if (p.is_relative() && !config_path.empty()) {
    p = std::filesystem::path(config_path).parent_path() / p;
  }
  return p.string();
}

void declare_common(options::OptionSet& set, NodeOptions& o) {
  set.config_file(o.config_path);
  set.add_cli_only("domain", o.domain, "DDS domain id")->check(CLI::Range(0, 232));
  set.add_cli_only("dds_config", o.dds_config,
                   "Cyclone DDS XML; wins over CYCLONEDDS_URI (default: CYCLONEDDS_URI if set, "
                   "else config/dds.xml)");
  const char* env = std::getenv("POM_SECURITY");
  o.security = env && *env ? env : "on";
  o.security_dir = default_security_dir();
  o.identity = o.name;
  set.add_cli_only("security", o.security,
                   "DDS Security: on (authenticated, authorised writers; docs/security.md) or off "
                   "(plain DDS); default $POM_SECURITY, else on");
  set.add_cli_only("security_dir", o.security_dir,
                   "folder of the graph's certificates (pom_make_certs); default "
                   "$POM_SECURITY_DIR, else ~/.config/pom/security");
  set.add_cli_only("identity", o.identity,
                   "the certificate this process authenticates with (a subfolder of "
                   "--security-dir); default the node's name");
  set.add_enum("mode", o.mode, {{"lossless", Mode::kLossless}, {"realtime", Mode::kRealtime}},
               "lossless: every frame in order; realtime: the newest frame, drops counted");
}

DdsConfigChoice choose_dds_config(const std::string& flag, const char* env,
                                  const std::string& installed) {
  const auto file_uri = [](const std::string& path) {
    return "file://" + std::filesystem::absolute(path).string();
  };
  const bool has_env = env != nullptr && *env != '\0';
  if (!flag.empty()) {
    DdsConfigChoice c{file_uri(flag), ""};
    if (has_env && c.uri != env) {
      c.message = "warning: --dds-config " + flag + " overrides CYCLONEDDS_URI=" + env;
    }
    return c;
  }
  if (has_env) {
    return {env, std::string("DDS config from the environment: CYCLONEDDS_URI=") + env +
                     " (no --dds-config given)"};
  }
  return {file_uri(installed), ""};
}

void use_dds_config(const NodeOptions& o) {
  const char* env = std::getenv("CYCLONEDDS_URI");
  const std::string installed =
      o.dds_config.empty() && !(env && *env) ? options::config_path("dds.xml") : std::string();
  const DdsConfigChoice c = choose_dds_config(o.dds_config, env, installed);
  if (!c.message.empty()) log(o.name, c.message);
  setenv("CYCLONEDDS_URI", c.uri.c_str(), 1);
}

void use_security(const NodeOptions& o) {
  if (o.security == "off") {
    set_process_security(std::nullopt);
    log(o.name, "DDS Security is off: any process on domain " + std::to_string(o.domain) +
                    " can read and write every topic");
    return;
  }
  if (o.security != "on") {
    throw InputError("--security (or $POM_SECURITY) is '" + o.security + "': on or off");
  }
  set_process_security(security_files(o.security_dir, o.identity));
}

Health::Health(const Participant& p, const Topic& topic, std::string node)
    : node_(std::move(node)), writer_(p, topic) {}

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
  auto pct = [&](double p) {
    return l.empty() ? 0.0 : l[std::min(l.size() - 1, std::size_t(p * l.size()))];
  };
  pom_msgs_Health h{};
  h.node = const_cast<char*>(node_.c_str());
  h.pid = int(getpid());
  h.stamp_ns = now_ns();
  h.processed = processed_;
  h.dropped = dropped_;
  h.rejected = rejected_;
  h.skipped = skipped_;
  h.last_error = const_cast<char*>(last_error_.c_str());
  h.latency = {pct(0.5), pct(0.9), pct(0.99), l.empty() ? 0.0 : l.back(), std::uint32_t(l.size())};
  h.memory_version = version_;
  h.queued = std::uint32_t(std::min<std::size_t>(queued_, UINT32_MAX));
  writer_.write(h);
}

}  // namespace pom::node
