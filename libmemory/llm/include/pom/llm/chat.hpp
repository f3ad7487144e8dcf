#pragma once
// What a chat model is to POM: a backend that completes a list of messages (text, optionally
// with images) into one reply. The agent loop (react.hpp) talks only to ChatBackend, so a test
// can script the model; OpenAiChatClient (openai_chat_client.hpp) is the HTTP implementation.

#include <stdexcept>
#include <string>
#include <vector>

namespace pom::llm {

//! One image of a message, sent as a data URL ("data:<mime>;base64,<bytes>").
struct ChatImage {
  std::string mime = "image/jpeg";  //!< MIME type of `bytes`
  std::string bytes;                //!< the encoded file (JPEG, PNG, ...), not base64
};

struct ChatMessage {
  std::string role;               //!< "system" | "user" | "assistant"
  std::string text;               //!< the message text
  std::vector<ChatImage> images;  //!< images after the text (user messages of a VLM)
};

struct ChatRequest {
  std::vector<ChatMessage> messages;
  double temperature = 0.0;       //!< 0: the paper's agent runs deterministic (Appendix F)
  int max_tokens = 1024;          //!< upper bound of the reply's length, in tokens
  std::vector<std::string> stop;  //!< stop sequences (the ReAct loop stops at "\nObservation:")
};

struct ChatReply {
  std::string text;           //!< the first choice's message content
  std::string model;          //!< the model the server says it used
  std::string finish_reason;  //!< "stop", "length", ... ("" when the server gives none)
  int prompt_tokens = 0;      //!< usage reported by the server (0 when it reports none)
  int completion_tokens = 0;
  int attempts = 1;  //!< HTTP requests it took (1 + the retries)
};

//! A chat request that failed. The message names the endpoint, the HTTP status and the server's
//! own error message when there was one.
class ChatError : public std::runtime_error {
 public:
  enum class Kind {
    kConnection,  //!< nothing answered (refused, reset, DNS, TLS)
    kTimeout,     //!< no complete reply within the configured time
    kHttp,        //!< an HTTP error status (http_status() says which)
    kMalformed,   //!< a 2xx reply that is not a chat completion (or is too large)
    kConfig,      //!< the client's configuration is unusable (no endpoint, bad URL)
  };
  ChatError(Kind kind, const std::string& message, int http_status = 0)
      : std::runtime_error(message), kind_(kind), http_status_(http_status) {}
  Kind kind() const { return kind_; }
  //! The HTTP status for kHttp (0 otherwise).
  int http_status() const { return http_status_; }

 private:
  Kind kind_;
  int http_status_;
};

//! The name of a kind ("connection", "timeout", "http", "malformed", "config").
const char* to_string(ChatError::Kind kind);

class ChatBackend {
 public:
  virtual ~ChatBackend() = default;
  //! What the backend is, for logs and traces ("openai http://host/v1 model gpt-4o").
  virtual const std::string& name() const = 0;
  //! The model's reply to `r`; throws ChatError.
  virtual ChatReply complete(const ChatRequest& r) = 0;
};

}  // namespace pom::llm
