#include "launch_file.hpp"

#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <cstdlib>
#include <regex>
#include <set>
#include <sstream>

#include "pom/options/install_paths.hpp"
#include "pom/options/yaml_section.hpp"

namespace pom::launch {

namespace fs = std::filesystem;
using pom::options::OptionError;
using pom::options::YamlSection;

std::string substitute(const std::string& in, const std::map<std::string, std::string>& vars) {
  std::string out;
  for (std::size_t i = 0; i < in.size();) {
    if (in.compare(i, 2, "${") == 0) {
      const std::size_t end = in.find('}', i);
      if (end == std::string::npos) throw OptionError("unterminated ${ in '" + in + "'");
      const std::string name = in.substr(i + 2, end - i - 2);
      const auto it = vars.find(name);
      if (it == vars.end()) throw OptionError("unknown variable ${" + name + "}");
      out += it->second;
      i = end + 1;
    } else {
      out += in[i++];
    }
  }
  return out;
}

std::string find_executable(const std::string& exe, const std::string& bin_dir,
                            const fs::path& config_dir) {
  auto runnable = [](const fs::path& p) {
    return ::access(p.c_str(), X_OK) == 0 && fs::is_regular_file(p);
  };
  if (exe.find('/') != std::string::npos) {
    const fs::path p = fs::path(exe).is_absolute() ? fs::path(exe) : config_dir / exe;
    if (runnable(p)) return fs::absolute(p).string();
    throw OptionError(p.string() + " does not exist or is not executable");
  }
  if (!bin_dir.empty() && runnable(fs::path(bin_dir) / exe)) {
    return (fs::path(bin_dir) / exe).string();
  }
  if (const char* path = std::getenv("PATH")) {
    std::stringstream ss(path);
    std::string dir;
    while (std::getline(ss, dir, ':')) {
      if (!dir.empty() && runnable(fs::path(dir) / exe)) return (fs::path(dir) / exe).string();
    }
  }
  throw OptionError("'" + exe + "' is not found in " + (bin_dir.empty() ? "" : bin_dir + " or ") +
                    "PATH");
}

namespace {

// An error about the value of `key` of `s` ("config FILE: key 'nodes.reid.args': ...").
[[noreturn]] void fail_value(const YamlSection& s, const std::string& key,
                             const std::string& what) {
  throw OptionError("config " + s.source() + ": key '" + s.name(key) + "': " + what);
}

std::string substituted(const YamlSection& s, const std::string& key, const std::string& text,
                        const std::map<std::string, std::string>& vars) {
  try {
    return substitute(text, vars);
  } catch (const OptionError& e) {
    fail_value(s, key, e.what());
  }
}

// The list of strings `key` of `s` (node: the section's map), ${}s substituted.
std::vector<std::string> string_list(YamlSection& s, const YAML::Node& node, const char* key,
                                     const std::map<std::string, std::string>& vars) {
  std::vector<std::string> out;
  if (node[key] && !node[key].IsSequence()) s.fail(key, "must be a list");
  s.get(key, out);
  for (std::string& a : out) a = substituted(s, key, a, vars);
  return out;
}

// The map of strings `key` of `s` (node: the section's map), in order, ${}s substituted with
// `vars`; with `grow`, each entry is added to vars before the next one is read.
void string_map(YamlSection& s, const YAML::Node& node, const char* key,
                std::map<std::string, std::string>& vars, std::map<std::string, std::string>& out,
                bool grow) {
  YamlSection m = s.child(key);  // throws when it is not a map
  if (!node[key]) return;
  for (const auto& kv : node[key]) {
    const std::string k = kv.first.as<std::string>();
    std::string v;
    m.get(k.c_str(), v);
    out[k] = substituted(m, k, v, vars);
    if (grow) vars[k] = out[k];
  }
}

}  // namespace

LaunchSpec load_launch_file(const std::string& path, const Overrides& o) {
  const YAML::Node doc = pom::options::load_yaml_file(path);
  YamlSection root(doc, "", path);
  LaunchSpec s;
  const fs::path config_dir = fs::absolute(path).parent_path();
  root.has("name");  // informative only

  using pom::options::Range;
  int domain = s.domain;
  root.get("domain", domain, Range::closed(0, 232));
  s.domain = o.domain ? *o.domain : domain;
  if (s.domain < 0 || s.domain > 232) {
    throw OptionError("--domain must be 0..232, got " + std::to_string(s.domain));
  }
  std::map<std::string, std::string> vars = {{"domain", std::to_string(s.domain)},
                                             {"config_dir", config_dir.string()},
                                             {"data_dir", pom::options::data_dir()},
                                             {"bin_dir", o.bin_dir}};
  std::string run_dir = s.run_dir;
  root.get("run_dir", run_dir);
  s.run_dir = o.run_dir ? *o.run_dir : substituted(root, "run_dir", run_dir, vars);
  s.run_dir = fs::absolute(s.run_dir).string();
  vars["run_dir"] = s.run_dir;
  std::map<std::string, std::string> file_vars;
  string_map(root, doc, "vars", vars, file_vars, true);
  for (const auto& [k, v] : o.vars) vars[k] = v;

  root.get("restart_delay_s", s.restart_delay_s, Range::closed(0, 3600));
  root.get("max_restarts", s.max_restarts, Range::closed(0, 1e6));
  root.get("restart_window_s", s.restart_window_s, Range::above(0, 86400));
  root.get("stop_timeout_s", s.stop_timeout_s, Range::above(0, 3600));
  const std::vector<std::string> common = string_list(root, doc, "common_args", vars);

  const bool has_nodes = root.has("nodes");
  root.finish();  // no other top-level key
  if (!has_nodes) root.fail("nodes", "is required (a non-empty list of nodes)");
  const YAML::Node nodes = doc["nodes"];
  if (!nodes.IsSequence() || nodes.size() == 0) {
    root.fail("nodes", "must be a non-empty list of nodes");
  }
  static const std::regex kName("[a-z0-9_]+");
  std::set<std::string> names;
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    const YAML::Node n = nodes[i];
    NodeSpec spec;
    {
      YamlSection first(n, "nodes[" + std::to_string(i) + "]", path);  // throws if not a map
      if (!first.has("name")) first.fail("name", "is required");
      first.get("name", spec.name);
      if (!std::regex_match(spec.name, kName)) {
        first.fail("name", "'" + spec.name + "' must be [a-z0-9_]+");
      }
      if (!names.insert(spec.name).second) first.fail("name", "'" + spec.name + "' is used twice");
    }
    YamlSection node(n, "nodes." + spec.name, path);
    node.has("name");
    std::string exe, restart = "true", enabled = "true";
    node.get("executable", exe);
    node.get("restart", restart);
    node.get("enabled", enabled);
    node.get("start_delay_s", spec.start_delay_s, Range::closed(0, 3600));
    spec.args = string_list(node, n, "args", vars);
    std::map<std::string, std::string> env_vars = vars;
    string_map(node, n, "env", env_vars, spec.env, false);
    node.finish();
    try {
      enabled = substitute(enabled, vars);
    } catch (const OptionError& e) {
      fail_value(node, "enabled", e.what());
    }
    if (enabled == "false") continue;  // an optional node left out (its executable may be absent)
    if (enabled != "true") node.fail("enabled", "must be true or false, got '" + enabled + "'");
    if (exe.empty()) node.fail("executable", "is required");
    try {
      spec.executable = find_executable(exe, o.bin_dir, config_dir);
    } catch (const OptionError& e) {
      fail_value(node, "executable", e.what());
    }
    spec.args.insert(spec.args.end(), common.begin(), common.end());
    if (restart == "true") {
      spec.restart = Restart::kOnCrash;
    } else if (restart == "false") {
      spec.restart = Restart::kNever;
    } else if (restart == "always") {
      spec.restart = Restart::kAlways;
    } else {
      node.fail("restart", "must be true, false or always, got '" + restart + "'");
    }
    s.nodes.push_back(std::move(spec));
  }
  return s;
}

}  // namespace pom::launch
