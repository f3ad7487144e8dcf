// OpenAiChatClient against a local httplib server that checks the request and replays the
// reply shapes of real endpoints: success, 500 then success, 429 with Retry-After, 400 with an
// OpenAI error body, a reply later than the timeout, malformed bodies, a refused connection.

#include <gtest/gtest.h>
#include <httplib.h>
#include <stdlib.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "pom/llm/base64.hpp"
#include "pom/llm/openai_chat_client.hpp"

namespace {

using nlohmann::json;
using pom::llm::ChatConfig;
using pom::llm::ChatError;
using pom::llm::ChatRequest;
using pom::llm::OpenAiChatClient;
using Clock = std::chrono::steady_clock;

//! A chat endpoint on 127.0.0.1 (ephemeral port) whose handler the test sets; it counts and
//! keeps the requests it saw.
class FakeEndpoint {
 public:
  using Handler = std::function<void(int n, const httplib::Request&, httplib::Response&)>;

  explicit FakeEndpoint(Handler handler) : handler_(std::move(handler)) {
    server_.Post(".*", [this](const httplib::Request& req, httplib::Response& res) {
      int n = 0;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        requests_.push_back(req);
        n = int(requests_.size());
      }
      handler_(n, req, res);
    });
    port_ = server_.bind_to_any_port("127.0.0.1");
    thread_ = std::thread([this] { server_.listen_after_bind(); });
    while (!server_.is_running()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ~FakeEndpoint() {
    release();
    server_.stop();
    thread_.join();
  }

  std::string base_url() const { return "http://127.0.0.1:" + std::to_string(port_) + "/v1"; }
  int port() const { return port_; }
  int count() {
    std::lock_guard<std::mutex> lock(mutex_);
    return int(requests_.size());
  }
  httplib::Request request(int i) {
    std::lock_guard<std::mutex> lock(mutex_);
    return requests_.at(std::size_t(i));
  }
  //! For a handler that stalls: waits until release() (teardown) or `limit`.
  void stall(std::chrono::milliseconds limit) {
    std::unique_lock<std::mutex> lock(mutex_);
    released_cv_.wait_for(lock, limit, [this] { return released_; });
  }
  void release() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      released_ = true;
    }
    released_cv_.notify_all();
  }

 private:
  Handler handler_;
  httplib::Server server_;
  int port_ = -1;
  std::thread thread_;
  std::mutex mutex_;
  std::vector<httplib::Request> requests_;
  std::condition_variable released_cv_;
  bool released_ = false;
};

std::string completion(const std::string& text) {
  return json{{"id", "chatcmpl-1"},
              {"object", "chat.completion"},
              {"model", "gpt-4o-2024-08-06"},
              {"choices",
               {{{"index", 0},
                 {"message", {{"role", "assistant"}, {"content", text}}},
                 {"finish_reason", "stop"}}}},
              {"usage", {{"prompt_tokens", 812}, {"completion_tokens", 23}, {"total_tokens", 835}}}}
      .dump();
}

ChatConfig config_for(const FakeEndpoint& server) {
  ChatConfig c;
  c.base_url = server.base_url();
  c.model = "gpt-4o";
  c.api_key_env = "POM_CHAT_TEST_KEY";
  c.timeout_s = 5;
  c.max_retries = 3;
  c.backoff_s = 0.01;  // the tests measure retries, not patience
  return c;
}

ChatRequest question() {
  ChatRequest r;
  r.messages.push_back({"user", "What is on the table?", {}});
  return r;
}

double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

TEST(Base64, MatchesRfc4648Vectors) {
  EXPECT_EQ(pom::llm::base64_encode(""), "");
  EXPECT_EQ(pom::llm::base64_encode("f"), "Zg==");
  EXPECT_EQ(pom::llm::base64_encode("fo"), "Zm8=");
  EXPECT_EQ(pom::llm::base64_encode("foo"), "Zm9v");
  EXPECT_EQ(pom::llm::base64_encode("foobar"), "Zm9vYmFy");
  EXPECT_EQ(pom::llm::base64_encode(std::string("POM\0\xff\xd8 image", 12)), "UE9NAP/YIGltYWdl");
}

