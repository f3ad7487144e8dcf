#include "pom/llm/openai_chat_client.hpp"

// httplib only here and in tool_client.cpp (its <resolv.h> must not meet Eigen in a header).
#include <httplib.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <optional>
#include <thread>

#include "endpoint.hpp"
#include "pom/llm/base64.hpp"

namespace pom::llm {

namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;

// A server may ask for minutes in Retry-After; inside one agent step, waiting longer than this
// is worse than failing with the server's message.
constexpr double kMaxRetryAfterS = 60;
// httplib reports a read timeout and a connection dropped by the server both as Error::Read;
// a failure this close to the configured timeout is the timeout.
constexpr double kTimeoutFraction = 0.95;

//! What one HTTP attempt gave: a status and body, or a transport failure.
struct Attempt {
  std::optional<httplib::Error> failure;  //!< set when no complete reply arrived
  bool too_large = false;                 //!< the body passed max_reply_bytes
  bool late = false;                      //!< the body was still arriving at the deadline
  int status = 0;
  std::string body;
  std::string retry_after;  //!< the Retry-After header ("" when none)
  double elapsed_s = 0;
};

void set_timeouts(httplib::Client& client, double seconds) {
  const auto us = std::chrono::microseconds(std::llround(seconds * 1e6));
  client.set_connection_timeout(us);
  client.set_read_timeout(us);
  client.set_write_timeout(us);
}

//! Seconds in a Retry-After header; nullopt for an HTTP date or garbage (backoff applies).
std::optional<double> retry_after_seconds(const std::string& value) {
  if (value.empty()) return std::nullopt;
  char* end = nullptr;
  const double s = std::strtod(value.c_str(), &end);
  if (end == value.c_str() || *end != '\0' || !(s >= 0)) return std::nullopt;
  return std::min(s, kMaxRetryAfterS);
}

std::string attempts_note(int attempts) {
  return attempts > 1 ? " (gave up after " + std::to_string(attempts) + " attempts)" : "";
}

const std::string* string_at(const json& j, const char* key) {
  const auto it = j.find(key);
  return it != j.end() && it->is_string() ? it->get_ptr<const std::string*>() : nullptr;
}

int int_at(const json& j, const char* key) {
  const auto it = j.find(key);
  return it != j.end() && it->is_number_integer() ? it->get<int>() : 0;
}

}  // namespace

void read_chat_config(pom::options::YamlSection& s, ChatConfig& out) {
  s.get("base_url", out.base_url);
  s.get("model", out.model);
  s.get("api_key_env", out.api_key_env);
  using pom::options::Range;
  s.get("timeout_s", out.timeout_s, Range::above(0, 3600));
  s.get("max_retries", out.max_retries, Range::closed(0, 100));
  s.get("backoff_s", out.backoff_s, Range::closed(0, 600));
  s.get("max_reply_bytes", out.max_reply_bytes, Range::closed(1, 1 << 30));
  s.finish();
}

void read_chat_config(const YAML::Node& node, const std::string& path, const std::string& source,
                      ChatConfig& out) {
  pom::options::YamlSection s(node, path, source);
  read_chat_config(s, out);
}

OpenAiChatClient::OpenAiChatClient(ChatConfig config) : config_(std::move(config)) {
  if (config_.base_url.empty()) {
    throw ChatError(ChatError::Kind::kConfig, "chat client: no endpoint configured (base_url)");
  }
  detail::Endpoint e;
  try {
    e = detail::parse_endpoint(config_.base_url);
  } catch (const std::invalid_argument& err) {
    throw ChatError(ChatError::Kind::kConfig, std::string("chat endpoint ") + err.what());
  }
  if (!(config_.timeout_s > 0) || config_.max_retries < 0 || !(config_.backoff_s >= 0) ||
      config_.max_reply_bytes == 0) {
    throw ChatError(ChatError::Kind::kConfig,
                    "chat endpoint " + config_.base_url +
                        ": timeout_s and max_reply_bytes must be > 0, max_retries and "
                        "backoff_s >= 0");
  }
  origin_ = e.origin;
  path_ = e.prefix + "/chat/completions";
  url_ = origin_ + path_;
  if (!config_.api_key_env.empty()) {
    if (const char* key = std::getenv(config_.api_key_env.c_str())) api_key_ = key;
  }
  name_ = "openai-compatible " + url_ + " model " + config_.model;
}

json OpenAiChatClient::request_body(const ChatRequest& r, const std::string& model) {
  json messages = json::array();
  for (std::size_t i = 0; i < r.messages.size(); ++i) {
    const ChatMessage& m = r.messages[i];
    if (m.role != "system" && m.role != "user" && m.role != "assistant") {
      throw ChatError(ChatError::Kind::kConfig, "chat request: message " + std::to_string(i) +
                                                    " has role '" + m.role +
                                                    "' (system, user or assistant)");
    }
    if (m.images.empty()) {
      messages.push_back({{"role", m.role}, {"content", m.text}});
      continue;
    }
    json parts = json::array();
    if (!m.text.empty()) parts.push_back({{"type", "text"}, {"text", m.text}});
    for (const ChatImage& image : m.images) {
      parts.push_back(
          {{"type", "image_url"},
           {"image_url",
            {{"url", "data:" + image.mime + ";base64," + base64_encode(image.bytes)}}}});
    }
    messages.push_back({{"role", m.role}, {"content", parts}});
  }
  json body = {{"model", model},
               {"messages", messages},
               {"stream", false},
               {"temperature", r.temperature},
               {"max_tokens", r.max_tokens}};
  if (!r.stop.empty()) body["stop"] = r.stop;
  return body;
}

