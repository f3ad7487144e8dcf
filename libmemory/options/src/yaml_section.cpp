#include "pom/options/yaml_section.hpp"

#include <sstream>

namespace pom::options {

YamlSection::YamlSection(YAML::Node node, std::string path, std::string source)
    : node_(std::move(node)), path_(std::move(path)), source_(std::move(source)) {
  if (node_ && !node_.IsNull() && !node_.IsMap()) {
    throw OptionError("config " + source_ + ": " +
                      (path_.empty() ? "the file" : "key '" + path_ + "'") + " must be a map");
  }
}

std::string Range::format(double v) {
  if (std::isfinite(v) && v == std::floor(v) && std::abs(v) < 1e15) {
    return std::to_string(static_cast<long long>(v));
  }
  std::ostringstream s;
  s << v;
  return s.str();
}

std::string Range::text() const {
  return std::string(lo_open ? "(" : "[") + format(lo) + ", " + format(hi) + (hi_open ? ")" : "]");
}

void YamlSection::out_of_range(const char* key, const YAML::Node& v, const Range& range,
                               bool integer, const std::string& item) const {
  const std::string got = v.IsScalar() ? v.Scalar() : v.IsMap() ? "a map" : "a list";
  fail(key, item + "must be " + (integer ? "an integer" : "a number") + " in " + range.text() +
                ", got " + got);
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
