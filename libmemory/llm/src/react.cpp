#include "pom/llm/react.hpp"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <map>
#include <regex>

namespace pom::llm {

using nlohmann::json;

// The perception prompt of Embodied VideoAgent, Appendix F, verbatim (only the placeholders in
// braces are filled). Do not edit its text: the agent is meant to be the paper's agent. It names
// the paper's tools (frame_localization, query_database, frame_VQA); find_tool() maps them.
const char* const kPerceptionPrompt =
    R"(You are tasked with answering a question about a scene. There is a SQL database that contains the following tables:

TABLE Objects(
object_id INT,
category VARCHAR(255),
volume FLOAT,
PRIMARY KEY (object_id)
)
TABLE Objects_Frames(
object_id INT,
frame_id INT)

The 'Objects' table catalogues the objects detected in the scene with their categories and volumes. The categories are from {categories_list}. The 'Objects_Frames' table records the appearing objects in the frames.

You have access to the following tools:

{tools}

ATTENTION:
1. Use double quotes for all string arguments when using tools, avoiding any single quotes. If the tool has two arguments, format the output within brackets, like this: ("What is the color of the object in the image?", 16).
2. Prioritize using retrieve_objects_by_appearance, retrieve_objects_by_environment, and frame_localization for object and frame localization, rather than query_database.
3. Once the relevant frames are located, use frame_VQA to ask questions about these frames.
4. For "where" questions, interpret them as spatial location queries, not as requests to identify specific frames. Use frame_VQA to provide these answers.
5. If the information is insufficient for a precise response, generate a response based on the available data.

Use the following format:

Question: the input question you must answer
Thought: you should always think about what to do
Action: the action to take, should be one of [{tool_names}]
Action Input: the input to the action
Observation: the result of the action
... (this Thought/Action/Action Input/Observation can repeat N times)
Thought: I now know the final answer
Final Answer: the answer to the original input question

Begin!

Question: {input}
Thought: {agent_scratchpad})";

