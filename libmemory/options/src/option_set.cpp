#include "pom/options/option_set.hpp"

#include <algorithm>
#include <cstdlib>
#include <iostream>

namespace pom::options {

OptionSet::OptionSet(std::string program, std::string description)
    : program_(std::move(program)),
      app_(std::move(description), program_),
      out_(&std::cout),
      err_(&std::cerr) {
  // A flag given twice: the last one counts (as with most Unix tools); repeatable options
  // (vectors) say TakeAll themselves.
  app_.option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  app_.get_formatter()->column_width(32);
}

CLI::Validator OptionSet::range_check(const Range& range, bool integer) {
  const std::string what = std::string(integer ? "an integer" : "a number") + " in " + range.text();
  return CLI::Validator(
      [range, what](std::string& in) -> std::string {
        char* end = nullptr;
        const double v = std::strtod(in.c_str(), &end);
        // Not a number at all: CLI11's conversion names the type.
        if (end == in.c_str() || *end != '\0') return {};
        return range.contains(v) ? std::string() : "must be " + what + ", got " + in;
      },
      what);
}

std::string OptionSet::flag(const std::string& name) {
  std::string f = name;
  std::replace(f.begin(), f.end(), '_', '-');
  return "--" + f;
}

CLI::Option* OptionSet::add_flag(const std::string& name, bool& value, const std::string& help) {
  CLI::Option* o = app_.add_flag(flag(name), value, help);
  keys_.push_back({name, o, [&value](YamlSection& s, const char* key) { s.get(key, value); }});
  return o;
}

void OptionSet::config_file(std::string& path, std::function<void(YamlSection&)> extra) {
  config_path_ = &path;
  extra_ = std::move(extra);
  app_.add_option("--config", path, "YAML file of this program's keys");
}

bool OptionSet::given(const std::string& name) const {
  const CLI::Option* o = app_.get_option_no_throw(flag(name));
  return o && o->count() > 0;
}

std::optional<int> OptionSet::parse(int argc, char** argv) noexcept {
  error_.clear();
  try {
    app_.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    *out_ << app_.help();
    return 0;
  } catch (const CLI::ParseError& e) {
    return refused(e, true);
  }
  return finish();
}

std::optional<int> OptionSet::parse(const std::vector<std::string>& args) noexcept {
  std::vector<std::string> reversed(args.rbegin(), args.rend());  // CLI11 takes them reversed
  error_.clear();
  try {
    app_.parse(reversed);
  } catch (const CLI::CallForHelp& e) {
    *out_ << app_.help();
    return 0;
  } catch (const CLI::ParseError& e) {
    return refused(e, false);
  }
  return finish();
}

std::optional<int> OptionSet::refused(const CLI::ParseError& e, bool hint) noexcept {
  error_ = e.what();
  if (unknown_) {
    const std::string what = e.what();
    if (dynamic_cast<const CLI::ExtrasError*>(&e) != nullptr) {
      const std::vector<std::string> extras = app_.remaining();
      if (!extras.empty()) error_ = unknown_(extras.front());
    } else if (dynamic_cast<const CLI::ArgumentMismatch*>(&e) != nullptr && what.size() > 8 &&
               what.compare(what.size() - 8, 8, " missing") == 0 &&
               what.find(": ") != std::string::npos) {
      error_ = what.substr(0, what.find(": ")) + " needs a value";
    }
  }
  *err_ << program_ << ": " << error_ << "\n";
  if (hint) *err_ << "(" << program_ << " --help lists the options)\n";
  return 2;
}

std::optional<int> OptionSet::finish() noexcept {
  try {
    for (const auto& f : after_parse_) f();
    if (config_path_ && !config_path_->empty()) {
      yaml_ = load_yaml_file(*config_path_);
      YamlSection root(yaml_, "", *config_path_);
      for (const Key& k : keys_) {
        // A flag on the command line wins: its key is accepted but not read.
        if (k.option->count() > 0) {
          root.has(k.name.c_str());
        } else {
          k.read(root, k.name.c_str());
        }
      }
      if (extra_) extra_(root);
      root.finish();
    }
    for (const auto& c : checks_) c();
  } catch (const std::exception& e) {
    error_ = e.what();
    *err_ << program_ << ": " << error_ << "\n";
    return 2;
  }
  return std::nullopt;
}

}  // namespace pom::options
