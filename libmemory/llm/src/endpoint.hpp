#pragma once
// The parts of a base URL that httplib needs: the origin its Client connects to and the path
// prefix of every request. Private to pom_llm.

#include <stdexcept>
#include <string>

namespace pom::llm::detail {

struct Endpoint {
  std::string origin;  //!< "http://host:port" (what httplib::Client takes)
  std::string prefix;  //!< the URL's path without a trailing slash ("/v1", or "")
  bool https = false;
};

//! Splits http(s)://host[:port][/path]; throws std::invalid_argument saying what is wrong
//! (another scheme, no host, https without TLS support in httplib).
Endpoint parse_endpoint(const std::string& url);

//! The first bytes of a body, for error messages (control characters shown as spaces).
std::string excerpt(const std::string& body);

//! The error message in an error body: OpenAI's {"error":{"message":...}}, {"error":"..."},
//! FastAPI's {"detail":...} or {"message":...}; else the body's first bytes.
std::string server_message(const std::string& body);

}  // namespace pom::llm::detail
