// Every node checks its flags and its YAML once, before it joins the bus: a typo in a key or an
// enum value, a value of the wrong type or out of its range, or an unknown flag ends it with
// exit code 2 and a message naming the problem (it never runs with a silently ignored setting).
// The engine's config (--engine), read as the node starts, ends it with exit code 1.
#include <gtest/gtest.h>

#include <fstream>

#include "process.hpp"
#include "recording_test_util.hpp"
#include "temp_dir.hpp"

namespace pom::test {
namespace {

struct Outcome {
  int code = -1;
  std::string log;
};

Outcome start(const TempDir& d, const std::string& node, const std::vector<std::string>& args) {
  const std::string log = d / (node + ".log");
  std::remove(log.c_str());
  Outcome o;
  o.code = run(bin(node), args, log, std::chrono::seconds(20));
  o.log = rectest::read_text(log);
  return o;
}

std::string yaml(const TempDir& d, const std::string& name, const std::string& text) {
  const std::string path = d / name;
  std::ofstream(path) << text;
  return path;
}

TEST(NodeOptions, BadYamlOrFlagsEndTheNodeWithExitTwo) {
  TempDir d("node_options");
  // `node` started with `args` ends with `code` and a log holding `message`.
  auto ends = [&](int code, const std::string& message, const std::string& node,
                  const std::vector<std::string>& args) {
    const Outcome o = start(d, node, args);
    EXPECT_EQ(o.code, code) << node << ": " << o.log;
    EXPECT_NE(o.log.find(message), std::string::npos) << node << ": " << o.log;
  };
  ends(2, "'mode' must be one of lossless, realtime", "pom_reid",
       {"--config", yaml(d, "a.yaml", "mode: realtme\n")});
  ends(2, "'resend_ms' must be an integer in [1, 3600000], got soon", "pom_reid",
       {"--config", yaml(d, "b.yaml", "resend_ms: soon\n")});
  // A number out of its range in the YAML is refused as the same flag would be.
  ends(2, "key 'port' must be an integer in [0, 65535], got -5", "pom_tool_server",
       {"--config", yaml(d, "t.yaml", "port: -5\n")});
  ends(2, "key 'vlm.timeout_s' must be a number in (0, 3600], got .nan", "pom_vlm_state",
       {"--config", yaml(d, "v.yaml", "vlm:\n  timeout_s: .nan\n")});
  // The engine's YAML: the node ends before its first frame, naming the key and the range.
  ends(1, "key 'static_reid.iou_gate' must be a number in [0, 1], got -1", "pom_reid",
       {"--domain", "70", "--engine", yaml(d, "e.yaml", "static_reid: {iou_gate: -1}\n")});
  ends(2, "'detection' is not a known key", "pom_lifting",
       {"--config", yaml(d, "c.yaml", "detection: frame\n")});
  ends(2, "--bogus", "pom_relations", {"--bogus"});
  ends(2, "--domain", "pom_detector", {"--domain", "400"});
  ends(2, "--db", "pom_memory_owner", {});
  EXPECT_EQ(start(d, "pom_vlm_state", {"--help"}).code, 0);
}

}  // namespace
}  // namespace pom::test
