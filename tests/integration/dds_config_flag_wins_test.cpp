// Which Cyclone configuration a node runs with (config/README.md): started with --dds-config
// while CYCLONEDDS_URI points at another file, it uses the --dds-config one and warns naming
// both; without --dds-config it uses CYCLONEDDS_URI and says so. Each configuration writes a
// Cyclone trace to its own file, so the file that appears tells which one the node read.
#include <regex>

#include "graph_fixture.hpp"

namespace pom::test {
namespace {

constexpr int kDomain = 87;

//! config/dds.xml with a Cyclone trace to `trace`.
std::string traced_config(const TempDir& d, const std::string& name, const std::string& trace) {
  std::string xml = read_file(POM_SOURCE_DIR "/config/dds.xml");
  const std::string tracing = "<Tracing><Verbosity>config</Verbosity><OutputFile>" + trace +
                              "</OutputFile></Tracing>\n  </Domain>";
  xml = std::regex_replace(xml, std::regex("</Domain>"), tracing);
  const std::string path = d / name;
  std::ofstream(path) << xml;
  return path;
}

struct Started {
  int code;
  std::string log;
};

Started monitor(const TempDir& d, const std::string& tag, std::vector<std::string> extra,
                const Process::Env& env) {
  std::vector<std::string> args = {"--domain", std::to_string(kDomain), "--duration", "1"};
  args.insert(args.end(), extra.begin(), extra.end());
  Process p(bin("pom_monitor"), args, d / (tag + ".log"), env);
  const auto code = p.wait(std::chrono::seconds(30));
  return {code ? *code : p.stop(SIGKILL), read_file(d / (tag + ".log"))};
}

TEST(DdsConfig, TheFlagWinsOverCycloneddsUriAndTheEnvironmentIsUsedWithoutIt) {
  TempDir d("dds_config");
  const std::string flag_trace = d / "flag.trace", env_trace = d / "env.trace";
  const std::string flag_xml = traced_config(d, "flag.xml", flag_trace);
  const std::string env_xml = traced_config(d, "env.xml", env_trace);
  const Process::Env env = {{"CYCLONEDDS_URI", "file://" + env_xml}};

  const Started with_flag = monitor(d, "with_flag", {"--dds-config", flag_xml}, env);
  EXPECT_EQ(with_flag.code, 0) << with_flag.log;
  EXPECT_TRUE(fs::exists(flag_trace)) << with_flag.log;
  EXPECT_FALSE(fs::exists(env_trace)) << "the node read CYCLONEDDS_URI's file";
  EXPECT_NE(with_flag.log.find("--dds-config " + flag_xml + " overrides CYCLONEDDS_URI=file://" +
                               env_xml),
            std::string::npos)
      << with_flag.log;
  // The configuration it read: loopback, no multicast (Cyclone's trace of its settings).
  const std::string trace = read_file(flag_trace);
  EXPECT_NE(trace.find("127.0.0.1"), std::string::npos) << trace.substr(0, 2000);

  const Started without = monitor(d, "without_flag", {}, env);
  EXPECT_EQ(without.code, 0) << without.log;
  EXPECT_TRUE(fs::exists(env_trace)) << without.log;
  EXPECT_NE(without.log.find("CYCLONEDDS_URI=file://" + env_xml + " (no --dds-config given)"),
            std::string::npos)
      << without.log;
}

}  // namespace
}  // namespace pom::test