namespace {

// LangChain's feedback for turns it cannot parse (ReActSingleInputOutputParser), which the
// paper's agent received; the model has been prompted with these words before.
constexpr const char* kMissingAction = "Invalid Format: Missing 'Action:' after 'Thought:'";
constexpr const char* kMissingActionInput =
    "Invalid Format: Missing 'Action Input:' after 'Action:'";
constexpr const char* kMissingToolName = "Invalid Format: Missing the tool name after 'Action:'";

// The paper's tool names (its prompt and code) -> POM's.
const std::map<std::string, std::string>& paper_aliases() {
  static const std::map<std::string, std::string> aliases = {
      {"frame_localization", "temporal_loc"},
      {"query_database", "query_db"},
      {"frame_vqa", "frame_vqa"},
      {"object_vqa", "object_vqa"},
  };
  return aliases;
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

std::string trim(std::string_view s) {
  const auto first = s.find_first_not_of(" \t\r\n");
  if (first == std::string_view::npos) return "";
  const auto last = s.find_last_not_of(" \t\r\n");
  return std::string(s.substr(first, last - first + 1));
}

//! Fills {name} placeholders of `tmpl` in one pass (a value that contains braces stays as is).
std::string fill(const std::string& tmpl, const std::map<std::string, std::string>& values) {
  std::string out;
  std::size_t i = 0;
  while (i < tmpl.size()) {
    const std::size_t open = tmpl.find('{', i);
    if (open == std::string::npos) break;
    const std::size_t close = tmpl.find('}', open);
    if (close == std::string::npos) break;
    const auto it = values.find(tmpl.substr(open + 1, close - open - 1));
    out.append(tmpl, i, open - i);
    if (it != values.end()) {
      out += it->second;
    } else {
      out.append(tmpl, open, close - open + 1);
    }
    i = close + 1;
  }
  out.append(tmpl, i, std::string::npos);
  return out;
}

//! "**Thought**:", "**Thought:**", "*Final Answer*:" -> "Thought:", "Final Answer:".
std::string strip_bold(const std::string& text) {
  static const std::regex bold(
      R"(\*{1,2}\s*(Thought|Action\s*Input|Action|Final\s*Answer|Observation)\s*(:)?\s*\*{1,2}(\s*:)?)");
  std::string out;
  auto begin = std::sregex_iterator(text.begin(), text.end(), bold);
  std::size_t last = 0;
  for (auto it = begin; it != std::sregex_iterator(); ++it) {
    const std::smatch& m = *it;
    out.append(text, last, std::size_t(m.position(0)) - last);
    const bool colon = m[2].length() > 0 || m[3].length() > 0;
    out += m[1].str() + (colon ? ":" : "");
    last = std::size_t(m.position(0) + m.length(0));
  }
  out.append(text, last, std::string::npos);
  return out;
}

//! The thought before the action or answer, without its "Thought:" marker.
std::string thought_of(const std::string& before) {
  static const std::regex marker(R"(^\s*Thought\s*:)");
  return trim(std::regex_replace(before, marker, "", std::regex_constants::format_first_only));
}

//! A tool name as the model wrote it, without quotes, backticks, markup or "()".
std::string clean_tool_name(std::string name) {
  name = trim(name.substr(0, name.find('\n')));
  const auto junk = [](char c) { return c == '`' || c == '"' || c == '\'' || c == '*'; };
  while (!name.empty() && junk(name.front())) name.erase(name.begin());
  while (!name.empty() && junk(name.back())) name.pop_back();
  if (name.size() > 2 && name.compare(name.size() - 2, 2, "()") == 0) name.resize(name.size() - 2);
  return trim(name);
}

bool is_quote(char c) { return c == '"' || c == '\''; }

//! A bare token as a JSON value: an integer, a floating-point number, or the text itself with
//! surrounding double quotes stripped (LangChain's strip('"')).
json scalar(const std::string& token) {
  static const std::regex integer(R"([+-]?\d+)");
  static const std::regex real(R"([+-]?(\d+\.\d*|\.\d+|\d+)([eE][+-]?\d+)?)");
  if (std::regex_match(token, integer)) {
    try {
      return json(std::stoll(token));
    } catch (const std::out_of_range&) {
      return json(token);  // too long for an integer: text
    }
  }
  if (std::regex_match(token, real)) return json(std::stod(token));
  std::string s = token;
  while (!s.empty() && s.front() == '"') s.erase(s.begin());
  while (!s.empty() && s.back() == '"') s.pop_back();
  return json(s);
}

//! Reads a quoted string starting at s[i] (a quote); sets i past the closing quote. An
//! unterminated string runs to the end (the model was cut off: take what it wrote).
std::string read_quoted(std::string_view s, std::size_t& i) {
  const char quote = s[i++];
  std::string out;
  while (i < s.size() && s[i] != quote) {
    if (s[i] == '\\' && i + 1 < s.size()) {
      const char next = s[i + 1];
      out += next == 'n' ? '\n' : next == 't' ? '\t' : next;
      i += 2;
      continue;
    }
    out += s[i++];
  }
  if (i < s.size()) ++i;
  return out;
}

//! The items of a tuple's inside, split at top-level commas; quoted items stay strings.
std::vector<json> split_items(std::string_view s) {
  std::vector<json> items;
  std::size_t i = 0;
  while (true) {
    while (i < s.size() && std::isspace(static_cast<unsigned char>(s[i]))) ++i;
    if (i >= s.size()) break;
    if (s[i] == '[') {
      // A list inside the tuple (a region, a position): up to its matching bracket, as JSON.
      std::size_t end = i;
      for (int depth = 0; end < s.size(); ++end) {
        depth += s[end] == '[' ? 1 : s[end] == ']' ? -1 : 0;
        if (depth == 0) break;
      }
      const std::string list(s.substr(i, end + 1 - i));
      const json parsed = json::parse(list, nullptr, false);
      items.push_back(parsed.is_discarded() ? json(list) : parsed);
      const std::size_t comma = s.find(',', end);
      if (comma == std::string_view::npos) break;
      i = comma + 1;
      continue;
    }
    if (is_quote(s[i])) {
      items.emplace_back(read_quoted(s, i));
      // Anything between the closing quote and the comma is dropped (a stray quote).
      const std::size_t comma = s.find(',', i);
      if (comma == std::string_view::npos) break;
      i = comma + 1;
      continue;
    }
    const std::size_t comma = s.find(',', i);
    const std::string token =
        trim(s.substr(i, comma == std::string_view::npos ? std::string_view::npos : comma - i));
    items.push_back(scalar(token));
    if (comma == std::string_view::npos) break;
    i = comma + 1;
  }
  return items;
}

std::string signature(const ToolSpec& tool) {
  std::string s = "(";
  for (std::size_t i = 0; i < tool.params.size(); ++i) {
    s += (i ? ", " : "") + tool.params[i].name;
  }
  return s + ")";
}

//! `v` as a value of parameter type `type`; nullopt when it is not one.
std::optional<json> coerce(const json& v, const std::string& type) {
  static const std::regex integer(R"(\s*[+-]?\d+\s*)");
  static const std::regex real(R"(\s*[+-]?(\d+\.\d*|\.\d+|\d+)([eE][+-]?\d+)?\s*)");
  if (type == "string") {
    if (v.is_string()) return v;
    if (v.is_number_integer()) return json(std::to_string(v.get<long long>()));
    if (v.is_number() || v.is_boolean()) return json(v.dump());
    return std::nullopt;
  }
  if (type == "integer") {
    if (v.is_number_integer()) return v;
    if (v.is_number_float()) {
      const double d = v.get<double>();
      if (d == std::floor(d)) return json(static_cast<long long>(d));
      return std::nullopt;
    }
    if (v.is_string() && std::regex_match(v.get<std::string>(), integer)) {
      return json(std::stoll(v.get<std::string>()));
    }
    return std::nullopt;
  }
  if (type == "number") {
    if (v.is_number()) return v;
    if (v.is_string() && std::regex_match(v.get<std::string>(), real)) {
      return json(std::stod(v.get<std::string>()));
    }
    return std::nullopt;
  }
  if (type == "boolean") {
    if (v.is_boolean()) return v;
    if (v.is_string()) {
      const std::string s = lower(trim(v.get<std::string>()));
      if (s == "true") return json(true);
      if (s == "false") return json(false);
    }
    if (v.is_number_integer() && (v.get<long long>() == 0 || v.get<long long>() == 1)) {
      return json(v.get<long long>() == 1);
    }
    return std::nullopt;
  }
  if (type == "array") {
    if (v.is_array()) return v;
    if (v.is_string()) {
      const json parsed = json::parse(v.get<std::string>(), nullptr, false);
      if (parsed.is_array()) return parsed;
    }
    return std::nullopt;
  }
  return v;  // a type this agent does not know: the server checks it
}

std::string show(const json& v) {
  return v.is_string() ? "\"" + v.get<std::string>() + "\"" : v.dump();
}

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

}  // namespace

std::string build_prompt(const std::string& question, const std::vector<ToolSpec>& tools,
                         const std::vector<std::string>& categories,
                         const std::string& scratchpad) {
  std::string tool_lines, tool_names, category_list = "[";
  for (const ToolSpec& t : tools) {
    tool_lines += (tool_lines.empty() ? "" : "\n") + t.name + ": " + t.description;
    tool_names += (tool_names.empty() ? "" : ", ") + t.name;
  }
  for (std::size_t i = 0; i < categories.size(); ++i) {
    category_list += (i ? ", " : "") + categories[i];
  }
  category_list += "]";
  return fill(kPerceptionPrompt, {{"categories_list", category_list},
                                  {"tools", tool_lines},
                                  {"tool_names", tool_names},
                                  {"input", question},
                                  {"agent_scratchpad", scratchpad}});
}

const ToolSpec* find_tool(const std::vector<ToolSpec>& tools, const std::string& name) {
  for (const ToolSpec& t : tools) {
    if (t.name == name) return &t;
  }
  std::string wanted = lower(name);
  if (const auto alias = paper_aliases().find(wanted); alias != paper_aliases().end()) {
    wanted = alias->second;
  }
  for (const ToolSpec& t : tools) {
    if (lower(t.name) == wanted) return &t;
  }
  return nullptr;
}

ParsedTurn parse_turn(const std::string& llm_output) {
  std::string text = strip_bold(llm_output);
  // Only the tool writes observations: what the model wrote from its own "Observation:" on
  // is invented (the stop sequence usually prevents it; not every server honours stop).
  // Keywords are case-sensitive, as in LangChain's parser: "the last observation: ..." in a
  // thought is prose; an invented Observation starts a line.
  static const std::regex observation(R"((^|\n)[ \t]*Observation\s*:)");
  if (std::smatch m; std::regex_search(text, m, observation)) {
    text.resize(std::size_t(m.position(0)));
  }
  static const std::regex action(
      R"(Action\s*\d*\s*:([\s\S]*?)Action\s*\d*\s*Input\s*\d*\s*:([\s\S]*))");
  static const std::regex final_answer(R"(Final\s*Answer\s*:)");
  std::smatch am, fm;
  const bool has_action = std::regex_search(text, am, action);
  const bool has_final = std::regex_search(text, fm, final_answer);

  ParsedTurn turn;
  if (has_final && (!has_action || fm.position(0) < am.position(0))) {
    const std::size_t start = std::size_t(fm.position(0) + fm.length(0));
    // An action written after the answer is dropped with everything that follows it.
    const std::size_t end = has_action ? std::size_t(am.position(0)) : text.size();
    turn.thought = thought_of(text.substr(0, std::size_t(fm.position(0))));
    turn.final_answer = trim(text.substr(start, end - start));
    turn.log = trim(text.substr(0, end));
    return turn;
  }
  if (has_action) {
    turn.thought = thought_of(text.substr(0, std::size_t(am.position(0))));
    turn.action = clean_tool_name(am[1].str());
    turn.action_input = trim(am[2].str());
    turn.log = trim(text);
    if (turn.action.empty()) throw FormatError(kMissingToolName);
    return turn;
  }
  static const std::regex action_only(R"(Action\s*\d*\s*:)");
  if (std::regex_search(text, action_only)) throw FormatError(kMissingActionInput);
  throw FormatError(kMissingAction);
}

std::vector<json> parse_action_input(std::string_view input) {
  const std::string s = trim(input);
  if (s.empty()) return {};
  const char open = s.front(), close = s.back();
  if (s.size() >= 2 && ((open == '(' && close == ')') || (open == '[' && close == ']'))) {
    return split_items(std::string_view(s).substr(1, s.size() - 2));
  }
  if (is_quote(open)) {
    std::size_t i = 0;
    std::string first = read_quoted(s, i);
    const std::string rest = trim(std::string_view(s).substr(i));
    if (rest.empty()) return {json(first)};
    // ("q", 16) without its brackets.
    if (rest.front() == ',') return split_items(s);
  }
  return {scalar(s)};
}

json bind_arguments(const ToolSpec& tool, const std::vector<json>& args) {
  const auto refuse = [&](const std::string& why) {
    return InvalidInput("Invalid input for " + tool.name + ": expected " + signature(tool) + " (" +
                        why + ")");
  };
  if (args.size() > tool.params.size()) {
    throw refuse("got " + std::to_string(args.size()) + " arguments");
  }
  json named = json::object();
  for (std::size_t i = 0; i < tool.params.size(); ++i) {
    const ToolParam& p = tool.params[i];
    if (i >= args.size()) {
      if (!p.default_value) throw refuse("'" + p.name + "' is missing");
      named[p.name] = *p.default_value;
      continue;
    }
    const std::optional<json> v = coerce(args[i], p.type);
    if (!v) throw refuse("'" + p.name + "' must be a " + p.type + ", got " + show(args[i]));
    named[p.name] = *v;
  }
  return named;
}

const char* to_string(StepKind kind) {
  switch (kind) {
    case StepKind::kToolCall:
      return "tool_call";
    case StepKind::kToolError:
      return "tool_error";
    case StepKind::kFinalAnswer:
      return "final_answer";
    case StepKind::kInvalidFormat:
      return "invalid_format";
    case StepKind::kUnknownTool:
      return "unknown_tool";
    case StepKind::kInvalidInput:
      return "invalid_input";
  }
  return "?";
}

json to_json(const ReactStep& s) {
  json j = {{"iteration", s.iteration},
            {"kind", to_string(s.kind)},
            {"thought", s.thought},
            {"llm_output", s.llm_output},
            {"llm_latency_s", s.llm_latency_s},
            {"prompt_tokens", s.prompt_tokens},
            {"completion_tokens", s.completion_tokens}};
  if (s.kind == StepKind::kFinalAnswer) {
    j["final_answer"] = s.final_answer;
    return j;
  }
  j["action"] = s.action;
  j["tool"] = s.tool;
  j["action_input"] = s.action_input;
  j["args"] = s.args;
  j["observation"] = s.observation;
  j["result"] = s.result;
  j["tool_latency_s"] = s.tool_latency_s;
  return j;
}

json to_json(const ReactResult& r) {
  json steps = json::array();
  for (const ReactStep& s : r.steps) steps.push_back(to_json(s));
  return {{"question", r.question},
          {"answer", r.answer},
          {"answered", r.answered},
          {"iterations", r.iterations},
          {"counts",
           {{"invalid_format", r.invalid_formats},
            {"unknown_tool", r.unknown_tools},
            {"invalid_input", r.invalid_inputs},
            {"tool_error", r.tool_errors}}},
          {"llm_seconds", r.llm_seconds},
          {"tool_seconds", r.tool_seconds},
          {"steps", steps}};
}

ReactAgent::ReactAgent(ChatBackend& llm, std::vector<ToolSpec> tools,
                       std::vector<std::string> categories, ToolCaller call, ReactConfig config)
    : llm_(llm),
      tools_(std::move(tools)),
      categories_(std::move(categories)),
      call_(std::move(call)),
      config_(std::move(config)) {}

void ReactAgent::act(const ParsedTurn& turn, ReactStep& step, ReactResult& result) const {
  step.thought = turn.thought;
  step.action = turn.action;
  step.action_input = turn.action_input;
  const ToolSpec* tool = find_tool(tools_, turn.action);
  if (!tool) {
    std::string names;
    for (const ToolSpec& t : tools_) names += (names.empty() ? "" : ", ") + t.name;
    // LangChain's InvalidTool observation.
    step.kind = StepKind::kUnknownTool;
    step.observation = turn.action + " is not a valid tool, try one of [" + names + "].";
    ++result.unknown_tools;
    return;
  }
  step.tool = tool->name;
  try {
    step.args = bind_arguments(*tool, parse_action_input(turn.action_input));
  } catch (const InvalidInput& e) {
    step.kind = StepKind::kInvalidInput;
    step.observation = e.what();
    ++result.invalid_inputs;
    return;
  }
  const auto t = std::chrono::steady_clock::now();
  const ToolCallResult r = call_(tool->name, step.args);
  step.tool_latency_s = seconds_since(t);
  step.result = r.result;
  if (r.error) {
    step.kind = StepKind::kToolError;
    step.observation = "Error: " + r.text;
    ++result.tool_errors;
  } else {
    step.kind = StepKind::kToolCall;
    step.observation = r.text;
  }
}

ReactResult ReactAgent::run(const std::string& question, const StepCallback& on_step) const {
  ReactResult result;
  result.question = question;
  std::string scratchpad;
  for (int iteration = 1; iteration <= config_.max_iterations; ++iteration) {
    ChatRequest request;
    request.messages = {{"user", build_prompt(question, tools_, categories_, scratchpad), {}}};
    request.temperature = config_.temperature;
    request.max_tokens = config_.max_tokens;
    request.stop = config_.stop;

    ReactStep step;
    step.iteration = iteration;
    result.iterations = iteration;
    const auto t = std::chrono::steady_clock::now();
    const ChatReply reply = llm_.complete(request);
    step.llm_latency_s = seconds_since(t);
    step.llm_output = reply.text;
    step.prompt_tokens = reply.prompt_tokens;
    step.completion_tokens = reply.completion_tokens;

    std::string log;
    try {
      const ParsedTurn turn = parse_turn(reply.text);
      log = turn.log;
      if (turn.final_answer) {
        step.kind = StepKind::kFinalAnswer;
        step.thought = turn.thought;
        step.final_answer = *turn.final_answer;
      } else {
        act(turn, step, result);
      }
    } catch (const FormatError& e) {
      step.kind = StepKind::kInvalidFormat;
      step.observation = e.what();
      log = trim(reply.text);
      ++result.invalid_formats;
    }
    result.llm_seconds += step.llm_latency_s;
    result.tool_seconds += step.tool_latency_s;
    result.steps.push_back(step);
    if (on_step) on_step(result.steps.back());
    if (step.kind == StepKind::kFinalAnswer) {
      result.answer = step.final_answer;
      result.answered = true;
      return result;
    }
    // LangChain's format_log_to_str: the turn, its observation, and the next "Thought: ".
    scratchpad += log + "\nObservation: " + step.observation + "\nThought: ";
  }
  result.answer = "stopped after " + std::to_string(config_.max_iterations) + " iterations";
  return result;
}

}  // namespace pom::llm
