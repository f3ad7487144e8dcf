#include "agent_cli.hpp"

#include <iostream>
#include <nlohmann/json.hpp>

#include "pom/llm/react.hpp"
#include "pom/options/option_set.hpp"

namespace pom::agent {

namespace {

using pom::options::OptionError;

void print_step(std::ostream& out, const pom::llm::ReactStep& s) {
  if (s.kind == pom::llm::StepKind::kInvalidFormat) {
    // Nothing parsed: show what the model wrote, then the feedback it gets.
    out << s.llm_output << "\n";
  } else {
    out << "Thought: " << s.thought << "\n";
  }
  if (s.kind == pom::llm::StepKind::kFinalAnswer) {
    out << "Final Answer: " << s.final_answer << "\n";
  } else {
    if (s.kind != pom::llm::StepKind::kInvalidFormat) {
      out << "Action: " << s.action << "\n"
          << "Action Input: " << s.action_input << "\n";
    }
    out << "Observation: " << s.observation << "\n";
  }
  out << std::flush;
}

}  // namespace

std::optional<int> parse_agent_options(int argc, char** argv, AgentOptions& o) {
  pom::options::OptionSet opts(
      "pom_agent",
      "Answers a question about the memory: an LLM (any OpenAI-compatible chat-completions\n"
      "endpoint, llm.base_url in --config) runs the ReAct loop of Embodied VideoAgent\n"
      "(Appendix F) over the tools of POM's tool server. Prints each Thought / Action /\n"
      "Action Input / Observation as it happens and the final answer; --json prints one JSON\n"
      "trace instead. Exit codes: 0 answered, 1 the LLM or tool server failed, 2 bad\n"
      "arguments or config, 3 no answer within --max-iterations.");
  std::string tools_url, token_env;
  opts.add_positional("command", o.command, "ask, or tool (one tool call without an LLM)")
      ->required();
  opts.add_positional("question", o.question, "ask: the question, in quotes; tool: its name");
  opts.add_positional("args", o.args, "tool: the named arguments as a JSON object");
  opts.add_cli_only("tools", tools_url,
                    "tool server URL (tool_server.url; default " + o.tool_server.url + ")")
      ->type_name("URL");
  opts.add_cli_only("token_env", token_env,
                    "environment variable with the tool server's bearer token "
                    "(tool_server.token_env; default " +
                        o.tool_server.token_env + ")")
      ->type_name("VAR");
  opts.add("max_iterations", o.max_iterations, "LLM turns before giving up (the paper's 100)",
           pom::options::Range::closed(1, 10000))
      ->type_name("N");
  opts.app().add_flag("--json", o.json, "print one JSON document with the trace");
  opts.config_file(o.config_path, [&o](pom::options::YamlSection& root) {
    pom::options::YamlSection llm = root.child("llm");
    pom::llm::read_chat_config(llm, o.llm);
    pom::options::YamlSection tool_server = root.child("tool_server");
    pom::llm::read_tool_server_config(tool_server, o.tool_server);
  });
  opts.plain_messages([](const std::string& arg) { return "unknown option " + arg; });
  opts.check([&] {
    if (o.command != "ask" && o.command != "tool") {
      throw OptionError("unknown command '" + o.command + "' (the commands are: ask, tool)");
    }
    if (o.command == "tool" && o.question.empty()) {
      throw OptionError(
          "tool needs a NAME (pom_agent tool list_objects '{\"category\": \"mug\"}')");
    }
    if (o.command == "ask" && o.question.find_first_not_of(" \t\r\n") == std::string::npos) {
      throw OptionError("ask needs a QUESTION (pom_agent ask \"Where is the mug?\")");
    }
    if (opts.given("tools")) o.tool_server.url = tools_url;
    if (opts.given("token_env")) o.tool_server.token_env = token_env;
  });
  return opts.parse(argc, argv);
}

int run_tool(const AgentOptions& o, std::ostream& out, std::ostream& err) {
  nlohmann::json args;
  try {
    args = nlohmann::json::parse(o.args);
  } catch (const nlohmann::json::exception& e) {
    err << "pom_agent: the arguments are not JSON: " << e.what() << "\n";
    return kUsage;
  }
  try {
    const pom::llm::ToolServerClient tools(o.tool_server);
    const pom::llm::ToolCallResult r = tools.call(o.question, args);
    if (o.json) {
      out << nlohmann::json{{"tool", o.question},
                            {"text", r.text},
                            {"result", r.result},
                            {"error", r.error}}
                 .dump(2)
          << "\n";
    } else {
      (r.error ? err : out) << (r.error ? "pom_agent: " : "") << r.text << "\n";
    }
    return r.error ? kFailed : kAnswered;
  } catch (const std::exception& e) {
    err << "pom_agent: " << e.what() << "\n";
    return kFailed;
  }
}

int run_agent(const AgentOptions& o, std::ostream& out, std::ostream& err) {
  if (o.command == "tool") return run_tool(o, out, err);
  if (o.llm.base_url.empty()) {
    err << "pom_agent: no LLM endpoint configured (set llm.base_url in "
        << (o.config_path.empty() ? "a YAML file given with --config" : o.config_path) << ")\n";
    return kUsage;
  }
  std::optional<pom::llm::OpenAiChatClient> chat;
  std::optional<pom::llm::ToolServerClient> tools;
  try {
    chat.emplace(o.llm);
    tools.emplace(o.tool_server);
  } catch (const std::exception& e) {
    err << "pom_agent: " << e.what() << "\n";
    return kUsage;
  }
  try {
    const pom::llm::ToolCatalog catalog = tools->list_tools();
    pom::llm::ReactConfig react;
    react.max_iterations = o.max_iterations;
    const pom::llm::ReactAgent agent(
        *chat, catalog.tools, catalog.categories,
        [&tools](const std::string& tool, const nlohmann::json& args) {
          return tools->call(tool, args);
        },
        react);
    if (!o.json) out << "Question: " << o.question << "\n" << std::flush;
    pom::llm::ReactAgent::StepCallback on_step;
    if (!o.json) on_step = [&out](const pom::llm::ReactStep& s) { print_step(out, s); };
    const pom::llm::ReactResult result = agent.run(o.question, on_step);
    if (o.json) {
      nlohmann::json trace = pom::llm::to_json(result);
      trace["llm"] = chat->name();
      trace["model"] = o.llm.model;
      trace["tool_server"] = tools->url();
      trace["memory_version"] = catalog.memory_version;
      out << trace.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
    }
    if (!result.answered) {
      err << "pom_agent: " << result.answer << " without a final answer\n";
      return kNoAnswer;
    }
    return kAnswered;
  } catch (const std::exception& e) {
    err << "pom_agent: " << e.what() << "\n";
    return kFailed;
  }
}

}  // namespace pom::agent