ChatReply OpenAiChatClient::parse_reply(const std::string& body, const std::string& url) {
  const auto bad = [&](const std::string& what) {
    return ChatError(ChatError::Kind::kMalformed,
                     "chat endpoint " + url + ": " + what + ": " + detail::excerpt(body));
  };
  const json j = json::parse(body, nullptr, false);
  if (j.is_discarded()) throw bad("the reply is not JSON");
  if (!j.is_object()) throw bad("the reply is not a JSON object");
  const auto choices = j.find("choices");
  if (choices == j.end() || !choices->is_array() || choices->empty()) {
    throw bad("the reply has no choices");
  }
  const json& choice = choices->front();
  const auto message = choice.is_object() ? choice.find("message") : choice.end();
  if (!choice.is_object() || message == choice.end() || !message->is_object()) {
    throw bad("choices[0] has no message");
  }
  const std::string* content = string_at(*message, "content");
  if (!content) throw bad("choices[0].message.content is not a string");
  ChatReply reply;
  reply.text = *content;
  if (const std::string* model = string_at(j, "model")) reply.model = *model;
  if (const std::string* finish = string_at(choice, "finish_reason")) reply.finish_reason = *finish;
  if (const auto usage = j.find("usage"); usage != j.end() && usage->is_object()) {
    reply.prompt_tokens = int_at(*usage, "prompt_tokens");
    reply.completion_tokens = int_at(*usage, "completion_tokens");
  }
  return reply;
}

namespace {

Attempt post_once(const std::string& origin, const std::string& path, const std::string& body,
                  const std::string& api_key, const ChatConfig& config) {
  httplib::Client client(origin);
  set_timeouts(client, config.timeout_s);
  httplib::Request req;
  req.method = "POST";
  req.path = path;
  req.set_header("Content-Type", "application/json");
  req.set_header("Accept", "application/json");
  if (!api_key.empty()) req.set_header("Authorization", "Bearer " + api_key);
  req.body = body;

  Attempt a;
  const auto start = Clock::now();
  // httplib's read timeout is per read; the deadline bounds a reply that trickles in.
  const auto deadline = start + std::chrono::duration_cast<Clock::duration>(
                                    std::chrono::duration<double>(config.timeout_s));
  req.content_receiver = [&](const char* data, std::size_t n, std::uint64_t, std::uint64_t) {
    if (a.body.size() + n > config.max_reply_bytes) {
      a.too_large = true;
      return false;
    }
    if (Clock::now() > deadline) {
      a.late = true;
      return false;
    }
    a.body.append(data, n);
    return true;
  };
  const httplib::Result res = client.send(req);
  a.elapsed_s = std::chrono::duration<double>(Clock::now() - start).count();
  if (!res) {
    a.failure = res.error();
    return a;
  }
  a.status = res->status;
  a.retry_after = res->get_header_value("Retry-After");
  return a;
}

//! The ChatError for a failed attempt (nullopt: it succeeded), and whether a retry may help.
std::optional<ChatError> failure_of(const Attempt& a, const std::string& url,
                                    const ChatConfig& config, bool& retryable) {
  retryable = false;
  if (a.too_large) {
    return ChatError(ChatError::Kind::kMalformed,
                     "chat endpoint " + url + ": the reply is longer than max_reply_bytes (" +
                         std::to_string(config.max_reply_bytes) + ")");
  }
  if (a.failure) {
    retryable = true;
    const httplib::Error e = *a.failure;
    const bool timed_out = a.late || e == httplib::Error::ConnectionTimeout ||
                           ((e == httplib::Error::Read || e == httplib::Error::Write) &&
                            a.elapsed_s >= kTimeoutFraction * config.timeout_s);
    if (timed_out) {
      return ChatError(ChatError::Kind::kTimeout, "chat endpoint " + url +
                                                      ": no complete reply within timeout_s " +
                                                      std::to_string(config.timeout_s) + " s");
    }
    return ChatError(ChatError::Kind::kConnection,
                     "chat endpoint " + url +
                         (e == httplib::Error::Connection
                              ? ": cannot connect"
                              : ": connection failed (" + httplib::to_string(e) + ")"));
  }
  if (a.status >= 200 && a.status < 300) return std::nullopt;
  // 429 (rate limit) and 5xx (overload, restart) pass; any other status would repeat.
  retryable = a.status == 429 || a.status >= 500;
  return ChatError(ChatError::Kind::kHttp,
                   "chat endpoint " + url + ": HTTP " + std::to_string(a.status) + ": " +
                       detail::server_message(a.body),
                   a.status);
}

}  // namespace

ChatReply OpenAiChatClient::complete(const ChatRequest& r) {
  // Invalid UTF-8 in a prompt (a tool echoing bytes) is replaced rather than refused.
  const std::string body =
      request_body(r, config_.model).dump(-1, ' ', false, json::error_handler_t::replace);
  for (int attempt = 0;; ++attempt) {
    const Attempt a = post_once(origin_, path_, body, api_key_, config_);
    bool retryable = false;
    const std::optional<ChatError> failure = failure_of(a, url_, config_, retryable);
    if (!failure) {
      ChatReply reply = parse_reply(a.body, url_);
      reply.attempts = attempt + 1;
      return reply;
    }
    if (!retryable || attempt >= config_.max_retries) {
      throw ChatError(failure->kind(), failure->what() + attempts_note(attempt + 1),
                      failure->http_status());
    }
    double wait_s = config_.backoff_s * std::pow(2.0, attempt);
    if (const std::optional<double> asked = retry_after_seconds(a.retry_after)) {
      wait_s = std::max(wait_s, *asked);
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(wait_s));
  }
}

}  // namespace pom::llm
