// The launcher (pom_launch with config/graph.yaml, what launch_scripts/launch.sh runs) restarts
// pom_reid within a second or two after a kill -9 in the middle of a lossless replay, and the
// final memory equals the one of an uninterrupted run: the restarted reid rebuilds its view from
// the transient-local pom/object topic, the replay publishes the frame that was never acked
// again, and the owner applies a resent update once. stop.sh-style SIGTERM stops everything.
// It runs the graph as config/graph.yaml has it, with DDS Security on.
#include <csignal>
#include <nlohmann/json.hpp>
#include <sstream>

#include "recording_test_util.hpp"
// After Eigen (recording_test_util.hpp): <resolv.h>, which httplib includes, defines _res.
#include <httplib.h>

namespace pom::rectest {
namespace {

constexpr int kDomainUninterrupted = 44;
constexpr int kDomainKilled = 45;

//! config/dds.xml with a 1 s participant lease: a killed node's readers are dropped by the
//! others after 1 s instead of Cyclone's default 10 s (until then a keep-all writer to them,
//! the replay's frames, blocks once its unacknowledged data is full).
std::string fast_lease_config(const TempDir& d) {
  std::string xml = read_text(std::string(POM_SOURCE_DIR) + "/config/dds.xml");
  if (xml.find("<LeaseDuration>") != std::string::npos) {  // the shipped config sets it already
    return "file://" + std::string(POM_SOURCE_DIR) + "/config/dds.xml";
  }
  const std::string tag = "<Discovery>";
  const auto at = xml.find(tag);
  if (at == std::string::npos) throw std::runtime_error("config/dds.xml has no <Discovery>");
  xml.insert(at + tag.size(), "<LeaseDuration>1 s</LeaseDuration>");
  std::ofstream(d / "dds.xml") << xml;
  return "file://" + (d / "dds.xml");
}

struct Status {
  std::map<std::string, std::pair<std::string, int>> nodes;  //!< name -> (state, restarts)
};

Status read_status(const std::string& run_dir) {
  Status s;
  std::istringstream in(read_text(run_dir + "/status"));
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    std::istringstream l(line);
    std::string name, pid, state;
    int restarts = 0;
    if (l >> name >> pid >> state >> restarts) s.nodes[name] = {state, restarts};
  }
  return s;
}

bool wait_all_running(const std::string& run_dir, std::chrono::seconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    const Status s = read_status(run_dir);
    // config/graph.yaml: owner, detector, lifting, reid, relations, vlm_state, tool_server
    bool ok = s.nodes.size() == 7;
    for (const auto& [n, st] : s.nodes) ok = ok && st.first == "running";
    if (ok) return true;
    std::this_thread::sleep_for(20ms);
  }
  return false;
}

pid_t read_pid(const std::string& path) {
  std::ifstream in(path);
  pid_t p = 0;
  in >> p;
  return p;
}

std::uint64_t db_version(const std::string& db) {
  try {
    return StoreReader(db).load().version;
  } catch (const std::exception&) {
    return 0;  // being created
  }
}

// The tool server's answer to one retrieval (its port from the launcher's run dir); "" while it
// is not up.
std::string ask_tool_server(const std::string& run_dir) {
  std::ifstream in(run_dir + "/tool_server.port");
  int port = 0;
  if (!(in >> port) || port <= 0) return "";
  httplib::Client c("127.0.0.1", port);
  c.set_connection_timeout(1, 0);
  auto r =
      c.Post("/v1/tools/retrieve_objects_by_appearance", R"({"text": "mug"})", "application/json");
  if (!r || r->status != 200) return "";
  return nlohmann::json::parse(r->body)["text"].get<std::string>();
}

//! The tail of every node's log in the launcher's run dir, for a failure message.
std::string node_logs(const std::string& run_dir) {
  std::string out;
  std::error_code ec;
  for (const auto& f : fs::directory_iterator(run_dir + "/logs", ec)) {
    const std::string text = read_text(f.path().string());
    out += "\n--- " + f.path().filename().string() + " (last 3000 bytes)\n" +
           text.substr(text.size() > 3000 ? text.size() - 3000 : 0);
  }
  return out;
}

struct GraphRun {
  MemorySnapshot memory;
  std::string replay_log, launch_log;
};

