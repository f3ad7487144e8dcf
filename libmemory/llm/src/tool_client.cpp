#include "pom/llm/tool_client.hpp"

// httplib only here and in openai_chat_client.cpp (its <resolv.h> must not meet Eigen).
#include <httplib.h>

#include <chrono>
#include <cmath>
#include <cstdlib>

#include "endpoint.hpp"

namespace pom::llm {

using nlohmann::json;

void read_tool_server_config(pom::options::YamlSection& s, ToolServerConfig& out) {
  s.get("url", out.url);
  s.get("token_env", out.token_env);
  s.get("timeout_s", out.timeout_s, pom::options::Range::above(0, 3600));
  s.finish();
}

ToolServerClient::ToolServerClient(ToolServerConfig config) : config_(std::move(config)) {
  try {
    const detail::Endpoint e = detail::parse_endpoint(config_.url);
    origin_ = e.origin;
    prefix_ = e.prefix;
  } catch (const std::invalid_argument& err) {
    throw ToolServerError(std::string("tool server ") + err.what());
  }
  if (!config_.token_env.empty()) {
    if (const char* token = std::getenv(config_.token_env.c_str())) token_ = token;
  }
}

ToolServerClient::Reply ToolServerClient::request(const std::string& method,
                                                  const std::string& path,
                                                  const std::string& body) const {
  httplib::Client client(origin_);
  const auto us = std::chrono::microseconds(std::llround(config_.timeout_s * 1e6));
  client.set_connection_timeout(us);
  client.set_read_timeout(us);
  client.set_write_timeout(us);
  httplib::Headers headers = {{"Accept", "application/json"}};
  if (!token_.empty()) headers.emplace("Authorization", "Bearer " + token_);
  const std::string target = prefix_ + path;
  const httplib::Result res = method == "GET"
                                  ? client.Get(target.c_str(), headers)
                                  : client.Post(target.c_str(), headers, body, "application/json");
  if (!res) {
    const bool refused = res.error() == httplib::Error::Connection;
    throw ToolServerError("tool server " + origin_ + target + ": " +
                          (refused ? "cannot connect (is it running?)"
                                   : method + " failed (" + httplib::to_string(res.error()) + ")"));
  }
  if (res->status == 401) {
    throw ToolServerError(
        "tool server " + origin_ + target + ": HTTP 401 (" + detail::server_message(res->body) +
            "): " +
            (token_.empty() ? "it wants a token; set the environment variable " +
                                  (config_.token_env.empty() ? std::string("named by token_env")
                                                             : config_.token_env)
                            : "the token in " + config_.token_env + " was refused"),
        401);
  }
  return {res->status, res->body};
}

ToolCatalog ToolServerClient::parse_catalog(const std::string& body, const std::string& url) {
  const auto bad = [&](const std::string& what) {
    return ToolServerError("tool server " + url + ": " + what + ": " + detail::excerpt(body));
  };
  const json j = json::parse(body, nullptr, false);
  if (!j.is_object() || !j.contains("tools") || !j.at("tools").is_array()) {
    throw bad("the reply has no \"tools\" array");
  }
  ToolCatalog catalog;
  try {
    for (const json& t : j.at("tools")) {
      ToolSpec spec;
      spec.name = t.at("name").get<std::string>();
      spec.description = t.value("description", std::string());
      for (const json& p : t.value("params", json::array())) {
        ToolParam param;
        param.name = p.at("name").get<std::string>();
        param.type = p.value("type", std::string("string"));
        if (p.contains("default")) param.default_value = p.at("default");
        spec.params.push_back(std::move(param));
      }
      catalog.tools.push_back(std::move(spec));
    }
    catalog.categories = j.value("categories", std::vector<std::string>{});
    if (j.contains("memory_version") && j.at("memory_version").is_number_integer()) {
      catalog.memory_version = j.at("memory_version").get<long long>();
    }
  } catch (const json::exception& e) {
    throw bad(std::string("a tool entry breaks the contract (") + e.what() + ")");
  }
  return catalog;
}

ToolCatalog ToolServerClient::list_tools() const {
  const Reply r = request("GET", "/v1/tools", "");
  if (r.status != 200) {
    throw ToolServerError("tool server " + origin_ + prefix_ + "/v1/tools: HTTP " +
                              std::to_string(r.status) + ": " + detail::server_message(r.body),
                          r.status);
  }
  return parse_catalog(r.body, origin_ + prefix_ + "/v1/tools");
}

ToolCallResult ToolServerClient::call(const std::string& tool, const json& args) const {
  const std::string path = "/v1/tools/" + tool;
  const Reply r = request("POST", path, args.dump(-1, ' ', false, json::error_handler_t::replace));
  const json j = json::parse(r.body, nullptr, false);
  ToolCallResult out;
  if (r.status == 200) {
    if (!j.is_object() || !j.contains("text") || !j.at("text").is_string()) {
      throw ToolServerError("tool server " + origin_ + prefix_ + path +
                            ": the reply has no \"text\": " + detail::excerpt(r.body));
    }
    out.text = j.at("text").get<std::string>();
    if (j.contains("result")) out.result = j.at("result");
    return out;
  }
  // 400/404/413/422 (and a 5xx from a failing tool): the model reads the message and may retry.
  out.error = true;
  out.text = detail::server_message(r.body);
  return out;
}

json ToolServerClient::health() const {
  const Reply r = request("GET", "/v1/health", "");
  const json j = json::parse(r.body, nullptr, false);
  if (r.status != 200 || !j.is_object()) {
    throw ToolServerError("tool server " + origin_ + prefix_ + "/v1/health: HTTP " +
                              std::to_string(r.status) + ": " + detail::server_message(r.body),
                          r.status);
  }
  return j;
}

}  // namespace pom::llm
