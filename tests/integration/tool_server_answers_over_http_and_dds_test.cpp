// pom_tool_server beside the node graph: after a lossless replay of the demo scene it serves the
// memory the owner holds over HTTP/JSON and pom/tool_request, with the same answers on both;
// hostile HTTP (malformed JSON, unknown tools and paths, huge bodies, a bad token, a slow
// client, 100 concurrent clients) gets clear 4xx and leaves it serving; and pom_agent's ReAct
// loop runs end to end against a scripted LLM endpoint and the real tool server.
#include <arpa/inet.h>
#include <dds/dds.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "convert.hpp"
#include "dds.hpp"
#include "graph_fixture.hpp"
#include "node.hpp"
// After Eigen (graph_fixture.hpp): <resolv.h>, which httplib includes, defines _res.
#include <httplib.h>

namespace pom::test {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

int domain_of_this_test() {
  return pom::test::domain_of_this_test({{"ServesTheOwnersMemoryOverHttp", 60},
                                         {"RefusesHostileRequestsAndKeepsServing", 61},
                                         {"AnswersOverDdsAsOverHttp", 62},
                                         {"TheAgentAnswersThroughItEndToEnd", 63}},
                                        64);
}
constexpr const char* kToken = "s3cret-token";

struct Served {
  TempDir dir{"tool_server"};
  std::unique_ptr<Graph> graph;
  Process server;
  int port = 0;
  std::uint64_t version = 0;
  int domain = domain_of_this_test();
  Served() {
    graph = std::make_unique<Graph>(domain, dir / "owner.db", dir.path.string());
    {
      Process replay = graph->replay();
      EXPECT_EQ(replay.wait(120s), 0) << read_file(dir / "replay.log");
    }
    version = StoreReader(graph->db).load().version;
    server.start(bin("pom_tool_server"),
                 {"--domain", std::to_string(domain), "--store", graph->db, "--port", "0",
                  "--port-file", dir / "port", "--token-env", "POM_TEST_TOKEN"},
                 dir / "tool_server.log", {{"POM_TEST_TOKEN", kToken}});
    port = read_port(dir / "port", 20s);
    EXPECT_GT(port, 0) << read_file(dir / "tool_server.log");
  }
  httplib::Client client() const {
    httplib::Client c("127.0.0.1", port);
    c.set_bearer_token_auth(kToken);
    c.set_read_timeout(10, 0);
    return c;
  }
  json post(const std::string& tool, const json& args, int* status = nullptr) const {
    auto c = client();
    auto r = c.Post(("/v1/tools/" + tool).c_str(), args.dump(), "application/json");
    if (!r) return {{"error", "no reply"}};
    if (status) *status = r->status;
    return json::parse(r->body);
  }
  // Until the server's memory is the owner's (bus + store).
  bool caught_up() const {
    const auto end = std::chrono::steady_clock::now() + 20s;
    while (std::chrono::steady_clock::now() < end) {
      auto c = client();
      auto r = c.Get("/v1/health");
      if (r && r->status == 200 && json::parse(r->body)["memory_version"] == version) return true;
      std::this_thread::sleep_for(50ms);
    }
    return false;
  }
};

Served& served() {
  static Served s;
  return s;
}

TEST(ToolServer, ServesTheOwnersMemoryOverHttp) {
  Served& s = served();
  ASSERT_TRUE(s.caught_up()) << read_file(s.dir / "tool_server.log");
  const MemorySnapshot memory = StoreReader(s.graph->db).load();
  const json mugs = s.post("list_objects", {{"category", "mug"}});
  int mug_count = 0;
  for (const ObjectEntry& e : memory.entries) mug_count += e.category == "mug";
  EXPECT_EQ(mugs["result"]["total"], mug_count) << mugs.dump();
  EXPECT_EQ(mugs["memory_version"], s.version);
  const json red = s.post("retrieve_objects_by_appearance", {{"text", "red mug"}});
  ASSERT_FALSE(red["result"]["objects"].empty()) << red.dump();
  EXPECT_EQ(red["result"]["objects"][0]["category"], "mug");
  const json count = s.post("query_db", {{"sql", "SELECT count(*) FROM Objects"}});
  EXPECT_EQ(count["result"]["rows"][0][0], std::to_string(memory.entries.size()));
  const json frames = s.post("temporal_loc", {{"text", "vase"}});
  EXPECT_EQ(frames["result"]["frames"].size(), 5u) << frames.dump();
  auto c = s.client();
  const auto tools = c.Get("/v1/tools");
  ASSERT_TRUE(tools);
  const json catalog = json::parse(tools->body);
  EXPECT_GE(catalog["tools"].size(), 13u);
  EXPECT_NE(std::find(catalog["categories"].begin(), catalog["categories"].end(), "vase"),
            catalog["categories"].end());
  // The server never wrote the store.
  EXPECT_EQ(StoreReader(s.graph->db).load().version, s.version);
}

TEST(ToolServer, RefusesHostileRequestsAndKeepsServing) {
  Served& s = served();
  ASSERT_TRUE(s.caught_up());
  auto c = s.client();
  auto status = [&](const char* method, const std::string& path, const std::string& body) {
    httplib::Result r = std::string(method) == "GET"
                            ? c.Get(path.c_str())
                            : c.Post(path.c_str(), body, "application/json");
    return r ? r->status : -1;
  };
  EXPECT_EQ(status("POST", "/v1/tools/query_db", "{not json"), 400);
  EXPECT_EQ(status("POST", "/v1/tools/no_such_tool", "{}"), 404);
  EXPECT_EQ(status("GET", "/v1/tools/query_db", ""), 405);
  EXPECT_EQ(status("GET", "/../../etc/passwd", ""), 404);
  EXPECT_EQ(status("POST", "/v1/tools/query_db", R"({"sql": "DELETE FROM Objects"})"), 400);
  EXPECT_EQ(status("POST", "/v1/tools/retrieve_objects_by_appearance", R"({"text": 5})"), 400);
  EXPECT_EQ(status("POST", "/v1/tools/query_db", std::string(3 << 20, 'x')), 413);
  {
    httplib::Client anonymous("127.0.0.1", s.port);
    auto r = anonymous.Get("/v1/health");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 401);
    httplib::Client wrong("127.0.0.1", s.port);
    wrong.set_bearer_token_auth("guess");
    EXPECT_EQ(wrong.Get("/v1/tools")->status, 401);
  }
  // A slow client that sends half a request and waits: it holds one worker until the read
  // timeout, the others keep answering.
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(std::uint16_t(s.port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  const char partial[] = "POST /v1/tools/query_db HTTP/1.1\r\nHost: x\r\nContent-Length: 100\r\n";
  ASSERT_GT(::send(fd, partial, sizeof partial - 1, 0), 0);
  // 100 concurrent clients.
  std::atomic<int> ok{0};
  std::mutex errors_mu;
  std::vector<std::string> errors;
  std::vector<std::thread> clients;
  for (int i = 0; i < 100; ++i) {
    clients.emplace_back([&, i] {
      auto cc = s.client();
      auto r =
          cc.Post("/v1/tools/list_objects", json{{"limit", 1 + i % 5}}.dump(), "application/json");
      if (r && r->status == 200) {
        ++ok;
      } else {
        std::lock_guard<std::mutex> lock(errors_mu);
        errors.push_back(r ? "status " + std::to_string(r->status) : httplib::to_string(r.error()));
      }
    });
  }
  for (std::thread& t : clients) t.join();
  EXPECT_EQ(ok.load(), 100) << (errors.empty() ? "" : errors.front());
  ::close(fd);
  EXPECT_TRUE(s.server.running());
  EXPECT_EQ(s.post("inventory", json::object())["text"], "You have nothing in your hand.");
}

TEST(ToolServer, AnswersOverDdsAsOverHttp) {
  Served& s = served();
  ASSERT_TRUE(s.caught_up());
  setenv("CYCLONEDDS_URI", "file://" POM_SOURCE_DIR "/config/dds.xml", 1);
  node::Participant p(s.domain);
  node::Topic treq(p, &pom_msgs_ToolRequest_desc, node::topics::kToolRequest,
                   node::QosProfile::kEvents);
  node::Topic trep(p, &pom_msgs_ToolReply_desc, node::topics::kToolReply,
                   node::QosProfile::kEvents);
  node::Writer<pom_msgs_ToolRequest> requests(p, treq);
  node::Reader<pom_msgs_ToolReply> replies(p, trep);
  ASSERT_TRUE(requests.wait_for_readers(1, 10s));
  std::this_thread::sleep_for(300ms);  // the reply writer matches our reader too
  auto ask = [&](const std::string& id, const std::string& tool, const std::string& args) {
    node::Msg<pom_msgs_ToolRequest> m(&pom_msgs_ToolRequest_desc);
    m->request_id = node::dup(id);
    m->client = node::dup("test");
    m->tool = node::dup(tool);
    m->args_json = node::dup(args);
    requests.write(*m);
  };
  ask("r1", "retrieve_objects_by_appearance", R"({"text": "red mug"})");
  ask("r2", "no_such_tool", "{}");
  ask("r3", "query_db", "{broken");
  std::map<std::string, std::tuple<int, std::string, std::string>> got;
  const auto end = std::chrono::steady_clock::now() + 10s;
  while (got.size() < 3 && std::chrono::steady_clock::now() < end) {
    replies.take([&](const pom_msgs_ToolReply& m, const dds_sample_info_t&) {
      got[node::str(m.request_id)] = {m.status, node::str(m.text), node::str(m.error)};
    });
    dds_sleepfor(DDS_MSECS(20));
  }
  ASSERT_EQ(got.size(), 3u);
  EXPECT_EQ(std::get<0>(got["r1"]), 200);
  EXPECT_EQ(std::get<1>(got["r1"]),
            s.post("retrieve_objects_by_appearance", {{"text", "red mug"}})["text"]);
  EXPECT_EQ(std::get<0>(got["r2"]), 404);
  EXPECT_EQ(std::get<0>(got["r3"]), 400);
  EXPECT_NE(std::get<2>(got["r3"]).find("not valid JSON"), std::string::npos);
}

// A chat-completions endpoint that plays the paper's agent: first it retrieves the mug by
// appearance, then answers from the observation it was given.
TEST(ToolServer, TheAgentAnswersThroughItEndToEnd) {
  Served& s = served();
  ASSERT_TRUE(s.caught_up());
  httplib::Server llm;
  std::atomic<int> turns{0};
  std::string second_prompt;
  std::mutex mu;
  llm.Post("/v1/chat/completions", [&](const httplib::Request& req, httplib::Response& res) {
    const json body = json::parse(req.body);
    const int turn = turns++;
    std::string text;
    if (turn == 0) {
      text =
          "Thought: I should find the mug by its appearance.\nAction: "
          "retrieve_objects_by_appearance\nAction Input: \"red mug\"";
    } else {
      std::lock_guard<std::mutex> lock(mu);
      second_prompt = body["messages"].back()["content"].get<std::string>();
      text = "Thought: I now know the final answer\nFinal Answer: There is one red mug.";
    }
    res.set_content(json{{"choices",
                          {{{"message", {{"role", "assistant"}, {"content", text}}},
                            {"finish_reason", "stop"}}}},
                         {"model", "scripted"}}
                        .dump(),
                    "application/json");
  });
  const int llm_port = llm.bind_to_any_port("127.0.0.1");
  std::thread llm_thread([&] { llm.listen_after_bind(); });
  const std::string config = s.dir / "agent.yaml";
  std::ofstream(config) << "llm:\n  base_url: http://127.0.0.1:" << llm_port
                        << "/v1\n  model: scripted\n  api_key_env: \"\"\ntool_server:\n  url: "
                           "http://127.0.0.1:"
                        << s.port << "\n  token_env: POM_TEST_TOKEN\n";
  Process agent(bin("pom_agent"), {"ask", "Is there a red mug?", "--config", config, "--json"},
                s.dir / "agent.log", {{"POM_TEST_TOKEN", kToken}});
  const int code = agent.wait(60s).value_or(-1);
  llm.stop();
  llm_thread.join();
  const std::string out = read_file(s.dir / "agent.log");
  ASSERT_EQ(code, 0) << out;
  const json trace = json::parse(out.substr(out.find('{')));
  EXPECT_EQ(trace["answer"], "There is one red mug.");
  ASSERT_EQ(trace["steps"].size(), 2u) << trace.dump(2);
  EXPECT_EQ(trace["steps"][0]["action"], "retrieve_objects_by_appearance");
  const std::string observation = trace["steps"][0]["observation"];
  EXPECT_EQ(observation.rfind("The objects that satisfy 'red mug' are ", 0), 0u) << observation;
  std::lock_guard<std::mutex> lock(mu);
  EXPECT_NE(second_prompt.find(observation), std::string::npos);
}

}  // namespace
}  // namespace pom::test
