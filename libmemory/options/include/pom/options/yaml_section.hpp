#pragma once
// Typed reading of one YAML map, with every key checked: a value of the wrong type, a value
// outside its set of names, a map where a scalar is expected, or a key nobody declared is an
// OptionError naming the file and the dotted key ("config reid.yaml: key 'mode' must be one
// of lossless, realtime"). Missing keys leave the value as it was (the default).

#include <yaml-cpp/yaml.h>

#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace pom::options {

//! A bad flag, config file or config key; the message names it.
class OptionError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class YamlSection {
 public:
  //! `node` may be null (an absent section: every key keeps its default) or a map. `path` is
  //! the dotted key of this section ("" for the root), `source` the file name for messages.
  YamlSection(YAML::Node node, std::string path, std::string source);

  //! Reads `key` into `value` when present; throws when it does not convert to T.
  template <typename T>
  void get(const char* key, T& value) {
    known_.insert(key);
    const YAML::Node v = lookup(key);
    if (!v) return;
    try {
      value = v.as<T>();
    } catch (const YAML::Exception&) {
      fail(key, "has the wrong type");
    }
  }

  //! Reads a string key that must be one of `names` into the matching enum value.
  template <typename E>
  void get_enum(const char* key, E& value, const std::vector<std::pair<std::string, E>>& names) {
    std::string s;
    get(key, s);
    if (!lookup(key)) return;
    for (const auto& [name, e] : names) {
      if (name == s) {
        value = e;
        return;
      }
    }
    fail(key, "must be one of " + join(names) + ", got '" + s + "'");
  }

  //! True when the section has `key` (and marks it known).
  bool has(const char* key);
  //! The nested map `key` (an absent key gives an empty section).
  YamlSection child(const char* key);
  //! Throws for the first key of this map that no get/child/has asked for.
  void finish() const;
  [[noreturn]] void fail(const std::string& key, const std::string& what) const;

  //! The dotted name of `key` in this section ("split.depth_tolerance").
  std::string name(const std::string& key) const;
  const std::string& source() const { return source_; }

 private:
  YAML::Node lookup(const char* key) const;
  template <typename E>
  static std::string join(const std::vector<std::pair<std::string, E>>& names) {
    std::string out;
    for (const auto& n : names) out += (out.empty() ? "" : ", ") + n.first;
    return out;
  }

  YAML::Node node_;
  std::string path_;
  std::string source_;
  std::set<std::string> known_;
};

//! Loads a YAML file; throws OptionError naming the file when it cannot be read or parsed.
YAML::Node load_yaml_file(const std::string& path);

}  // namespace pom::options