TEST(OpenAiChatClient, SendsTheOpenAiRequestFormatAndReadsTheReply) {
  ::setenv("POM_CHAT_TEST_KEY", "sk-test-123", 1);
  FakeEndpoint server([](int, const httplib::Request&, httplib::Response& res) {
    res.set_content(completion("Thought: I should look."), "application/json");
  });
  OpenAiChatClient client(config_for(server));
  ::unsetenv("POM_CHAT_TEST_KEY");

  ChatRequest r;
  r.messages.push_back({"system", "You answer questions about a scene.", {}});
  r.messages.push_back({"user",
                        "What colour is this mug?",
                        {{"image/jpeg", std::string("POM\0\xff\xd8 image", 12)}}});
  r.temperature = 0.0;
  r.max_tokens = 256;
  r.stop = {"\nObservation:"};
  const pom::llm::ChatReply reply = client.complete(r);

  EXPECT_EQ(reply.text, "Thought: I should look.");
  EXPECT_EQ(reply.model, "gpt-4o-2024-08-06");
  EXPECT_EQ(reply.finish_reason, "stop");
  EXPECT_EQ(reply.prompt_tokens, 812);
  EXPECT_EQ(reply.completion_tokens, 23);
  EXPECT_EQ(reply.attempts, 1);

  ASSERT_EQ(server.count(), 1);
  const httplib::Request req = server.request(0);
  EXPECT_EQ(req.method, "POST");
  EXPECT_EQ(req.path, "/v1/chat/completions");
  EXPECT_EQ(req.get_header_value("Authorization"), "Bearer sk-test-123");
  EXPECT_EQ(req.get_header_value("Content-Type"), "application/json");
  const json body = json::parse(req.body);
  EXPECT_EQ(body.at("model"), "gpt-4o");
  EXPECT_EQ(body.at("stream"), false);
  EXPECT_EQ(body.at("temperature"), 0.0);
  EXPECT_EQ(body.at("max_tokens"), 256);
  EXPECT_EQ(body.at("stop"), json::array({"\nObservation:"}));
  ASSERT_EQ(body.at("messages").size(), 2u);
  // A text-only message is a plain string; one with images the content-array form.
  EXPECT_EQ(body["messages"][0],
            json({{"role", "system"}, {"content", "You answer questions about a scene."}}));
  const json& content = body["messages"][1].at("content");
  ASSERT_TRUE(content.is_array());
  ASSERT_EQ(content.size(), 2u);
  EXPECT_EQ(content[0], json({{"type", "text"}, {"text", "What colour is this mug?"}}));
  EXPECT_EQ(content[1].at("type"), "image_url");
  EXPECT_EQ(content[1].at("image_url").at("url"), "data:image/jpeg;base64,UE9NAP/YIGltYWdl");
}

TEST(OpenAiChatClient, SendsNoAuthorizationWithoutTheKeyVariable) {
  ::unsetenv("POM_CHAT_TEST_KEY");
  FakeEndpoint server([](int, const httplib::Request&, httplib::Response& res) {
    res.set_content(completion("ok"), "application/json");
  });
  OpenAiChatClient client(config_for(server));
  client.complete(question());
  ASSERT_EQ(server.count(), 1);
  EXPECT_FALSE(server.request(0).has_header("Authorization"));
  EXPECT_FALSE(json::parse(server.request(0).body).contains("stop"));
}

TEST(OpenAiChatClient, RetriesAfterA500) {
  FakeEndpoint server([](int n, const httplib::Request&, httplib::Response& res) {
    if (n == 1) {
      res.status = 500;
      res.set_content(R"({"error":{"message":"The server had an error","type":"server_error"}})",
                      "application/json");
      return;
    }
    res.set_content(completion("second time lucky"), "application/json");
  });
  OpenAiChatClient client(config_for(server));
  const pom::llm::ChatReply reply = client.complete(question());
  EXPECT_EQ(reply.text, "second time lucky");
  EXPECT_EQ(reply.attempts, 2);
  EXPECT_EQ(server.count(), 2);
}

TEST(OpenAiChatClient, WaitsForRetryAfterOn429) {
  FakeEndpoint server([](int n, const httplib::Request&, httplib::Response& res) {
    if (n == 1) {
      res.status = 429;
      res.set_header("Retry-After", "1");
      res.set_content(R"({"error":{"message":"Rate limit reached","type":"requests"}})",
                      "application/json");
      return;
    }
    res.set_content(completion("after the wait"), "application/json");
  });
  OpenAiChatClient client(config_for(server));
  const auto t = Clock::now();
  EXPECT_EQ(client.complete(question()).text, "after the wait");
  // backoff_s is 0.01 s: only Retry-After explains a wait of a second.
  EXPECT_GE(seconds_since(t), 0.95);
  EXPECT_EQ(server.count(), 2);
}