GraphRun run_graph(const TempDir& d, const std::string& tag, int domain,
                   const std::string& recording, const std::string& dds_uri, bool kill_reid) {
  const std::string run_dir = d / ("run_" + tag);
  // config/graph.yaml's default: DDS Security, each node with its own identity (and the replay
  // too) from the certificates the test made.
  const std::map<std::string, std::string> env = {
      {"CYCLONEDDS_URI", dds_uri}, {"POM_SECURITY", "on"}, {"POM_SECURITY_DIR", d / "certs"}};
  GraphRun r;
  {
    Process launcher(
        bin("pom_launch"),
        {std::string(POM_SOURCE_DIR) + "/config/graph.yaml", "--run-dir", run_dir, "--domain",
         std::to_string(domain), "--bin-dir", std::string(POM_BIN_DIR), "--set", "tool_port=0"},
        d / ("launch_" + tag + ".log"), env);
    EXPECT_TRUE(wait_all_running(run_dir, 20s)) << read_text(d / ("launch_" + tag + ".log"));
    Process replay(bin("pom_replay"),
                   {recording, "--lossless", "--domain", std::to_string(domain), "--timeout", "30"},
                   d / ("replay_" + tag + ".log"), env);
    if (kill_reid) {
      // Mid-replay: once the owner's memory reached version 25 (of 81).
      const std::string db = run_dir + "/memory.db";
      const auto end = std::chrono::steady_clock::now() + 60s;
      while (db_version(db) < 25 && replay.running() && std::chrono::steady_clock::now() < end) {
        std::this_thread::sleep_for(5ms);
      }
      EXPECT_TRUE(replay.running()) << "the replay ended before the kill";
      const pid_t reid = read_pid(run_dir + "/pids/reid.pid");
      EXPECT_GT(reid, 0);
      if (reid > 0) ::kill(reid, SIGKILL);  // (never kill(0): that is our own process group)
      const auto killed = std::chrono::steady_clock::now();
      pid_t again = 0;
      while (std::chrono::steady_clock::now() - killed < 3s) {
        again = read_pid(run_dir + "/pids/reid.pid");
        if (again > 0 && again != reid) break;
        std::this_thread::sleep_for(10ms);
      }
      const double restart_s =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - killed).count();
      std::cout << "reid " << reid << " killed at memory version " << db_version(db) << ", pid "
                << again << " running after " << restart_s << " s\n";
      EXPECT_NE(again, reid);
      EXPECT_LT(restart_s, 2.0) << "the launcher took too long to restart reid";
    }
    const auto code = replay.wait(120s);
    r.replay_log = read_text(d / ("replay_" + tag + ".log"));
    EXPECT_EQ(code.value_or(-1), 0) << r.replay_log << node_logs(run_dir);
    if (kill_reid) {
      // The tool server, killed too, comes back and answers the same.
      const std::string before = ask_tool_server(run_dir);
      EXPECT_NE(before.find("The objects that satisfy 'mug' are "), std::string::npos) << before;
      const pid_t ts = read_pid(run_dir + "/pids/tool_server.pid");
      EXPECT_GT(ts, 0);
      fs::remove(run_dir + "/tool_server.port");
      if (ts > 0) ::kill(ts, SIGKILL);
      std::string after;
      const auto end = std::chrono::steady_clock::now() + 20s;
      while (after != before && std::chrono::steady_clock::now() < end) {
        std::this_thread::sleep_for(100ms);
        after = ask_tool_server(run_dir);
      }
      EXPECT_EQ(after, before);
      EXPECT_NE(read_pid(run_dir + "/pids/tool_server.pid"), ts);
    }
    const Status s = read_status(run_dir);
    EXPECT_EQ(s.nodes.at("reid").second, kill_reid ? 1 : 0);
    EXPECT_EQ(s.nodes.at("tool_server").second, kill_reid ? 1 : 0);
    for (const auto& [n, st] : s.nodes) EXPECT_EQ(st.first, "running") << n;
    EXPECT_EQ(launcher.stop(SIGTERM, 20s), 0);  // what stop.sh sends
    r.launch_log = read_text(d / ("launch_" + tag + ".log"));
  }
  // Everything it started is gone, and so are the pid files.
  EXPECT_FALSE(fs::exists(run_dir + "/launch.pid"));
  EXPECT_TRUE(fs::is_empty(run_dir + "/pids")) << r.launch_log;
  r.memory = StoreReader(run_dir + "/memory.db").load();
  return r;
}

TEST(Launcher, RestartsAKilledReidAndTheMemoryEqualsAnUninterruptedRun) {
  TempDir d("rec_launch");
  const std::string data = d / "dataset";
  ASSERT_EQ(run(bin("pom_demo_scene"), {"--out", data, "--width", "320", "--height", "240"},
                d / "scene.log"),
            0);
  ASSERT_EQ(run(bin("pom_record"), {"--import", data, "--out", d / "scene.lcm"}, d / "import.log"),
            0)
      << read_text(d / "import.log");
  const std::string dds = fast_lease_config(d);
  ASSERT_EQ(run(POM_SOURCE_DIR "/launch_scripts/make_certs.sh", {d / "certs"}, d / "certs.log"), 0)
      << read_text(d / "certs.log");

  const auto t0 = std::chrono::steady_clock::now();
  const GraphRun plain = run_graph(d, "plain", kDomainUninterrupted, d / "scene.lcm", dds, false);
  const auto t1 = std::chrono::steady_clock::now();
  const GraphRun killed = run_graph(d, "killed", kDomainKilled, d / "scene.lcm", dds, true);
  std::cout << "uninterrupted run " << std::chrono::duration<double>(t1 - t0).count()
            << " s, with the kill "
            << std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count()
            << " s\n";

  EXPECT_NE(killed.launch_log.find("reid: pid"), std::string::npos) << killed.launch_log;
  EXPECT_NE(killed.launch_log.find("signal 9"), std::string::npos) << killed.launch_log;
  EXPECT_NE(killed.replay_log.find("74 frames acked (0 rejected)"), std::string::npos)
      << killed.replay_log;
  EXPECT_EQ(plain.memory.entries.size(), 7u);
  expect_same_memory(killed.memory, plain.memory);
  EXPECT_EQ(killed.memory.applied_update_ids, plain.memory.applied_update_ids);
}

}  // namespace
}  // namespace pom::rectest
