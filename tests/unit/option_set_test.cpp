// pom::options::OptionSet: one declaration gives a flag and a YAML key; every bad flag, value or
// key ends in exit code 2 with a message naming it, and nothing exits the process.
#include "pom/options/option_set.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "temp_dir.hpp"

namespace pom::options {
namespace {

enum class Mode { kLossless, kRealtime };

struct Parsed {
  std::optional<int> code;
  std::string err;
  int period = 100;
  Mode mode = Mode::kLossless;
  std::optional<bool> wait;
  bool quiet = false;
  std::string config;
};

Parsed parse(const std::vector<std::string>& args, bool with_config = true) {
  Parsed p;
  OptionSet set("prog", "test program");
  std::ostringstream out, err;
  set.set_streams(out, err);
  if (with_config) set.config_file(p.config);
  set.add("period_ms", p.period, "a number", Range::closed(1, 1000));
  set.add_enum("mode", p.mode, {{"lossless", Mode::kLossless}, {"realtime", Mode::kRealtime}},
               "an enum");
  set.add("wait", p.wait, "a tri-state");
  set.add_flag("quiet", p.quiet, "a flag");
  p.code = set.parse(args);
  p.err = err.str();
  return p;
}

std::string yaml_file(const test::TempDir& d, const std::string& text) {
  const std::string path = d / "node.yaml";
  std::ofstream(path) << text;
  return path;
}

TEST(OptionSet, DefaultsFlagsAndKeys) {
  test::TempDir d("options");
  Parsed p = parse({});
  EXPECT_FALSE(p.code);
  EXPECT_EQ(p.period, 100);
  EXPECT_FALSE(p.wait);
  p = parse({"--period-ms", "250", "--mode", "realtime", "--wait", "false", "--quiet"});
  ASSERT_FALSE(p.code) << p.err;
  EXPECT_EQ(p.period, 250);
  EXPECT_EQ(p.mode, Mode::kRealtime);
  ASSERT_TRUE(p.wait);
  EXPECT_FALSE(*p.wait);
  EXPECT_TRUE(p.quiet);
  const std::string f = yaml_file(d, "period_ms: 300\nmode: realtime\nwait: true\n");
  p = parse({"--config", f});
  ASSERT_FALSE(p.code) << p.err;
  EXPECT_EQ(p.period, 300);
  EXPECT_EQ(p.mode, Mode::kRealtime);
  EXPECT_TRUE(p.wait.value_or(false));
  // The flag wins over the key; the last of a repeated flag wins.
  p = parse({"--config", f, "--period-ms", "7", "--period-ms", "8"});
  ASSERT_FALSE(p.code) << p.err;
  EXPECT_EQ(p.period, 8);
}

TEST(OptionSet, BadFlagsAreExitTwoNamingThem) {
  Parsed p = parse({"--bogus"});
  EXPECT_EQ(p.code, 2);
  EXPECT_NE(p.err.find("--bogus"), std::string::npos) << p.err;
  p = parse({"--period-ms"});
  EXPECT_EQ(p.code, 2);
  EXPECT_NE(p.err.find("period-ms"), std::string::npos) << p.err;
  p = parse({"--period-ms", "ten"});
  EXPECT_EQ(p.code, 2);
  EXPECT_NE(p.err.find("period-ms"), std::string::npos) << p.err;
  p = parse({"--period-ms", "5000"});
  EXPECT_EQ(p.code, 2);
  EXPECT_NE(p.err.find("must be an integer in [1, 1000], got 5000"), std::string::npos) << p.err;
  p = parse({"--mode", "realtme"});
  EXPECT_EQ(p.code, 2);
  EXPECT_NE(p.err.find("realtme"), std::string::npos) << p.err;
  EXPECT_EQ(parse({"--help"}).code, 0);
}

TEST(OptionSet, BadYamlIsExitTwoNamingTheFileAndKey) {
  test::TempDir d("options_yaml");
  auto fails_with = [&](const std::string& text, const std::string& needle) {
    const Parsed p = parse({"--config", yaml_file(d, text)});
    EXPECT_EQ(p.code, 2) << text;
    EXPECT_NE(p.err.find(needle), std::string::npos) << text << " -> " << p.err;
    EXPECT_NE(p.err.find("node.yaml"), std::string::npos) << p.err;
  };
  fails_with("mode: realtme\n", "'mode' must be one of lossless, realtime");
  fails_with("period_ms: many\n", "'period_ms' must be an integer in [1, 1000], got many");
  // The range holds for the key as for the flag (a CLI11 check alone covers only the flag).
  fails_with("period_ms: 5000\n", "'period_ms' must be an integer in [1, 1000], got 5000");
  fails_with("period_ms: -1\n", "'period_ms' must be an integer in [1, 1000], got -1");
  fails_with("period_ms: .nan\n", "'period_ms' must be an integer in [1, 1000], got .nan");
  fails_with("wait: sometimes\n", "'wait' has the wrong type");
  fails_with("perod_ms: 3\n", "'perod_ms' is not a known key");
  fails_with("- a\n- b\n", "must be a map");
  fails_with("mode: [unclosed\n", "not valid YAML");
  const Parsed missing = parse({"--config", d / "none.yaml"});
  EXPECT_EQ(missing.code, 2);
  EXPECT_NE(missing.err.find("cannot be read"), std::string::npos) << missing.err;
}

}  // namespace
}  // namespace pom::options
