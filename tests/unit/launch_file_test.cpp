// pom_launch's launch descriptions: a good file becomes the expected spec (variables
// substituted in order, --set overriding, common_args appended, executables resolved), and each
// kind of bad file is refused with a message that names the problem.
#include "launch_file.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "pom/options/yaml_section.hpp"
#include "temp_dir.hpp"

namespace pom::launch {
namespace {

namespace fs = std::filesystem;

class LaunchFile : public ::testing::Test {
 protected:
  void SetUp() override {
    fs::create_directories(dir_ / "bin");
    for (const char* exe : {"pom_a", "pom_b"}) {
      const fs::path p = dir_ / "bin" / exe;
      std::ofstream(p) << "#!/bin/sh\nexit 0\n";
      ::chmod(p.c_str(), 0755);
    }
    std::ofstream(dir_ / "bin" / "not_executable") << "data\n";
    overrides_.bin_dir = (dir_ / "bin").string();
  }

  std::string write(const std::string& text) {
    const fs::path p = dir_ / ("launch" + std::to_string(++files_) + ".yaml");
    std::ofstream(p) << text;
    return p.string();
  }

  LaunchSpec load(const std::string& text) { return load_launch_file(write(text), overrides_); }

  //! The message of the error loading `text` ("" when it loads).
  std::string error(const std::string& text) {
    try {
      load(text);
    } catch (const pom::options::OptionError& e) {
      return e.what();
    }
    return "";
  }

