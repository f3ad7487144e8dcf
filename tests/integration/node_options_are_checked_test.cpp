// Every node checks its flags and its YAML once, before it joins the bus: a typo in a key or an
// enum value, a value of the wrong type or an unknown flag ends it with exit code 2 and a
// message naming the problem (it never runs with a silently ignored setting).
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
  const Outcome typo = start(d, "pom_reid", {"--config", yaml(d, "a.yaml", "mode: realtme\n")});
  EXPECT_EQ(typo.code, 2);
  EXPECT_NE(typo.log.find("'mode' must be one of lossless, realtime"), std::string::npos)
      << typo.log;
  const Outcome type = start(d, "pom_reid", {"--config", yaml(d, "b.yaml", "resend_ms: soon\n")});
  EXPECT_EQ(type.code, 2);
  EXPECT_NE(type.log.find("'resend_ms' has the wrong type"), std::string::npos) << type.log;
  const Outcome key =
      start(d, "pom_lifting", {"--config", yaml(d, "c.yaml", "detection: frame\n")});
  EXPECT_EQ(key.code, 2);
  EXPECT_NE(key.log.find("'detection' is not a known key"), std::string::npos) << key.log;
  const Outcome flag = start(d, "pom_relations", {"--bogus"});
  EXPECT_EQ(flag.code, 2);
  EXPECT_NE(flag.log.find("--bogus"), std::string::npos) << flag.log;
  const Outcome domain = start(d, "pom_detector", {"--domain", "400"});
  EXPECT_EQ(domain.code, 2);
  EXPECT_NE(domain.log.find("--domain"), std::string::npos) << domain.log;
  const Outcome db = start(d, "pom_memory_owner", {});
  EXPECT_EQ(db.code, 2);
  EXPECT_NE(db.log.find("--db"), std::string::npos) << db.log;
  EXPECT_EQ(start(d, "pom_vlm_state", {"--help"}).code, 0);
}

}  // namespace
}  // namespace pom::test
