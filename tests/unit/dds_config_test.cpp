// Which Cyclone configuration a node uses (nodes/common/node.hpp, choose_dds_config): an
// explicit --dds-config wins over CYCLONEDDS_URI and says so, the environment is used (and
// said) without it, and the installed config/dds.xml otherwise.
#include <gtest/gtest.h>

#include "node.hpp"

namespace pom::node {
namespace {

TEST(DdsConfig, AnExplicitFlagWinsOverTheEnvironmentWithAWarningNamingBoth) {
  const DdsConfigChoice c = choose_dds_config("/etc/pom/dds.xml", "file:///tmp/other.xml",
                                              "/usr/share/pom/config/dds.xml");
  EXPECT_EQ(c.uri, "file:///etc/pom/dds.xml");
  EXPECT_NE(c.message.find("--dds-config /etc/pom/dds.xml"), std::string::npos) << c.message;
  EXPECT_NE(c.message.find("CYCLONEDDS_URI=file:///tmp/other.xml"), std::string::npos) << c.message;
}

TEST(DdsConfig, TheFlagAloneOrTheSameFileInTheEnvironmentNeedsNoWarning) {
  EXPECT_EQ(choose_dds_config("/etc/pom/dds.xml", nullptr, "").message, "");
  EXPECT_EQ(choose_dds_config("/etc/pom/dds.xml", "file:///etc/pom/dds.xml", "").message, "");
  // A relative flag is made absolute (Cyclone resolves the URI from any working directory).
  const DdsConfigChoice c = choose_dds_config("dds.xml", nullptr, "");
  EXPECT_EQ(c.uri.rfind("file:///", 0), 0u) << c.uri;
  EXPECT_NE(c.uri.find("/dds.xml"), std::string::npos) << c.uri;
}

TEST(DdsConfig, WithoutTheFlagTheEnvironmentIsUsedAndSaid) {
  const DdsConfigChoice c = choose_dds_config("", "<CycloneDDS/>", "/usr/share/pom/config/dds.xml");
  EXPECT_EQ(c.uri, "<CycloneDDS/>");  // Cyclone also takes inline XML there
  EXPECT_NE(c.message.find("CYCLONEDDS_URI=<CycloneDDS/>"), std::string::npos) << c.message;
}

TEST(DdsConfig, WithNeitherTheInstalledConfigIsUsed) {
  const DdsConfigChoice c = choose_dds_config("", nullptr, "/usr/share/pom/config/dds.xml");
  EXPECT_EQ(c.uri, "file:///usr/share/pom/config/dds.xml");
  EXPECT_EQ(c.message, "");
  // An empty variable counts as unset.
  EXPECT_EQ(choose_dds_config("", "", "/usr/share/pom/config/dds.xml").uri,
            "file:///usr/share/pom/config/dds.xml");
}

}  // namespace
}  // namespace pom::node
