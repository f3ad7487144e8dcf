#pragma once
// Loading the engine's configuration from YAML (config/memory.yaml documents every key). Keys
// are checked once: an unknown key, a wrong type or an invalid value is an InputError naming
// the file and the key. Missing keys keep the paper's defaults.

#include <string>

#include "pom/memory/memory_updater.hpp"
#include "pom/memory/text_encoder.hpp"

namespace pom::options {
class YamlSection;
}

namespace pom {

// Every numeric key has a range (config/memory.yaml and config/README.md list them): a value
// outside it, NaN included, is refused at load with the key's dotted name and the range
// ("config memory.yaml: key 'static_reid.iou_gate' must be a number in [0, 1], got -1").
UpdaterConfig load_updater_config(const std::string& path);
UpdaterConfig updater_config_from_yaml(const std::string& yaml_text,
                                       const std::string& source = "<string>");
//! The same ranges for a config built in code (UpdaterConfig::validate calls it); throws
//! InputError "static_reid.iou_gate must be in [0, 1], got -1".
void check_numeric_ranges(const UpdaterConfig& config);

//! Reads a text encoder section (keys: type, model, token_embedding, vocab, name, prompt,
//! context_length, dimension; docs/models.md) into `out`, for a tool's own YAML file. Every key
//! is checked: a bad one is an options::OptionError naming the file and the dotted key.
void read_text_encoder(options::YamlSection section, TextEncoderConfig& out);
//! The same for a YAML text holding that map; throws InputError naming `source` and the key.
TextEncoderConfig text_encoder_config_from_yaml(const std::string& yaml_text,
                                                const std::string& source = "<string>");

}  // namespace pom