TEST(OpenAiChatClient, DoesNotRetryA400AndSurfacesTheServerMessage) {
  FakeEndpoint server([](int, const httplib::Request&, httplib::Response& res) {
    res.status = 400;
    res.set_content(
        R"({"error":{"message":"Invalid value for 'temperature': must be <= 2.","type":"invalid_request_error","param":"temperature","code":null}})",
        "application/json");
  });
  OpenAiChatClient client(config_for(server));
  try {
    client.complete(question());
    FAIL() << "no error";
  } catch (const ChatError& e) {
    EXPECT_EQ(e.kind(), ChatError::Kind::kHttp);
    EXPECT_EQ(e.http_status(), 400);
    const std::string what = e.what();
    EXPECT_NE(what.find(server.base_url() + "/chat/completions"), std::string::npos) << what;
    EXPECT_NE(what.find("HTTP 400"), std::string::npos) << what;
    EXPECT_NE(what.find("Invalid value for 'temperature': must be <= 2."), std::string::npos)
        << what;
  }
  EXPECT_EQ(server.count(), 1);
}

TEST(OpenAiChatClient, GivesUpAfterMaxRetriesOn503) {
  FakeEndpoint server([](int, const httplib::Request&, httplib::Response& res) {
    res.status = 503;
    res.set_content("Service Unavailable", "text/plain");
  });
  ChatConfig c = config_for(server);
  c.max_retries = 2;
  OpenAiChatClient client(c);
  try {
    client.complete(question());
    FAIL() << "no error";
  } catch (const ChatError& e) {
    EXPECT_EQ(e.kind(), ChatError::Kind::kHttp);
    EXPECT_EQ(e.http_status(), 503);
    EXPECT_NE(std::string(e.what()).find("Service Unavailable"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("gave up after 3 attempts"), std::string::npos)
        << e.what();
  }
  EXPECT_EQ(server.count(), 3);
}

TEST(OpenAiChatClient, TimesOutOnALateReplyWithinTheConfiguredTime) {
  FakeEndpoint* self = nullptr;
  FakeEndpoint server([&self](int, const httplib::Request&, httplib::Response& res) {
    self->stall(std::chrono::seconds(3));  // far past the client's timeout
    res.set_content(completion("too late"), "application/json");
  });
  self = &server;
  ChatConfig c = config_for(server);
  c.timeout_s = 0.3;
  c.max_retries = 1;
  OpenAiChatClient client(c);
  const auto t = Clock::now();
  try {
    client.complete(question());
    FAIL() << "no error";
  } catch (const ChatError& e) {
    EXPECT_EQ(e.kind(), ChatError::Kind::kTimeout) << e.what();
    EXPECT_NE(std::string(e.what()).find("timeout_s"), std::string::npos) << e.what();
  }
  const double elapsed = seconds_since(t);
  // Two attempts of 0.3 s and one backoff of 0.01 s; 1 s of slack for a loaded machine (the
  // server stalls 3 s, so a client without the timeout would take far longer).
  EXPECT_GE(elapsed, 0.55);
  EXPECT_LE(elapsed, 2 * 0.3 + 0.01 + 1.0);
  EXPECT_EQ(server.count(), 2);
}

TEST(OpenAiChatClient, RefusesABodyThatIsNotJson) {
  FakeEndpoint server([](int, const httplib::Request&, httplib::Response& res) {
    res.set_content("<html><body>502 Bad Gateway</body></html>", "text/html");
  });
  OpenAiChatClient client(config_for(server));
  try {
    client.complete(question());
    FAIL() << "no error";
  } catch (const ChatError& e) {
    EXPECT_EQ(e.kind(), ChatError::Kind::kMalformed);
    EXPECT_NE(std::string(e.what()).find("not JSON"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("<html><body>502 Bad Gateway"), std::string::npos)
        << e.what();
  }
  EXPECT_EQ(server.count(), 1);  // a malformed reply would be malformed again
}

TEST(OpenAiChatClient, RefusesAReplyWithoutChoices) {
  FakeEndpoint server([](int n, const httplib::Request&, httplib::Response& res) {
    res.set_content(n == 1 ? R"({"id":"chatcmpl-2","object":"chat.completion","choices":[]})"
                           : R"({"choices":[{"message":{"role":"assistant","content":null}}]})",
                    "application/json");
  });
  OpenAiChatClient client(config_for(server));
  try {
    client.complete(question());
    FAIL() << "no error";
  } catch (const ChatError& e) {
    EXPECT_EQ(e.kind(), ChatError::Kind::kMalformed);
    EXPECT_NE(std::string(e.what()).find("no choices"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("chatcmpl-2"), std::string::npos) << e.what();
  }
  try {
    client.complete(question());
    FAIL() << "no error";
  } catch (const ChatError& e) {
    EXPECT_EQ(e.kind(), ChatError::Kind::kMalformed);
    EXPECT_NE(std::string(e.what()).find("content is not a string"), std::string::npos) << e.what();
  }
  EXPECT_EQ(server.count(), 2);
}

TEST(OpenAiChatClient, RefusesAReplyLongerThanMaxReplyBytes) {
  FakeEndpoint server([](int, const httplib::Request&, httplib::Response& res) {
    res.set_content(completion(std::string(4096, 'x')), "application/json");
  });
  ChatConfig c = config_for(server);
  c.max_reply_bytes = 1024;
  OpenAiChatClient client(c);
  try {
    client.complete(question());
    FAIL() << "no error";
  } catch (const ChatError& e) {
    EXPECT_EQ(e.kind(), ChatError::Kind::kMalformed);
    EXPECT_NE(std::string(e.what()).find("max_reply_bytes"), std::string::npos) << e.what();
  }
  EXPECT_EQ(server.count(), 1);
}

TEST(OpenAiChatClient, ReportsARefusedConnection) {
  int port = 0;
  {
    FakeEndpoint gone([](int, const httplib::Request&, httplib::Response&) {});
    port = gone.port();
  }  // nothing listens on the port any more
  ChatConfig c;
  c.base_url = "http://127.0.0.1:" + std::to_string(port) + "/v1";
  c.max_retries = 2;
  c.backoff_s = 0.01;
  OpenAiChatClient client(c);
  try {
    client.complete(question());
    FAIL() << "no error";
  } catch (const ChatError& e) {
    EXPECT_EQ(e.kind(), ChatError::Kind::kConnection);
    EXPECT_NE(std::string(e.what()).find("cannot connect"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(c.base_url), std::string::npos) << e.what();
  }
}

TEST(OpenAiChatClient, RefusesAnUnusableConfiguration) {
  for (const std::string url : {"", "ftp://host/v1", "http:///v1", "127.0.0.1:8000/v1"}) {
    ChatConfig c;
    c.base_url = url;
    try {
      OpenAiChatClient client(c);
      ADD_FAILURE() << "accepted '" << url << "'";
    } catch (const ChatError& e) {
      EXPECT_EQ(e.kind(), ChatError::Kind::kConfig) << url;
    }
  }
  ChatConfig c;
  c.base_url = "http://127.0.0.1:8000/v1/";
  EXPECT_EQ(OpenAiChatClient(c).url(), "http://127.0.0.1:8000/v1/chat/completions");
}

TEST(ReadChatConfig, ReadsEveryKeyAndNamesABadOne) {
  const YAML::Node node = YAML::Load(
      "base_url: http://127.0.0.1:8000/v1\nmodel: qwen2.5-vl\napi_key_env: MY_KEY\n"
      "timeout_s: 12.5\nmax_retries: 1\nbackoff_s: 0.25\nmax_reply_bytes: 65536\n");
  ChatConfig c;
  pom::llm::read_chat_config(node, "llm", "agent.yaml", c);
  EXPECT_EQ(c.base_url, "http://127.0.0.1:8000/v1");
  EXPECT_EQ(c.model, "qwen2.5-vl");
  EXPECT_EQ(c.api_key_env, "MY_KEY");
  EXPECT_DOUBLE_EQ(c.timeout_s, 12.5);
  EXPECT_EQ(c.max_retries, 1);
  EXPECT_DOUBLE_EQ(c.backoff_s, 0.25);
  EXPECT_EQ(c.max_reply_bytes, 65536u);

  const auto error_of = [](const std::string& yaml) {
    ChatConfig out;
    try {
      pom::llm::read_chat_config(YAML::Load(yaml), "llm", "agent.yaml", out);
    } catch (const pom::options::OptionError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(error_of("modle: x\n"), "config agent.yaml: key 'llm.modle' is not a known key");
  EXPECT_EQ(error_of("timeout_s: soon\n"),
            "config agent.yaml: key 'llm.timeout_s' must be a number in (0, 3600], got soon");
  EXPECT_EQ(error_of("timeout_s: 0\n"),
            "config agent.yaml: key 'llm.timeout_s' must be a number in (0, 3600], got 0");
  EXPECT_EQ(error_of("max_retries: -1\n"),
            "config agent.yaml: key 'llm.max_retries' must be an integer in [0, 100], got -1");
  EXPECT_EQ(error_of("backoff_s: .nan\n"),
            "config agent.yaml: key 'llm.backoff_s' must be a number in [0, 600], got .nan");
  EXPECT_EQ(error_of("max_reply_bytes: 0\n"),
            "config agent.yaml: key 'llm.max_reply_bytes' must be an integer in [1, 1073741824], "
            "got 0");
}

}  // namespace
