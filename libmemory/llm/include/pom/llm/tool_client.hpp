#pragma once
// A client of POM's tool server (the Appendix F tools over HTTP/JSON):
//   GET  /v1/tools         -> {"tools":[{name, description, params:[{name, type, default?}]}],
//                              "categories":[...], "memory_version": N}
//   POST /v1/tools/<name>  {named args} -> 200 {"tool", "text", "result", "memory_version"}
//                          or 4xx {"error": "<message>", "tool": "<name>"}
//   GET  /v1/health        -> {"status":"ok", "memory_version", "objects", "frames"}
// With a token, every request carries "Authorization: Bearer <token>".

#include <yaml-cpp/yaml.h>

#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "pom/llm/react.hpp"
#include "pom/options/yaml_section.hpp"

namespace pom::llm {

struct ToolServerConfig {
  std::string url = "http://127.0.0.1:8765";  //!< the tool server's default address
  std::string token_env = "POM_TOOL_TOKEN";   //!< environment variable holding the bearer
                                              //!< token ("" or unset = none)
  double timeout_s = 120;                     //!< per call: frame_vqa and object_vqa wait for a VLM
};

//! Reads url, token_env and timeout_s from `section` (unknown keys are errors).
void read_tool_server_config(pom::options::YamlSection& section, ToolServerConfig& out);

//! The tool server cannot be used: unreachable, 401, or a reply that breaks the contract.
class ToolServerError : public std::runtime_error {
 public:
  ToolServerError(const std::string& message, int http_status = 0)
      : std::runtime_error(message), http_status_(http_status) {}
  int http_status() const { return http_status_; }

 private:
  int http_status_;
};

struct ToolCatalog {
  std::vector<ToolSpec> tools;
  std::vector<std::string> categories;  //!< the memory's categories ({categories_list})
  long long memory_version = -1;        //!< -1 when the server gives none
};

class ToolServerClient {
 public:
  //! Throws ToolServerError when the URL is not http(s)://host[:port][/path]; reads the token
  //! from the environment once, here.
  explicit ToolServerClient(ToolServerConfig config);

  //! GET /v1/tools.
  ToolCatalog list_tools() const;
  //! POST /v1/tools/<tool>: the text and result on 200; a 4xx/5xx with an error message is
  //! returned as a ToolCallResult with error set (the agent shows it to the model). Throws
  //! ToolServerError when the server is unreachable, refuses the token (401) or breaks the
  //! contract.
  ToolCallResult call(const std::string& tool, const nlohmann::json& args) const;
  //! GET /v1/health.
  nlohmann::json health() const;

  const std::string& url() const { return config_.url; }

  //! The catalog in a GET /v1/tools body; throws ToolServerError naming what is wrong.
  static ToolCatalog parse_catalog(const std::string& body, const std::string& url);

 private:
  struct Reply {
    int status = 0;
    std::string body;
  };
  Reply request(const std::string& method, const std::string& path, const std::string& body) const;

  ToolServerConfig config_;
  std::string origin_;
  std::string prefix_;
  std::string token_;
};

}  // namespace pom::llm
