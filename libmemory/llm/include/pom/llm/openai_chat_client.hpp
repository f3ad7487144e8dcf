#pragma once
// A client of the OpenAI chat-completions API (POST {base_url}/chat/completions, stream:false),
// which vLLM, llama.cpp's server, Ollama and the hosted APIs all speak. Connection errors,
// timeouts, 429 and 5xx are retried with exponential backoff (longer when the server sends
// Retry-After); other 4xx are not, because the same request would fail the same way.

#include <yaml-cpp/yaml.h>

#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>

#include "pom/llm/chat.hpp"
#include "pom/options/yaml_section.hpp"

namespace pom::llm {

struct ChatConfig {
  std::string base_url;  //!< e.g. "http://127.0.0.1:8000/v1" (POST {base_url}/chat/completions);
                         //!< "" = no endpoint. https only when httplib has OpenSSL.
  std::string model;     //!< the "model" field sent
  std::string api_key_env = "OPENAI_API_KEY";  //!< environment variable holding the bearer key
                                               //!< ("" or unset = no Authorization header)
  double timeout_s = 60;   //!< seconds for one request: connect, send and the whole reply
  int max_retries = 3;     //!< further attempts after a retryable failure
  double backoff_s = 0.5;  //!< wait before retry n (0-based) is backoff_s * 2^n seconds
  std::size_t max_reply_bytes = 4 << 20;  //!< a longer reply is refused (kMalformed): 4 MiB is
                                          //!< far above any chat completion of max_tokens
};

//! Reads the keys of ChatConfig (base_url, model, api_key_env, timeout_s, max_retries,
//! backoff_s, max_reply_bytes) from `section`; an unknown key, a value of the wrong type or out
//! of range is a pom::options::OptionError naming the dotted key.
void read_chat_config(pom::options::YamlSection& section, ChatConfig& out);
//! The same for the map `node` at dotted key `path` ("llm") of the file `source`.
void read_chat_config(const YAML::Node& node, const std::string& path, const std::string& source,
                      ChatConfig& out);

class OpenAiChatClient final : public ChatBackend {
 public:
  //! Throws ChatError (kConfig) when base_url is empty, not http(s)://host[:port][/path], or
  //! https without TLS support; reads the API key from the environment once, here.
  explicit OpenAiChatClient(ChatConfig config);

  const std::string& name() const override { return name_; }
  ChatReply complete(const ChatRequest& r) override;

  const ChatConfig& config() const { return config_; }
  //! Where requests go: {base_url}/chat/completions.
  const std::string& url() const { return url_; }

  //! The JSON body sent for `r`: model, messages (plain string content, or the content-array
  //! form with image_url parts when a message has images), stream false, temperature,
  //! max_tokens, stop (only when given).
  static nlohmann::json request_body(const ChatRequest& r, const std::string& model);
  //! The reply in a 2xx body; throws ChatError (kMalformed, with the first bytes of the body)
  //! when it is not JSON, has no choices or its content is not a string.
  static ChatReply parse_reply(const std::string& body, const std::string& url);

 private:
  ChatConfig config_;
  std::string origin_;  //!< scheme://host:port
  std::string path_;    //!< /v1/chat/completions
  std::string url_;
  std::string api_key_;
  std::string name_;
};

}  // namespace pom::llm
