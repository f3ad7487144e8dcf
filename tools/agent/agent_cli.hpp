#pragma once
// pom_agent's command line and run, apart from main() so that tests can check them:
//   pom_agent ask "QUESTION" [--tools URL] [--token-env VAR] [--config agent.yaml] [--json]
//             [--max-iterations N]
//   pom_agent tool NAME ['{"arg": value}'] [--tools URL] [--json]   one tool call, no LLM
// The YAML has llm: {base_url, model, api_key_env, timeout_s, max_retries, backoff_s,
// max_reply_bytes}, tool_server: {url, token_env, timeout_s} and max_iterations; flags win.

#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include "pom/llm/openai_chat_client.hpp"
#include "pom/llm/tool_client.hpp"

namespace pom::agent {

//! Exit codes (docs/agent.md, "Exit codes").
enum ExitCode : int {
  kAnswered = 0,  //!< the agent wrote a final answer
  kFailed = 1,    //!< the LLM endpoint or the tool server failed
  kUsage = 2,     //!< bad flags or config, no LLM endpoint configured
  kNoAnswer = 3,  //!< the iteration cap was reached without a final answer
};

struct AgentOptions {
  std::string command;       //!< "ask" or "tool"
  std::string question;      //!< ask: the question; tool: the tool's name
  std::string args = "{}";   //!< tool: the named arguments as a JSON object
  std::string config_path;   //!< --config ("" when none)
  bool json = false;         //!< one JSON trace on stdout instead of the steps as text
  int max_iterations = 100;  //!< the paper's agent limit (Appendix F)
  pom::llm::ChatConfig llm;
  pom::llm::ToolServerConfig tool_server;
};

//! Parses the command line and the config file: nullopt to run, else the exit code (0 after
//! --help, 2 after a bad flag or key, with the message on stderr).
std::optional<int> parse_agent_options(int argc, char** argv, AgentOptions& out);

//! `tool`: calls one tool and prints its text (or, with --json, the whole reply); 0 on success,
//! 1 when the tool refused the call or the server failed.
int run_tool(const AgentOptions& options, std::ostream& out, std::ostream& err);

//! Asks the question: prints each step to `out` as it happens (or the JSON trace at the end),
//! errors to `err`; returns an ExitCode.
int run_agent(const AgentOptions& options, std::ostream& out, std::ostream& err);

}  // namespace pom::agent
