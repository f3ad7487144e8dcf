#pragma once
// The ReAct agent of Embodied VideoAgent (Appendix F): the LLM sees the paper's perception
// prompt with the tool list and the memory's categories, answers with Thought / Action /
// Action Input, the tool's answer is appended as the Observation, and this repeats until it
// writes "Final Answer:" (at most 100 times, the paper's agent limit). The pieces are separate
// so that each can be tested: the prompt, the parser of one turn, the parser of an Action
// Input, the binding of positional arguments to a tool's named parameters, and the loop, which
// takes any ChatBackend and a callback that calls the tools.

#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "pom/llm/chat.hpp"

namespace pom::llm {

//! One named parameter of a tool, as the tool server lists it.
struct ToolParam {
  std::string name;
  std::string type = "string";                  //!< "string" | "integer" | "number" | "boolean"
  std::optional<nlohmann::json> default_value;  //!< none: the argument is required
};

struct ToolSpec {
  std::string name;         //!< POM's name (temporal_loc, frame_vqa, ...)
  std::string description;  //!< one line the LLM reads in {tools}
  std::vector<ToolParam> params;
};

//! The paper's perception prompt (Appendix F), verbatim; build_prompt() fills its placeholders
//! {categories_list}, {tools}, {tool_names}, {input} and {agent_scratchpad}. Its text names the
//! paper's tools (frame_localization, query_database, frame_VQA); find_tool() accepts them.
extern const char* const kPerceptionPrompt;

//! The prompt for `question`: {tools} as "name: description" lines, {tool_names} as POM's names
//! separated by ", ", {categories_list} as "[a, b, c]", and the scratchpad of the steps so far.
std::string build_prompt(const std::string& question, const std::vector<ToolSpec>& tools,
                         const std::vector<std::string>& categories,
                         const std::string& scratchpad = "");

//! The tool `name` refers to: POM's name, the paper's name (frame_localization = temporal_loc,
//! query_database = query_db, frame_VQA = frame_vqa, object_VQA = object_vqa), either in any
//! letter case; nullptr when none of `tools` matches.
const ToolSpec* find_tool(const std::vector<ToolSpec>& tools, const std::string& name);

//! An LLM turn that follows neither the action nor the final-answer format. what() is the
//! observation fed back to the model, in LangChain's words ("Invalid Format: Missing
//! 'Action:' after 'Thought:'").
class FormatError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

//! One LLM turn, parsed.
struct ParsedTurn {
  std::string thought;                      //!< the reasoning before the action / answer
  std::string action;                       //!< the tool as written ("" for a final answer)
  std::string action_input;                 //!< the raw Action Input text, trimmed
  std::optional<std::string> final_answer;  //!< set when the turn answers
  std::string log;  //!< the turn as kept in the scratchpad (a hallucinated Observation cut)
};

//! Parses one turn. Tolerates bold markers ("**Thought**:", "**Final Answer:**"), extra
//! whitespace and an "Observation:" the model wrote itself (it and everything after it are
//! dropped: only the tool writes observations). When a turn has both an action and a final
//! answer, the one written first counts. Throws FormatError.
ParsedTurn parse_turn(const std::string& llm_output);

//! The positional arguments of an Action Input: a double-quoted string, a bare string, a
//! number, or a bracketed tuple `("What is the color?", 16)`; strings lose their quotes (as the
//! paper's code strips them), numbers become JSON numbers, a list inside a tuple a JSON array.
//! "" gives no argument.
std::vector<nlohmann::json> parse_action_input(std::string_view input);

//! An Action Input that does not fit the tool's parameters; what() is the observation
//! ("Invalid input for retrieve_objects_by_appearance: expected (text, k) ...").
class InvalidInput : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

//! Maps positional `args` to `tool`'s named parameters in order; missing trailing arguments
//! take their default. A number is accepted as text for a string parameter and a numeric
//! string as a number (the model quotes both ways). Throws InvalidInput for too many
//! arguments, a missing required one, or a value of the wrong type.
nlohmann::json bind_arguments(const ToolSpec& tool, const std::vector<nlohmann::json>& args);

//! What a tool call gave.
struct ToolCallResult {
  std::string text;       //!< the observation text (the paper's format), or the error message
  nlohmann::json result;  //!< the structured result (null when none)
  bool error = false;     //!< the tool refused the call: the observation is "Error: <text>"
};

//! Calls tool `tool` (POM's name) with named `args`. It returns tool errors as values; what it
//! throws (the tool server is unreachable) ends the loop.
using ToolCaller =
    std::function<ToolCallResult(const std::string& tool, const nlohmann::json& args)>;

struct ReactConfig {
  int max_iterations = 100;  //!< the paper's agent limit (Appendix F)
  double temperature = 0.0;  //!< deterministic, as in the paper
  int max_tokens = 1024;     //!< per turn: a thought and an action are far shorter
  std::vector<std::string> stop = {"\nObservation:"};  //!< the model must not write observations
};

enum class StepKind {
  kToolCall,       //!< a tool answered
  kToolError,      //!< a tool refused the call (observation "Error: ...")
  kFinalAnswer,    //!< the turn answered the question
  kInvalidFormat,  //!< the turn did not parse (observation "Invalid Format: ...")
  kUnknownTool,    //!< the action names no tool
  kInvalidInput,   //!< the Action Input does not fit the tool's parameters
};
//! "tool_call", "tool_error", "final_answer", "invalid_format", "unknown_tool", "invalid_input".
const char* to_string(StepKind kind);

//! One iteration of the loop: one LLM turn and what followed it.
struct ReactStep {
  int iteration = 0;  //!< 1-based
  StepKind kind = StepKind::kToolCall;
  std::string llm_output;    //!< the model's text as received
  std::string thought;       //!< "" when the turn did not parse
  std::string action;        //!< the tool as the model wrote it
  std::string tool;          //!< the tool called (POM's name; "" when none)
  std::string action_input;  //!< the raw Action Input
  nlohmann::json args;       //!< the named arguments sent (null when no call)
  std::string observation;   //!< what the model saw next ("" for the final answer)
  std::string final_answer;  //!< for kFinalAnswer
  nlohmann::json result;     //!< the tool's structured result (null when none)
  double llm_latency_s = 0;  //!< the chat request, retries included
  double tool_latency_s = 0;
  int prompt_tokens = 0;
  int completion_tokens = 0;
};

struct ReactResult {
  std::string question;
  std::string answer;     //!< the final answer, or "stopped after N iterations"
  bool answered = false;  //!< false when the iteration cap was reached
  int iterations = 0;
  int invalid_formats = 0;  //!< turns that did not parse
  int unknown_tools = 0;
  int invalid_inputs = 0;
  int tool_errors = 0;
  double llm_seconds = 0;  //!< sums of the step latencies
  double tool_seconds = 0;
  std::vector<ReactStep> steps;
};

//! The trace as one JSON document (docs/agent.md, "Trace").
nlohmann::json to_json(const ReactResult& result);
nlohmann::json to_json(const ReactStep& step);

class ReactAgent {
 public:
  //! Called after each step, as it happens.
  using StepCallback = std::function<void(const ReactStep&)>;

  //! `llm` and `call` must outlive the agent.
  ReactAgent(ChatBackend& llm, std::vector<ToolSpec> tools, std::vector<std::string> categories,
             ToolCaller call, ReactConfig config = {});

  //! Runs the loop on `question`. A turn that does not parse, an unknown tool or a bad input is
  //! fed back as the observation and counted, a tool error is the observation; a ChatError
  //! (and whatever the tool caller throws) ends the run and propagates.
  ReactResult run(const std::string& question, const StepCallback& on_step = {}) const;

  const std::vector<ToolSpec>& tools() const { return tools_; }

 private:
  //! Everything after the LLM turn: the tool call or the feedback, into `step`.
  void act(const ParsedTurn& turn, ReactStep& step, ReactResult& result) const;

  ChatBackend& llm_;
  std::vector<ToolSpec> tools_;
  std::vector<std::string> categories_;
  ToolCaller call_;
  ReactConfig config_;
};

}  // namespace pom::llm
