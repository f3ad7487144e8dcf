#pragma once
// The options of one program, declared once (CLI11 underneath). An option declared with add()
// is both a flag (--wait-for-relations) and, for programs that take --config FILE, a key of
// that YAML file (wait_for_relations); a flag given on the command line wins over the key,
// the key over the default. Parsing never exits the process: parse() returns the exit code
// the program should end with (0 after --help, 2 after an unknown flag, a missing value, a
// value of the wrong type, a bad enum value or a bad/unknown YAML key, each named in the
// message on stderr), or nothing when the program should run.

#include <yaml-cpp/yaml.h>

#include <CLI/CLI.hpp>
#include <functional>
#include <iosfwd>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "pom/options/yaml_section.hpp"

namespace pom::options {

class OptionSet {
 public:
  OptionSet(std::string program, std::string description);

  //! A flag and a YAML key (when config_file() is enabled) bound to `value`.
  template <typename T>
  CLI::Option* add(const std::string& name, T& value, const std::string& help) {
    CLI::Option* o = app_.add_option(flag(name), value, help);
    if (has_default(value)) o->capture_default_str();
    keys_.push_back({name, o, [&value](YamlSection& s, const char* key) { s.get(key, value); }});
    return o;
  }

  //! A numeric flag and YAML key whose value must be in `range`, on the command line and in the
  //! config file alike (a CLI11 check() covers only the command line).
  template <typename T>
  CLI::Option* add(const std::string& name, T& value, const std::string& help, const Range& range) {
    CLI::Option* o = app_.add_option(flag(name), value, help);
    if (has_default(value)) o->capture_default_str();
    o->check(range_check(range, std::is_integral_v<T>));
    keys_.push_back(
        {name, o, [&value, range](YamlSection& s, const char* key) { s.get(key, value, range); }});
    return o;
  }

  //! An option with no default (unset unless the flag or the key is given).
  template <typename T>
  CLI::Option* add(const std::string& name, std::optional<T>& value, const std::string& help) {
    auto given = std::make_shared<T>();
    CLI::Option* o = app_.add_option(flag(name), *given, help);
    after_parse_.push_back([given, &value, o] {
      if (o->count() > 0) value = *given;
    });
    keys_.push_back({name, o, [&value](YamlSection& s, const char* key) {
                       if (!s.has(key)) return;
                       T v{};
                       s.get(key, v);
                       value = v;
                     }});
    return o;
  }

  //! A string flag / key that must be one of `names`; stored as the enum.
  template <typename E>
  CLI::Option* add_enum(const std::string& name, E& value,
                        std::vector<std::pair<std::string, E>> names, const std::string& help) {
    std::vector<std::string> choices;
    std::string current;
    for (const auto& n : names) {
      choices.push_back(n.first);
      if (n.second == value) current = n.first;
    }
    auto text = std::make_shared<std::string>(current);
    CLI::Option* o = app_.add_option(flag(name), *text, help)->check(CLI::IsMember(choices));
    o->default_str(current);
    after_parse_.push_back([text, &value, names, o] {
      if (o->count() == 0) return;
      for (const auto& n : names) {
        if (n.first == *text) value = n.second;
      }
    });
    keys_.push_back({name, o, [&value, names](YamlSection& s, const char* key) {
                       s.get_enum(key, value, names);
                     }});
    return o;
  }

  //! A flag without a value (--quiet); also a boolean YAML key.
  CLI::Option* add_flag(const std::string& name, bool& value, const std::string& help);

  //! A flag that is not a YAML key (--domain, --out).
  template <typename T>
  CLI::Option* add_cli_only(const std::string& name, T& value, const std::string& help) {
    CLI::Option* o = app_.add_option(flag(name), value, help);
    if (has_default(value)) o->capture_default_str();
    return o;
  }

  //! A positional argument.
  template <typename T>
  CLI::Option* add_positional(const std::string& name, T& value, const std::string& help) {
    return app_.add_option(name, value, help);
  }

  //! Enables --config FILE: the YAML keys of the options added with add()/add_enum()/
  //! add_flag(), plus the keys accepted by `extra` (called with the root section, it reads
  //! what it knows; every other key is an error).
  void config_file(std::string& path, std::function<void(YamlSection&)> extra = {});
  //! Sets the reader of the config file's extra keys (see config_file) after config_file was
  //! enabled elsewhere (a node's common options enable it; the node adds its nested sections).
  void config_extra(std::function<void(YamlSection&)> extra) { extra_ = std::move(extra); }

  //! Runs after a successful parse (cross-option checks); throw OptionError to refuse.
  void check(std::function<void()> f) { checks_.push_back(std::move(f)); }

  //! Parses the command line and then the config file. See the header comment.
  std::optional<int> parse(int argc, char** argv) noexcept;
  //! The same with an argument list (without the program name); for tests.
  std::optional<int> parse(const std::vector<std::string>& args) noexcept;

  //! Where parse() writes the help text and its messages (std::cout and std::cerr unless set);
  //! a parser inside a library sends them to strings and reports error() itself.
  void set_streams(std::ostream& out, std::ostream& err) {
    out_ = &out;
    err_ = &err;
  }
  //! The message of the last refused parse, without the program name ("" when none).
  const std::string& error() const { return error_; }
  //! Words an argument nobody declared as `unknown(arg)` (e.g. "unknown option --x") instead of
  //! CLI11's "The following argument was not expected: --x", and a flag given without its value
  //! as "--out needs a value" instead of "--out: 1 required TEXT missing".
  void plain_messages(std::function<std::string(const std::string&)> unknown) {
    unknown_ = std::move(unknown);
  }

  //! The config file's content (null when there is none).
  const YAML::Node& yaml() const { return yaml_; }
  const std::string& program() const { return program_; }
  CLI::App& app() { return app_; }
  //! What was given, after parse: was the flag on the command line?
  bool given(const std::string& name) const;

 private:
  struct Key {
    std::string name;
    CLI::Option* option;
    std::function<void(YamlSection&, const char*)> read;
  };
  static std::string flag(const std::string& name);
  static CLI::Validator range_check(const Range& range, bool integer);
  template <typename T>
  static bool has_default(const T&) {
    return CLI::detail::is_istreamable<T>::value && CLI::detail::is_ostreamable<T>::value;
  }
  std::optional<int> finish() noexcept;
  std::optional<int> refused(const CLI::ParseError& e, bool hint) noexcept;

  std::string program_;
  CLI::App app_;
  std::vector<Key> keys_;
  std::vector<std::function<void()>> after_parse_;
  std::vector<std::function<void()>> checks_;
  std::string* config_path_ = nullptr;
  std::function<void(YamlSection&)> extra_;
  YAML::Node yaml_;
  std::ostream* out_;
  std::ostream* err_;
  std::string error_;
  std::function<std::string(const std::string&)> unknown_;
};

}  // namespace pom::options
