#include "endpoint.hpp"

#include <nlohmann/json.hpp>

namespace pom::llm::detail {

namespace {
// Enough of a body to recognise it (an HTML error page, a truncated JSON) in one log line.
constexpr std::size_t kExcerptBytes = 200;
}  // namespace

Endpoint parse_endpoint(const std::string& url) {
  Endpoint e;
  std::string rest;
  if (url.rfind("http://", 0) == 0) {
    rest = url.substr(7);
  } else if (url.rfind("https://", 0) == 0) {
    rest = url.substr(8);
    e.https = true;
#ifndef CPPHTTPLIB_OPENSSL_SUPPORT
    throw std::invalid_argument("'" + url +
                                "': https needs cpp-httplib built with OpenSSL, and this one "
                                "was not (use http://)");
#endif
  } else {
    throw std::invalid_argument("'" + url + "' is not an http:// or https:// URL");
  }
  const std::size_t slash = rest.find('/');
  const std::string host = rest.substr(0, slash);
  if (host.empty() || host.front() == ':') {
    throw std::invalid_argument("'" + url + "' has no host");
  }
  if (rest.find_first_of("?#") != std::string::npos) {
    throw std::invalid_argument("'" + url + "' must not have a query or fragment");
  }
  e.origin = (e.https ? "https://" : "http://") + host;
  e.prefix = slash == std::string::npos ? "" : rest.substr(slash);
  while (!e.prefix.empty() && e.prefix.back() == '/') e.prefix.pop_back();
  return e;
}

std::string excerpt(const std::string& body) {
  std::string out = body.substr(0, kExcerptBytes);
  for (char& c : out) {
    if (static_cast<unsigned char>(c) < 0x20) c = ' ';
  }
  if (body.size() > kExcerptBytes) out += "...";
  return out.empty() ? "(empty body)" : "'" + out + "'";
}

std::string server_message(const std::string& body) {
  const nlohmann::json j = nlohmann::json::parse(body, nullptr, false);
  if (j.is_object()) {
    for (const char* key : {"error", "detail", "message"}) {
      if (!j.contains(key)) continue;
      const nlohmann::json& v = j.at(key);
      if (v.is_string()) return v.get<std::string>();
      if (v.is_object() && v.contains("message") && v.at("message").is_string()) {
        return v.at("message").get<std::string>();
      }
      return v.dump();
    }
  }
  return excerpt(body);
}

}  // namespace pom::llm::detail
