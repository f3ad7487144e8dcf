// The ReAct agent of Appendix F: the prompt, the parsers (on the paper's own examples), the
// binding of positional arguments, and the loop against a scripted model and fake tools.

#include "pom/llm/react.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

namespace {

using nlohmann::json;
using pom::llm::ChatReply;
using pom::llm::ChatRequest;
using pom::llm::ParsedTurn;
using pom::llm::ReactAgent;
using pom::llm::ReactResult;
using pom::llm::StepKind;
using pom::llm::ToolCallResult;
using pom::llm::ToolSpec;

//! The tools as POM's tool server lists them (names, parameters, defaults).
std::vector<ToolSpec> pom_tools() {
  return {
      {"retrieve_objects_by_appearance",
       "objects whose appearance matches a description",
       {{"text", "string", {}}, {"k", "integer", json(5)}}},
      {"retrieve_objects_by_environment",
       "objects whose surroundings match a description",
       {{"text", "string", {}}, {"k", "integer", json(5)}}},
      {"temporal_loc", "frames that match a description", {{"text", "string", {}}}},
      {"frame_vqa",
       "answers a question about one frame",
       {{"question", "string", {}}, {"frame_id", "integer", {}}}},
      {"object_vqa",
       "answers a question about one object",
       {{"question", "string", {}}, {"object_id", "integer", {}}}},
      {"query_db", "runs a read-only SQL query", {{"sql", "string", {}}}},
  };
}

//! A model that replays a script (the last line forever) and keeps the requests.
class ScriptedChat final : public pom::llm::ChatBackend {
 public:
  explicit ScriptedChat(std::vector<std::string> script) : script_(std::move(script)) {}
  const std::string& name() const override { return name_; }
  ChatReply complete(const ChatRequest& r) override {
    requests.push_back(r);
    ChatReply reply;
    reply.text = script_.at(std::min(requests.size() - 1, script_.size() - 1));
    reply.prompt_tokens = 100;
    reply.completion_tokens = 10;
    return reply;
  }
  std::vector<ChatRequest> requests;

