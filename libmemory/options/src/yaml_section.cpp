#include "pom/options/yaml_section.hpp"

namespace pom::options {

YamlSection::YamlSection(YAML::Node node, std::string path, std::string source)
    : node_(std::move(node)), path_(std::move(path)), source_(std::move(source)) {
  if (node_ && !node_.IsNull() && !node_.IsMap()) {
    throw OptionError("config " + source_ + ": " +
                      (path_.empty() ? "the file" : "key '" + path_ + "'") + " must be a map");
  }
}

YAML::Node YamlSection::lookup(const char* key) const {
  if (!node_ || !node_.IsMap()) return YAML::Node(YAML::NodeType::Undefined);
  return node_[key];
}

bool YamlSection::has(const char* key) {
  known_.insert(key);
  return bool(lookup(key));
}

YamlSection YamlSection::child(const char* key) {
  known_.insert(key);
  return YamlSection(lookup(key), name(key), source_);
}

void YamlSection::finish() const {
  if (!node_ || !node_.IsMap()) return;
  for (const auto& kv : node_) {
    const std::string k = kv.first.as<std::string>();
    if (!known_.count(k)) fail(k, "is not a known key");
  }
}

void YamlSection::fail(const std::string& key, const std::string& what) const {
  throw OptionError("config " + source_ + ": key '" + name(key) + "' " + what);
}

std::string YamlSection::name(const std::string& key) const {
  return path_.empty() ? key : path_ + "." + key;
}

YAML::Node load_yaml_file(const std::string& path) {
  try {
    return YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw OptionError("config " + path + ": cannot be read");
  } catch (const YAML::Exception& e) {
    throw OptionError("config " + path + ": not valid YAML: " + e.what());
  }
}

}  // namespace pom::options