  pom::test::TempDir tmp_{"launch_file"};
  fs::path dir_ = tmp_.path;
  int files_ = 0;
  Overrides overrides_;
};

constexpr const char* kNode = "nodes:\n  - {name: a, executable: pom_a}\n";

TEST_F(LaunchFile, AGoodFileGivesTheSpec) {
  overrides_.vars["db"] = "/elsewhere/memory.db";
  const LaunchSpec s = load(
      "name: test_graph\n"
      "run_dir: " +
      (dir_ / "run").string() +
      "\n"
      "domain: 7\n"
      "vars:\n"
      "  db: ${run_dir}/memory.db\n"
      "  log: ${run_dir}/log-${domain}\n"
      "  copy: ${log}.txt\n"
      "common_args: [--domain, \"${domain}\"]\n"
      "restart_delay_s: 0.5\n"
      "max_restarts: 3\n"
      "restart_window_s: 10\n"
      "stop_timeout_s: 2\n"
      "nodes:\n"
      "  - name: owner\n"
      "    executable: pom_a\n"
      "    args: [--db, \"${db}\", --log, \"${copy}\"]\n"
      "    restart: always\n"
      "    start_delay_s: 0.25\n"
      "    env: {POM_X: \"${config_dir}/x\", POM_Y: plain}\n"
      "  - name: second_2\n"
      "    executable: bin/pom_b\n"
      "    restart: false\n"
      "  - name: third\n"
      "    executable: pom_b\n");
  EXPECT_EQ(s.run_dir, (dir_ / "run").string());
  EXPECT_EQ(s.domain, 7);
  EXPECT_DOUBLE_EQ(s.restart_delay_s, 0.5);
  EXPECT_EQ(s.max_restarts, 3);
  EXPECT_DOUBLE_EQ(s.restart_window_s, 10);
  EXPECT_DOUBLE_EQ(s.stop_timeout_s, 2);
  ASSERT_EQ(s.nodes.size(), 3u);
  const NodeSpec& owner = s.nodes[0];
  EXPECT_EQ(owner.name, "owner");
  EXPECT_EQ(owner.executable, (dir_ / "bin" / "pom_a").string());
  // --set db wins over the file's db; copy is built from log, itself from run_dir and domain;
  // common_args come last.
  const std::string log = (dir_ / "run").string() + "/log-7";
  EXPECT_EQ(owner.args, (std::vector<std::string>{"--db", "/elsewhere/memory.db", "--log",
                                                  log + ".txt", "--domain", "7"}));
  EXPECT_EQ(owner.restart, Restart::kAlways);
  EXPECT_DOUBLE_EQ(owner.start_delay_s, 0.25);
  EXPECT_EQ(owner.env.at("POM_X"), dir_.string() + "/x");
  EXPECT_EQ(owner.env.at("POM_Y"), "plain");
  // A path with '/' is relative to the description's folder.
  EXPECT_EQ(s.nodes[1].executable, fs::absolute(dir_ / "bin" / "pom_b").string());
  EXPECT_EQ(s.nodes[1].restart, Restart::kNever);
  EXPECT_EQ(s.nodes[1].args, (std::vector<std::string>{"--domain", "7"}));
  EXPECT_EQ(s.nodes[2].restart, Restart::kOnCrash);  // the default
  EXPECT_DOUBLE_EQ(s.nodes[2].start_delay_s, 0.0);
}

TEST_F(LaunchFile, DefaultsAndCommandLineOverrides) {
  LaunchSpec s = load(kNode);
  EXPECT_EQ(s.run_dir, "/tmp/pom-run");
  EXPECT_EQ(s.domain, 0);
  EXPECT_DOUBLE_EQ(s.restart_delay_s, 0.2);
  EXPECT_EQ(s.max_restarts, 5);
  EXPECT_DOUBLE_EQ(s.restart_window_s, 30);
  EXPECT_DOUBLE_EQ(s.stop_timeout_s, 5);
  ASSERT_EQ(s.nodes.size(), 1u);
  EXPECT_TRUE(s.nodes[0].args.empty());
  overrides_.run_dir = (dir_ / "other").string();
  overrides_.domain = 12;
  s = load(
      std::string("run_dir: /never\ndomain: 3\ncommon_args: [\"${run_dir}\", \"${domain}\"]\n") +
      kNode);
  EXPECT_EQ(s.run_dir, (dir_ / "other").string());
  EXPECT_EQ(s.domain, 12);
  EXPECT_EQ(s.nodes[0].args, (std::vector<std::string>{(dir_ / "other").string(), "12"}));
  overrides_.domain = 300;
  EXPECT_NE(error(kNode).find("--domain must be 0..232"), std::string::npos);
}

// Expects loading `text` to fail with a message containing each of `parts`.
#define EXPECT_REFUSED(text, ...)                                                          \
  do {                                                                                     \
    const std::string message = error(text);                                               \
    EXPECT_FALSE(message.empty()) << "accepted: " << (text);                               \
    for (const char* part : {__VA_ARGS__}) {                                               \
      EXPECT_NE(message.find(part), std::string::npos) << message << "\nwanted: " << part; \
    }                                                                                      \
  } while (0)

TEST_F(LaunchFile, BadFilesAreRefusedWithTheProblemNamed) {
  EXPECT_REFUSED("- a\n- b\n", "must be a map");
  EXPECT_REFUSED("nodes: [\n", "not valid YAML");
  EXPECT_REFUSED(std::string("colour: blue\n") + kNode, "'colour'", "not a known key");
  EXPECT_REFUSED("nodes:\n  - {name: a, executable: pom_a, argz: [x]}\n", "'nodes.a.argz'",
                 "not a known key");
  EXPECT_REFUSED("nodes:\n  - {executable: pom_a}\n", "'nodes[0].name'", "is required");
  EXPECT_REFUSED("nodes:\n  - {name: a}\n", "'nodes.a.executable'", "is required");
  EXPECT_REFUSED("nodes:\n  - {name: a, executable: pom_a}\n  - {name: a, executable: pom_b}\n",
                 "'nodes[1].name'", "'a' is used twice");
  EXPECT_REFUSED("nodes:\n  - {name: Reid-1, executable: pom_a}\n", "'nodes[0].name'",
                 "must be [a-z0-9_]+");
  EXPECT_REFUSED(std::string("max_restarts: many\n") + kNode, "'max_restarts'",
                 "must be an integer in [0, 1000000], got many");
  EXPECT_REFUSED("nodes:\n  - {name: a, executable: pom_a, start_delay_s: soon}\n",
                 "'nodes.a.start_delay_s'", "must be a number in [0, 3600], got soon");
  EXPECT_REFUSED(std::string("common_args: --domain\n") + kNode, "'common_args'", "must be a list");
  EXPECT_REFUSED(std::string("vars: [a, b]\n") + kNode, "'vars'", "must be a map");
  EXPECT_REFUSED("nodes:\n  - {name: a, executable: pom_a, restart: sometimes}\n",
                 "'nodes.a.restart'", "true, false or always", "'sometimes'");
  EXPECT_REFUSED("nodes:\n  - {name: a, executable: pom_a, args: [\"${nope}\"]}\n",
                 "'nodes.a.args'", "unknown variable ${nope}");
  EXPECT_REFUSED(std::string("vars: {x: \"${y}\", y: 1}\n") + kNode, "'vars.x'",
                 "unknown variable ${y}");
  EXPECT_REFUSED("nodes:\n  - {name: a, executable: pom_a, args: [\"${open\"]}\n",
                 "unterminated ${");
  EXPECT_REFUSED("nodes:\n  - {name: a, executable: pom_none_such}\n", "'nodes.a.executable'",
                 "'pom_none_such' is not found");
  EXPECT_REFUSED("nodes:\n  - {name: a, executable: bin/not_executable}\n", "'nodes.a.executable'",
                 "not executable");
  EXPECT_REFUSED(std::string("restart_delay_s: -1\n") + kNode, "'restart_delay_s'",
                 "must be a number in [0, 3600], got -1");
  EXPECT_REFUSED("nodes:\n  - {name: a, executable: pom_a, start_delay_s: -0.5}\n",
                 "'nodes.a.start_delay_s'", "must be a number in [0, 3600], got -0.5");
  EXPECT_REFUSED(std::string("restart_window_s: 0\n") + kNode, "'restart_window_s'",
                 "must be a number in (0, 86400], got 0");
  EXPECT_REFUSED(std::string("stop_timeout_s: .nan\n") + kNode, "'stop_timeout_s'",
                 "must be a number in (0, 3600], got .nan");
  EXPECT_REFUSED(std::string("max_restarts: -1\n") + kNode, "'max_restarts'",
                 "must be an integer in [0, 1000000], got -1");
  EXPECT_REFUSED(std::string("domain: 233\n") + kNode, "'domain'",
                 "must be an integer in [0, 232], got 233");
  EXPECT_REFUSED("run_dir: /tmp/x\n", "'nodes'", "is required");
  EXPECT_REFUSED("nodes: []\n", "'nodes'", "non-empty list");
  EXPECT_REFUSED("nodes:\n  - just_a_name\n", "'nodes[0]'", "must be a map");
  // Every message names the file.
  const std::string path = write("max_restarts: many\n");
  try {
    load_launch_file(path, overrides_);
    ADD_FAILURE() << "accepted";
  } catch (const pom::options::OptionError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
  EXPECT_THROW(load_launch_file((dir_ / "absent.yaml").string(), overrides_),
               pom::options::OptionError);
}

TEST_F(LaunchFile, AnOptionalNodeIsLeftOutUnlessEnabled) {
  const std::string text =
      "vars: {view: \"false\"}\n"
      "nodes:\n"
      "  - {name: a, executable: pom_a}\n"
      "  - {name: v, executable: pom_not_built, enabled: \"${view}\"}\n";
  // Left out, its executable is not even looked for.
  const LaunchSpec off = load(text);
  ASSERT_EQ(off.nodes.size(), 1u);
  EXPECT_EQ(off.nodes[0].name, "a");
  overrides_.vars["view"] = "true";
  EXPECT_NE(error(text).find("pom_not_built"), std::string::npos);
  const std::string b =
      "nodes:\n  - {name: a, executable: pom_a}\n"
      "  - {name: b, executable: pom_b, enabled: \"${view}\"}\n";
  EXPECT_EQ(load(b).nodes.size(), 2u);
  overrides_.vars["view"] = "maybe";
  EXPECT_NE(error(b).find("enabled"), std::string::npos);
  EXPECT_NE(error(b).find("must be true or false, got 'maybe'"), std::string::npos);
}

TEST_F(LaunchFile, SubstituteReplacesEveryVariable) {
  const std::map<std::string, std::string> vars = {{"a", "1"}, {"bc", "two"}};
  EXPECT_EQ(substitute("x${a}y${bc}${a}", vars), "x1ytwo1");
  EXPECT_EQ(substitute("no vars $a {a}", vars), "no vars $a {a}");
  EXPECT_THROW(substitute("${b}", vars), pom::options::OptionError);
}

TEST_F(LaunchFile, ExecutablesAreFoundInTheBinDirThenInPath) {
  EXPECT_EQ(find_executable("pom_a", (dir_ / "bin").string(), dir_),
            (dir_ / "bin" / "pom_a").string());
  EXPECT_EQ(find_executable("sh", (dir_ / "bin").string(), dir_).substr(0, 1), "/");  // in PATH
  EXPECT_THROW(find_executable("pom_a", "", "/"), pom::options::OptionError);
  EXPECT_THROW(find_executable("not_executable", (dir_ / "bin").string(), dir_),
               pom::options::OptionError);
}

// config/graph.yaml runs every node with DDS Security on; --set security=off is plain DDS.
TEST_F(LaunchFile, TheGraphRunsWithSecurityUnlessToldOtherwise) {
  const std::string graph = POM_SOURCE_DIR "/config/graph.yaml";
  for (const char* exe : {"pom_memory_owner", "pom_detector", "pom_lifting", "pom_reid",
                          "pom_relations", "pom_vlm_state", "pom_tool_server"}) {
    const fs::path p = dir_ / "bin" / exe;
    std::ofstream(p) << "#!/bin/sh\nexit 0\n";
    ::chmod(p.c_str(), 0755);
  }
  const auto security_of = [](const NodeSpec& n) {
    for (std::size_t i = 0; i + 1 < n.args.size(); ++i) {
      if (n.args[i] == "--security") return n.args[i + 1];
    }
    return std::string("(not given)");
  };
  const LaunchSpec secure = load_launch_file(graph, overrides_);
  ASSERT_GE(secure.nodes.size(), 7u);
  for (const NodeSpec& n : secure.nodes) EXPECT_EQ(security_of(n), "on") << n.name;
  overrides_.vars["security"] = "off";
  for (const NodeSpec& n : load_launch_file(graph, overrides_).nodes) {
    EXPECT_EQ(security_of(n), "off") << n.name;
  }
}

}  // namespace
}  // namespace pom::launch