 private:
  std::vector<std::string> script_;
  std::string name_ = "scripted";
};

//! Tools that answer from a table and keep the calls.
struct FakeTools {
  std::vector<std::pair<std::string, json>> calls;
  ToolCallResult operator()(const std::string& tool, const json& args) {
    calls.emplace_back(tool, args);
    if (tool == "temporal_loc") return {"The blinds appear in frames [190, 204, 230].", {}, false};
    if (tool == "frame_vqa" && args.at("frame_id") == 999)
      return {"frame 999 does not exist", {}, true};
    if (tool == "frame_vqa") return {"The blinds are white.", json{{"answer", "white"}}, false};
    return {"nothing", {}, false};
  }
};

// ---------------------------------------------------------------- parsers (Appendix F)

TEST(ParseTurn, ReadsThePapersFrameLocalizationAction) {
  const ParsedTurn t = pom::llm::parse_turn(
      "I need to find the frames in which the blinds appear.\n"
      "Action: frame_localization\n"
      "Action Input: \"blinds\"");
  EXPECT_FALSE(t.final_answer);
  EXPECT_EQ(t.thought, "I need to find the frames in which the blinds appear.");
  EXPECT_EQ(t.action, "frame_localization");
  EXPECT_EQ(t.action_input, "\"blinds\"");
  EXPECT_EQ(pom::llm::parse_action_input(t.action_input), std::vector<json>{"blinds"});
  const std::vector<ToolSpec> tools = pom_tools();
  const ToolSpec* tool = pom::llm::find_tool(tools, t.action);
  ASSERT_NE(tool, nullptr);
  EXPECT_EQ(tool->name, "temporal_loc");  // the paper's name for POM's tool
}

TEST(ParseTurn, ReadsThePapersFrameVqaTuple) {
  const ParsedTurn t = pom::llm::parse_turn(
      "Thought: Frame 190 shows the blinds.\nAction: frame_VQA\n"
      "Action Input: (\"What is the color of the blinds?\", 190)");
  EXPECT_EQ(t.thought, "Frame 190 shows the blinds.");
  const std::vector<json> args = pom::llm::parse_action_input(t.action_input);
  ASSERT_EQ(args.size(), 2u);
  EXPECT_EQ(args[0], "What is the color of the blinds?");
  EXPECT_TRUE(args[1].is_number_integer());
  EXPECT_EQ(args[1], 190);
  const std::vector<ToolSpec> tools = pom_tools();
  const ToolSpec* tool = pom::llm::find_tool(tools, t.action);
  ASSERT_NE(tool, nullptr);
  EXPECT_EQ(pom::llm::bind_arguments(*tool, args),
            json({{"question", "What is the color of the blinds?"}, {"frame_id", 190}}));
}

TEST(ParseTurn, ReadsThePapersBoldFinalAnswer) {
  const ParsedTurn t = pom::llm::parse_turn(
      "**Thought**: I now know the final answer. **Final Answer**: The blinds are white.");
  ASSERT_TRUE(t.final_answer);
  EXPECT_EQ(*t.final_answer, "The blinds are white.");
  EXPECT_EQ(t.thought, "I now know the final answer.");
  EXPECT_EQ(*pom::llm::parse_turn("**Thought:** done\n**Final Answer:** white").final_answer,
            "white");
}

TEST(ParseTurn, CutsAnObservationTheModelWroteItself) {
  const ParsedTurn t = pom::llm::parse_turn(
      "Thought: count them\nAction: query_db\nAction Input: \"SELECT COUNT(*) FROM Objects\"\n"
      "Observation: 42\nThought: I now know the final answer\nFinal Answer: 42");
  EXPECT_FALSE(t.final_answer);  // the answer rests on an invented observation
  EXPECT_EQ(t.action, "query_db");
  EXPECT_EQ(t.action_input, "\"SELECT COUNT(*) FROM Objects\"");
  EXPECT_EQ(t.log.find("Observation"), std::string::npos);
}

TEST(ParseTurn, ToleratesWhitespaceAndMarkup) {
  const ParsedTurn t = pom::llm::parse_turn(
      "  Thought :   look for it  \n\n  Action :  `temporal_loc` \n  Action Input :   \"mug\"  \n");
  EXPECT_EQ(t.thought, "look for it");
  EXPECT_EQ(t.action, "temporal_loc");
  EXPECT_EQ(t.action_input, "\"mug\"");
}

TEST(ParseTurn, ReadsLowercaseKeywordsAsProse) {
  const ParsedTurn t = pom::llm::parse_turn(
      "the last observation: frames 1-3 show it; next action: ask about frame 1.\n"
      "Action: frame_vqa\nAction Input: (\"What colour is it?\", 1)");
  EXPECT_EQ(t.thought, "the last observation: frames 1-3 show it; next action: ask about frame 1.");
  EXPECT_EQ(t.action, "frame_vqa");
  EXPECT_EQ(t.action_input, "(\"What colour is it?\", 1)");
}

TEST(ParseTurn, RefusesATurnWithoutActionInLangChainsWords) {
  try {
    pom::llm::parse_turn("I think the mug is on the table.");
    FAIL();
  } catch (const pom::llm::FormatError& e) {
    EXPECT_STREQ(e.what(), "Invalid Format: Missing 'Action:' after 'Thought:'");
  }
  try {
    pom::llm::parse_turn("Thought: look\nAction: temporal_loc\n");
    FAIL();
  } catch (const pom::llm::FormatError& e) {
    EXPECT_STREQ(e.what(), "Invalid Format: Missing 'Action Input:' after 'Action:'");
  }
}

TEST(ParseActionInput, ReadsStringsNumbersAndTuples) {
  using pom::llm::parse_action_input;
  EXPECT_EQ(parse_action_input(""), std::vector<json>{});
  EXPECT_EQ(parse_action_input("red mug"), std::vector<json>{"red mug"});
  EXPECT_EQ(parse_action_input("  \"red mug\"  "), std::vector<json>{"red mug"});
  EXPECT_EQ(parse_action_input("16"), std::vector<json>{16});
  EXPECT_EQ(parse_action_input("0.5"), std::vector<json>{0.5});
  EXPECT_EQ(parse_action_input("(\"a, b\", 3)"), (std::vector<json>{"a, b", 3}));
  EXPECT_EQ(parse_action_input("('red mug', 2)"), (std::vector<json>{"red mug", 2}));
  EXPECT_EQ(parse_action_input("\"What is it?\", 16"), (std::vector<json>{"What is it?", 16}));
  EXPECT_EQ(parse_action_input("(red mug, 3)"), (std::vector<json>{"red mug", 3}));
  EXPECT_EQ(parse_action_input("(\"only\",)"), std::vector<json>{"only"});
  EXPECT_EQ(parse_action_input("(\"mug\", [0, 0, 0, 1.5, 2, 1], 3)"),
            (std::vector<json>{"mug", json::array({0, 0, 0, 1.5, 2, 1}), 3}));
  EXPECT_EQ(parse_action_input("SELECT a, b FROM Objects"),
            std::vector<json>{"SELECT a, b FROM Objects"});
}

TEST(BindArguments, FillsDefaultsAndRefusesWhatDoesNotFit) {
  const std::vector<ToolSpec> tools = pom_tools();
  const ToolSpec& appearance = tools[0];
  EXPECT_EQ(pom::llm::bind_arguments(appearance, {"red mug"}),
            json({{"text", "red mug"}, {"k", 5}}));
  EXPECT_EQ(pom::llm::bind_arguments(appearance, {"red mug", "3"}),
            json({{"text", "red mug"}, {"k", 3}}));
  for (const std::vector<json>& bad :
       {std::vector<json>{}, std::vector<json>{"mug", "three"}, std::vector<json>{"mug", 3, 4}}) {
    try {
      pom::llm::bind_arguments(appearance, bad);
      ADD_FAILURE() << json(bad).dump();
    } catch (const pom::llm::InvalidInput& e) {
      EXPECT_EQ(std::string(e.what()).rfind(
                    "Invalid input for retrieve_objects_by_appearance: expected (text, k)", 0),
                0u)
          << e.what();
    }
  }
}

TEST(BuildPrompt, IsThePapersPromptWithToolsAndCategories) {
  const std::string prompt = pom::llm::build_prompt("What colour are the blinds?", pom_tools(),
                                                    {"blinds", "mug", "table"});
  EXPECT_EQ(prompt.rfind("You are tasked with answering a question about a scene.", 0), 0u);
  EXPECT_NE(prompt.find("The categories are from [blinds, mug, table]."), std::string::npos);
  EXPECT_NE(prompt.find("\n\nretrieve_objects_by_appearance: objects whose appearance matches a "
                        "description\nretrieve_objects_by_environment: objects whose surroundings "
                        "match a description\ntemporal_loc: frames that match a description\n"),
            std::string::npos);
  EXPECT_NE(prompt.find("should be one of [retrieve_objects_by_appearance, "
                        "retrieve_objects_by_environment, temporal_loc, frame_vqa, object_vqa, "
                        "query_db]"),
            std::string::npos);
  EXPECT_NE(prompt.find("Question: What colour are the blinds?\nThought: "), std::string::npos);
  EXPECT_EQ(prompt.substr(prompt.size() - 9), "Thought: ");
  EXPECT_EQ(prompt.find("{tools}"), std::string::npos);
  EXPECT_EQ(prompt.find("{input}"), std::string::npos);
  // The paper's own tool names stay in its text.
  EXPECT_NE(prompt.find("use frame_VQA to ask questions"), std::string::npos);
}

// ---------------------------------------------------------------- the loop

TEST(ReactAgent, AnswersThePapersBlindsQuestionInThreeSteps) {
  ScriptedChat chat({
      "I need to find the frames in which the blinds appear.\nAction: frame_localization\n"
      "Action Input: \"blinds\"",
      "The blinds appear in frame 190.\nAction: frame_VQA\n"
      "Action Input: (\"What is the color of the blinds?\", 190)",
      "**Thought**: I now know the final answer. **Final Answer**: The blinds are white.",
  });
  FakeTools tools;
  const ReactAgent agent(chat, pom_tools(), {"blinds", "mug"},
                         [&tools](const std::string& t, const json& a) { return tools(t, a); });
  std::vector<int> seen;
  const ReactResult r =
      agent.run("What is the color of the blinds?",
                [&seen](const pom::llm::ReactStep& s) { seen.push_back(s.iteration); });

  EXPECT_TRUE(r.answered);
  EXPECT_EQ(r.answer, "The blinds are white.");
  EXPECT_EQ(r.iterations, 3);
  EXPECT_EQ(seen, (std::vector<int>{1, 2, 3}));
  ASSERT_EQ(r.steps.size(), 3u);
  EXPECT_EQ(r.steps[0].kind, StepKind::kToolCall);
  EXPECT_EQ(r.steps[0].tool, "temporal_loc");
  EXPECT_EQ(r.steps[0].args, json({{"text", "blinds"}}));
  EXPECT_EQ(r.steps[0].observation, "The blinds appear in frames [190, 204, 230].");
  EXPECT_EQ(r.steps[1].tool, "frame_vqa");
  EXPECT_EQ(r.steps[1].args,
            json({{"question", "What is the color of the blinds?"}, {"frame_id", 190}}));
  EXPECT_EQ(r.steps[1].observation, "The blinds are white.");
  EXPECT_EQ(r.steps[1].result, json({{"answer", "white"}}));
  EXPECT_EQ(r.steps[2].kind, StepKind::kFinalAnswer);
  EXPECT_EQ(r.steps[2].final_answer, "The blinds are white.");
  ASSERT_EQ(tools.calls.size(), 2u);

  ASSERT_EQ(chat.requests.size(), 3u);
  const ChatRequest& first = chat.requests[0];
  EXPECT_EQ(first.temperature, 0.0);
  EXPECT_EQ(first.stop, std::vector<std::string>{"\nObservation:"});
  ASSERT_EQ(first.messages.size(), 1u);
  EXPECT_EQ(first.messages[0].role, "user");
  EXPECT_NE(first.messages[0].text.find("The categories are from [blinds, mug]."),
            std::string::npos);
  EXPECT_NE(first.messages[0].text.find("frame_vqa: answers a question about one frame"),
            std::string::npos);
  // The scratchpad: each turn, its observation, and the next "Thought: ".
  const std::string& third = chat.requests[2].messages[0].text;
  EXPECT_NE(third.find("Thought: I need to find the frames in which the blinds appear.\n"
                       "Action: frame_localization\nAction Input: \"blinds\"\n"
                       "Observation: The blinds appear in frames [190, 204, 230].\nThought: "
                       "The blinds appear in frame 190."),
            std::string::npos)
      << third;
  const std::string tail = "Observation: The blinds are white.\nThought: ";
  EXPECT_EQ(third.substr(third.size() - tail.size()), tail);

  const json trace = pom::llm::to_json(r);
  EXPECT_EQ(trace.at("steps").size(), 3u);
  EXPECT_EQ(trace["steps"][0].at("kind"), "tool_call");
  EXPECT_EQ(trace["steps"][2].at("final_answer"), "The blinds are white.");
}

TEST(ReactAgent, StopsAfterOneHundredIterations) {
  ScriptedChat chat({"Thought: again\nAction: temporal_loc\nAction Input: \"blinds\""});
  FakeTools tools;
  const ReactAgent agent(chat, pom_tools(), {},
                         [&tools](const std::string& t, const json& a) { return tools(t, a); });
  const ReactResult r = agent.run("Where are the blinds?");
  EXPECT_FALSE(r.answered);
  EXPECT_EQ(r.iterations, 100);
  EXPECT_EQ(r.answer, "stopped after 100 iterations");
  EXPECT_EQ(chat.requests.size(), 100u);
  EXPECT_EQ(r.steps.size(), 100u);
}

TEST(ReactAgent, FeedsAnInvalidFormatBackAndCountsIt) {
  ScriptedChat chat({"The blinds are probably white.",
                     "Thought: I now know the final answer\nFinal Answer: white"});
  FakeTools tools;
  const ReactAgent agent(chat, pom_tools(), {},
                         [&tools](const std::string& t, const json& a) { return tools(t, a); });
  const ReactResult r = agent.run("What colour are the blinds?");
  EXPECT_TRUE(r.answered);
  EXPECT_EQ(r.invalid_formats, 1);
  ASSERT_EQ(r.steps.size(), 2u);
  EXPECT_EQ(r.steps[0].kind, StepKind::kInvalidFormat);
  EXPECT_EQ(r.steps[0].observation, "Invalid Format: Missing 'Action:' after 'Thought:'");
  EXPECT_NE(chat.requests[1].messages[0].text.find(
                "The blinds are probably white.\nObservation: Invalid Format: Missing 'Action:' "
                "after 'Thought:'\nThought: "),
            std::string::npos);
  EXPECT_TRUE(tools.calls.empty());
}

TEST(ReactAgent, TellsTheModelAboutAnUnknownToolABadInputAndAToolError) {
  ScriptedChat chat({"Thought: teleport\nAction: teleport\nAction Input: \"kitchen\"",
                     "Thought: ask\nAction: frame_vqa\nAction Input: (\"colour?\", 190, 3)",
                     "Thought: ask\nAction: frame_vqa\nAction Input: (\"colour?\", 999)",
                     "Final Answer: I cannot tell."});
  FakeTools tools;
  const ReactAgent agent(chat, pom_tools(), {},
                         [&tools](const std::string& t, const json& a) { return tools(t, a); });
  const ReactResult r = agent.run("What colour is it?");
  ASSERT_EQ(r.steps.size(), 4u);
  EXPECT_EQ(r.steps[0].kind, StepKind::kUnknownTool);
  EXPECT_EQ(r.steps[0].observation,
            "teleport is not a valid tool, try one of [retrieve_objects_by_appearance, "
            "retrieve_objects_by_environment, temporal_loc, frame_vqa, object_vqa, query_db].");
  EXPECT_EQ(r.steps[1].kind, StepKind::kInvalidInput);
  EXPECT_EQ(
      r.steps[1].observation.rfind("Invalid input for frame_vqa: expected (question, frame_id)", 0),
      0u);
  EXPECT_EQ(r.steps[2].kind, StepKind::kToolError);
  EXPECT_EQ(r.steps[2].observation, "Error: frame 999 does not exist");
  EXPECT_EQ(r.unknown_tools, 1);
  EXPECT_EQ(r.invalid_inputs, 1);
  EXPECT_EQ(r.tool_errors, 1);
  EXPECT_EQ(tools.calls.size(), 1u);  // only the well-formed call reached a tool
  EXPECT_EQ(r.answer, "I cannot tell.");
}

TEST(ReactAgent, EndsTheRunWhenTheModelFails) {
  class Down final : public pom::llm::ChatBackend {
   public:
    const std::string& name() const override { return name_; }
    ChatReply complete(const ChatRequest&) override {
      throw pom::llm::ChatError(pom::llm::ChatError::Kind::kConnection, "endpoint down");
    }

   private:
    std::string name_ = "down";
  } down;
  const ReactAgent agent(down, pom_tools(), {},
                         [](const std::string&, const json&) { return ToolCallResult{}; });
  EXPECT_THROW(agent.run("Where is the mug?"), pom::llm::ChatError);
}

}  // namespace
