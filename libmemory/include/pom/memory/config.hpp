#pragma once
// Loading the engine's configuration from YAML (config/memory.yaml documents every key). Keys
// are checked once: an unknown key, a wrong type or an invalid value is an InputError naming
// the file and the key. Missing keys keep the paper's defaults.

#include <string>

#include "pom/memory/memory_updater.hpp"

namespace pom {

UpdaterConfig load_updater_config(const std::string& path);
UpdaterConfig updater_config_from_yaml(const std::string& yaml_text,
                                       const std::string& source = "<string>");

}  // namespace pom
