#pragma once
// Where a POM executable finds its shared files (the default config/dds.xml, launch
// descriptions): $POM_DATA_DIR when set, else <folder of the executable>/../share/pom. The
// build tree mirrors the install tree (build/bin and build/share/pom/config -> config/), so
// the same rule works in both, and nothing depends on where the sources were.

#include <string>

namespace pom::options {

//! The folder of the running executable (from /proc/self/exe).
std::string executable_dir();
//! $POM_DATA_DIR, else executable_dir()/../share/pom (normalised).
std::string data_dir();
//! data_dir()/config/<name>.
std::string config_path(const std::string& name);

}  // namespace pom::options
