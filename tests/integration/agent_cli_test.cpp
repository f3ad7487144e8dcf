// pom_agent end to end: the real binary against a fake LLM endpoint and a fake tool server
// (both httplib servers in this test process, on ephemeral ports), configured by a YAML file
// in a temporary folder. Asserts what a user sees: the --json trace, the steps printed as text,
// and the exit codes (0 answered, 2 no endpoint configured, 1 the endpoint is down).

#include <gtest/gtest.h>
#include <httplib.h>

#include <chrono>
#include <fstream>
#include <functional>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "process.hpp"
#include "temp_dir.hpp"

namespace {

using nlohmann::json;

//! An HTTP server on 127.0.0.1 (ephemeral port) that the test fills with routes; it keeps
//! every request it saw.
class FakeServer {
 public:
  using Handler = std::function<void(const httplib::Request&, httplib::Response&)>;

  void get(const std::string& pattern, Handler h) { server_.Get(pattern, wrap(std::move(h))); }
  void post(const std::string& pattern, Handler h) { server_.Post(pattern, wrap(std::move(h))); }
  void start() {
    port_ = server_.bind_to_any_port("127.0.0.1");
    thread_ = std::thread([this] { server_.listen_after_bind(); });
    while (!server_.is_running()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ~FakeServer() {
    server_.stop();
    if (thread_.joinable()) thread_.join();
  }
  std::string url() const { return "http://127.0.0.1:" + std::to_string(port_); }
  int port() const { return port_; }
  std::vector<httplib::Request> requests() {
    std::lock_guard<std::mutex> lock(mutex_);
    return requests_;
  }

 private:
  httplib::Server::Handler wrap(Handler h) {
    return [this, h = std::move(h)](const httplib::Request& req, httplib::Response& res) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        requests_.push_back(req);
      }
      h(req, res);
    };
  }
  httplib::Server server_;
  int port_ = -1;
  std::thread thread_;
  std::mutex mutex_;
  std::vector<httplib::Request> requests_;
};

std::string completion(const std::string& text) {
  return json{
      {"model", "fake-gpt"},
      {"choices",
       {{{"message", {{"role", "assistant"}, {"content", text}}}, {"finish_reason", "stop"}}}},
      {"usage", {{"prompt_tokens", 900}, {"completion_tokens", 20}}}}
      .dump();
}

//! The tool server's contract (GET /v1/tools, POST /v1/tools/<name>), with a bearer token.
void serve_tools(FakeServer& tools, const std::string& token) {
  tools.get("/v1/tools", [token](const httplib::Request& req, httplib::Response& res) {
    if (req.get_header_value("Authorization") != "Bearer " + token) {
      res.status = 401;
      res.set_content(R"({"error":"a bearer token is required"})", "application/json");
      return;
    }
    const json catalog = {
        {"tools",
         {{{"name", "temporal_loc"},
           {"description", "frames matching a description; input: \"text\""},
           {"params", {{{"name", "text"}, {"type", "string"}}}}},
          {{"name", "frame_vqa"},
           {"description", "a question about one frame; input: (\"question\", frame_id)"},
           {"params",
            {{{"name", "question"}, {"type", "string"}},
             {{"name", "frame_id"}, {"type", "integer"}}}}}}},
        {"categories", {"blinds", "mug", "table"}},
        {"memory_version", 12}};
    res.set_content(catalog.dump(), "application/json");
  });
  tools.post("/v1/tools/temporal_loc", [](const httplib::Request&, httplib::Response& res) {
    res.set_content(json{{"tool", "temporal_loc"},
                         {"text", "The blinds appear in frames [190, 204]."},
                         {"result", {{"frames", {190, 204}}}},
                         {"memory_version", 12}}
                        .dump(),
                    "application/json");
  });
  tools.post("/v1/tools/frame_vqa", [](const httplib::Request& req, httplib::Response& res) {
    const json args = json::parse(req.body);
    if (args.at("frame_id") != 190) {
      res.status = 404;
      res.set_content(json{{"error", "frame " + args.at("frame_id").dump() + " is not in memory"},
                           {"tool", "frame_vqa"}}
                          .dump(),
                      "application/json");
      return;
    }
    res.set_content(json{{"tool", "frame_vqa"},
                         {"text", "The blinds are white."},
                         {"result", {{"answer", "white"}}},
                         {"memory_version", 12}}
                        .dump(),
                    "application/json");
  });
}

//! A model that replays `script` turn by turn.
void serve_llm(FakeServer& llm, std::vector<std::string> script) {
  auto turn = std::make_shared<std::size_t>(0);
  auto mutex = std::make_shared<std::mutex>();
  llm.post("/v1/chat/completions",
           [script, turn, mutex](const httplib::Request&, httplib::Response& res) {
             std::lock_guard<std::mutex> lock(*mutex);
             res.set_content(completion(script.at(std::min((*turn)++, script.size() - 1))),
                             "application/json");
           });
}

struct AgentRun {
  int code = -1;
  std::string out, err;
};

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

//! Runs pom_agent with `args`, stdout and stderr kept apart.
AgentRun run_agent(const pom::test::TempDir& dir, const std::vector<std::string>& args,
                   const pom::test::Process::Env& env = {}) {
  std::vector<std::string> sh = {"-c", "exec \"$0\" \"$@\" >\"$AGENT_OUT\" 2>\"$AGENT_ERR\"",
                                 pom::test::bin("pom_agent")};
  sh.insert(sh.end(), args.begin(), args.end());
  pom::test::Process::Env all = env;
  all["AGENT_OUT"] = dir / "out.txt";
  all["AGENT_ERR"] = dir / "err.txt";
  pom::test::Process p("/bin/sh", sh, dir / "sh.log", all);
  AgentRun r;
  const auto code = p.wait(std::chrono::seconds(60));
  r.code = code ? *code : p.stop(SIGKILL);
  r.out = read_file(dir / "out.txt");
  r.err = read_file(dir / "err.txt");
  return r;
}

std::string write_config(const pom::test::TempDir& dir, const std::string& yaml) {
  const std::string path = dir / "agent.yaml";
  std::ofstream(path) << yaml;
  return path;
}

const std::vector<std::string> kBlindsScript = {
    "I need the frames with blinds.\nAction: frame_localization\nAction Input: \"blinds\"",
    "Frame 190 shows them.\nAction: frame_VQA\nAction Input: (\"What is the color of the "
    "blinds?\", 190)",
    "**Thought**: I now know the final answer. **Final Answer**: The blinds are white.",
};

TEST(AgentCli, AnswersThroughTheToolServerAndPrintsTheJsonTrace) {
  FakeServer llm, tools;
  serve_llm(llm, kBlindsScript);
  serve_tools(tools, "s3cret");
  llm.start();
  tools.start();
  pom::test::TempDir dir("answers");
  const std::string config = write_config(
      dir, "llm:\n  base_url: " + llm.url() + "/v1\n  model: fake-gpt\n  api_key_env: ''\n" +
               "tool_server:\n  url: http://127.0.0.1:1\n  token_env: WRONG_VAR\n");

  const AgentRun r =
      run_agent(dir,
                {"ask", "What is the color of the blinds?", "--config", config, "--json", "--tools",
                 tools.url(), "--token-env", "AGENT_TEST_TOKEN"},
                {{"AGENT_TEST_TOKEN", "s3cret"}});
  ASSERT_EQ(r.code, 0) << r.err;
  const json trace = json::parse(r.out);
  EXPECT_EQ(trace.at("question"), "What is the color of the blinds?");
  EXPECT_EQ(trace.at("answer"), "The blinds are white.");
  EXPECT_EQ(trace.at("answered"), true);
  EXPECT_EQ(trace.at("iterations"), 3);
  EXPECT_EQ(trace.at("memory_version"), 12);
  EXPECT_EQ(trace.at("model"), "fake-gpt");
  EXPECT_EQ(trace.at("tool_server"), tools.url());
  const json& steps = trace.at("steps");
  ASSERT_EQ(steps.size(), 3u);
  EXPECT_EQ(steps[0].at("kind"), "tool_call");
  EXPECT_EQ(steps[0].at("action"), "frame_localization");
  EXPECT_EQ(steps[0].at("tool"), "temporal_loc");
  EXPECT_EQ(steps[0].at("args"), json({{"text", "blinds"}}));
  EXPECT_EQ(steps[0].at("observation"), "The blinds appear in frames [190, 204].");
  EXPECT_EQ(steps[1].at("tool"), "frame_vqa");
  EXPECT_EQ(steps[1].at("args"),
            json({{"question", "What is the color of the blinds?"}, {"frame_id", 190}}));
  EXPECT_EQ(steps[1].at("observation"), "The blinds are white.");
  EXPECT_EQ(steps[1].at("result"), json({{"answer", "white"}}));
  EXPECT_EQ(steps[2].at("kind"), "final_answer");
  EXPECT_EQ(steps[2].at("final_answer"), "The blinds are white.");

  // Three LLM turns; the first prompt lists the server's tools and categories.
  const std::vector<httplib::Request> turns = llm.requests();
  ASSERT_EQ(turns.size(), 3u);
  const json first = json::parse(turns[0].body);
  const std::string prompt = first.at("messages").at(0).at("content");
  EXPECT_NE(prompt.find("The categories are from [blinds, mug, table]."), std::string::npos);
  EXPECT_NE(prompt.find("temporal_loc: frames matching a description"), std::string::npos);
  EXPECT_EQ(first.at("stop"), json::array({"\nObservation:"}));
  EXPECT_FALSE(turns[0].has_header("Authorization"));  // api_key_env ''
  // The tool server saw the catalog request and two calls, each with the token.
  const std::vector<httplib::Request> calls = tools.requests();
  ASSERT_EQ(calls.size(), 3u);
  for (const httplib::Request& c : calls) {
    EXPECT_EQ(c.get_header_value("Authorization"), "Bearer s3cret") << c.path;
  }
  EXPECT_EQ(calls[1].path, "/v1/tools/temporal_loc");
  EXPECT_EQ(json::parse(calls[1].body), json({{"text", "blinds"}}));
}

TEST(AgentCli, PrintsEachStepAsText) {
  FakeServer llm, tools;
  serve_llm(llm, {"Thought: try frame 7\nAction: frame_vqa\nAction Input: (\"colour?\", 7)",
                  kBlindsScript[1], kBlindsScript[2]});
  serve_tools(tools, "t");
  llm.start();
  tools.start();
  pom::test::TempDir dir("text");
  const std::string config = write_config(dir, "llm:\n  base_url: " + llm.url() +
                                                   "/v1\ntool_server:\n  url: " + tools.url() +
                                                   "\n  token_env: AGENT_TEST_TOKEN\n");
  const AgentRun r = run_agent(dir, {"ask", "What colour are the blinds?", "--config", config},
                               {{"AGENT_TEST_TOKEN", "t"}});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("Question: What colour are the blinds?\n"), std::string::npos) << r.out;
  // A tool error reaches the model (and the user) as the observation.
  EXPECT_NE(r.out.find("Action: frame_vqa\nAction Input: (\"colour?\", 7)\n"
                       "Observation: Error: frame 7 is not in memory\n"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("Observation: The blinds are white.\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Final Answer: The blinds are white.\n"), std::string::npos) << r.out;
}

TEST(AgentCli, ExitsTwoWithoutAnEndpoint) {
  pom::test::TempDir dir("no_endpoint");
  const std::string config = write_config(dir, "llm:\n  model: gpt-4o\n");
  const AgentRun r = run_agent(dir, {"ask", "Where is the mug?", "--config", config});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(
      r.err.find("pom_agent: no LLM endpoint configured (set llm.base_url in " + config + ")"),
      std::string::npos)
      << r.err;
  EXPECT_EQ(run_agent(dir, {"ask", "Where is the mug?"}).code, 2);
}

TEST(AgentCli, RefusesBadFlagsAndKeys) {
  pom::test::TempDir dir("bad_flags");
  AgentRun r = run_agent(dir, {"ask", "Where is the mug?", "--max-iteration", "3"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("unknown option --max-iteration"), std::string::npos) << r.err;
  r = run_agent(dir, {"tell", "Where is the mug?"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("unknown command 'tell'"), std::string::npos) << r.err;
  const std::string config = write_config(dir, "llm:\n  base_url: http://x/v1\n  retries: 3\n");
  r = run_agent(dir, {"ask", "Where is the mug?", "--config", config});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("key 'llm.retries' is not a known key"), std::string::npos) << r.err;
}

TEST(AgentCli, FailsClearlyWhenTheEndpointIsDown) {
  int down_port = 0;
  {
    FakeServer gone;
    gone.start();
    down_port = gone.port();
  }  // nothing listens there any more
  FakeServer tools;
  serve_tools(tools, "t");
  tools.start();
  pom::test::TempDir dir("down");
  const std::string base = "http://127.0.0.1:" + std::to_string(down_port) + "/v1";
  const std::string config = write_config(
      dir, "llm:\n  base_url: " + base + "\n  max_retries: 1\n  backoff_s: 0.01\n" +
               "tool_server:\n  url: " + tools.url() + "\n  token_env: AGENT_TEST_TOKEN\n");
  const AgentRun r = run_agent(dir, {"ask", "Where is the mug?", "--config", config, "--json"},
                               {{"AGENT_TEST_TOKEN", "t"}});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("pom_agent: chat endpoint " + base + "/chat/completions: cannot connect"),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("gave up after 2 attempts"), std::string::npos) << r.err;
}

}  // namespace
