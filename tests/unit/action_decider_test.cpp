// The VLM-based memory update of Appendix D (pom::actions): the LLM's noun list parsed strictly
// with the parser as the fallback, the authors' id marker drawn where the object projects, the
// association asked of a (scripted) VLM with the marked frame and the candidate ids, a reply
// that is not a candidate refused, the STATE asked of the VLM, and the agent's own actions
// validated instead of associated.

#include "pom/actions/action_decider.hpp"

#include <gtest/gtest.h>

#include <deque>
#include <opencv2/imgcodecs.hpp>

#include "pom/memory/errors.hpp"

namespace pom {
namespace {

using actions::ActionDecider;
using actions::Backend;
using actions::DeciderConfig;
using actions::FrameView;

//! A chat model that answers from a script and keeps every request it was sent.
class ScriptedBackend : public llm::ChatBackend {
 public:
  explicit ScriptedBackend(std::deque<std::string> replies) : replies_(std::move(replies)) {}
  const std::string& name() const override { return name_; }
  llm::ChatReply complete(const llm::ChatRequest& r) override {
    requests.push_back(r);
    if (replies_.empty()) throw llm::ChatError(llm::ChatError::Kind::kConnection, "script ended");
    llm::ChatReply reply;
    reply.text = replies_.front();
    replies_.pop_front();
    return reply;
  }
  std::vector<llm::ChatRequest> requests;

 private:
  std::string name_ = "scripted";
  std::deque<std::string> replies_;
};

std::string text_of(const llm::ChatRequest& r) {
  std::string t;
  for (const llm::ChatMessage& m : r.messages) t += m.text + "\n";
  return t;
}

TEST(NounReply, AJsonListOfNounsOnly) {
  using actions::parse_noun_reply;
  EXPECT_EQ(parse_noun_reply(R"(["Bottle", "fridge"])"),
            (std::vector<std::string>{"bottle", "fridge"}));
  EXPECT_EQ(parse_noun_reply("```json\n[\"mug\"]\n```\n"), (std::vector<std::string>{"mug"}));
  EXPECT_FALSE(parse_noun_reply("bottle, fridge"));
  EXPECT_FALSE(parse_noun_reply("The objects are [\"bottle\"]"));
  EXPECT_FALSE(parse_noun_reply("[]"));
  EXPECT_FALSE(parse_noun_reply("[\"bottle\", 3]"));
  EXPECT_FALSE(parse_noun_reply("[\"\"]"));
  EXPECT_FALSE(parse_noun_reply(R"({"objects": ["bottle"]})"));
  EXPECT_FALSE(parse_noun_reply(R"(["a", "b", "c"])", 2));
  EXPECT_FALSE(parse_noun_reply("```json\n[\"mug\"]"));  // an unclosed fence
}

TEST(Replies, IdsStatesAndYesNoAreReadStrictly) {
  using actions::parse_id_reply;
  const std::vector<ObjectId> c = {3, 7};
  EXPECT_EQ(parse_id_reply("3", c), 3);
  EXPECT_EQ(parse_id_reply(" 7.\n", c), 7);
  EXPECT_EQ(parse_id_reply("ID 7", c), 7);
  EXPECT_FALSE(parse_id_reply("5", c));  // not a candidate
  EXPECT_FALSE(parse_id_reply("None", c));
  EXPECT_FALSE(parse_id_reply("object 3 or 7", c));
  EXPECT_FALSE(parse_id_reply("-3", c));
  EXPECT_EQ(actions::parse_state_reply("In hand."), ObjectState::kInHand);
  EXPECT_EQ(actions::parse_state_reply("closed"), ObjectState::kClose);
  EXPECT_FALSE(actions::parse_state_reply("it is open"));
  EXPECT_EQ(actions::parse_yes_no("Yes."), true);
  EXPECT_EQ(actions::parse_yes_no("no"), false);
  EXPECT_FALSE(actions::parse_yes_no("probably"));
}

TEST(IdMarker, TheAuthorsCircleAndWhiteIdAtTheProjectedCentre) {
  cv::Mat img(120, 160, CV_8UC3, cv::Scalar(0, 0, 0));
  draw_id_markers(img, {{3, 80.7, 60.2}});
  // Filled dark red within radius 12 of (80, 60), untouched outside.
  // (Below the id's baseline and right of it, so that the text does not cover the pixel.)
  EXPECT_EQ(img.at<cv::Vec3b>(60 + 8, 80), cv::Vec3b(0, 0, 139));
  EXPECT_EQ(img.at<cv::Vec3b>(60, 80 + 11), cv::Vec3b(0, 0, 139));
  EXPECT_EQ(img.at<cv::Vec3b>(60, 80 + 14), cv::Vec3b(0, 0, 0));
  EXPECT_EQ(img.at<cv::Vec3b>(60 + 14, 80), cv::Vec3b(0, 0, 0));
  // The white id: its glyph starts at col 80 - 8 and ends on the baseline at row 60 + 2.
  int white = 0, min_col = 1000, max_row = -1;
  for (int r = 0; r < img.rows; ++r) {
    for (int c = 0; c < img.cols; ++c) {
      const cv::Vec3b p = img.at<cv::Vec3b>(r, c);
      if (p[0] > 200 && p[1] > 200 && p[2] > 200) {
        ++white;
        min_col = std::min(min_col, c);
        max_row = std::max(max_row, r);
      }
    }
  }
  EXPECT_GT(white, 5);
  EXPECT_GE(min_col, 80 - 8);
  EXPECT_LE(min_col, 80 - 8 + 3);
  EXPECT_LE(max_row, 60 + 2 + 1);
  EXPECT_GE(max_row, 60 + 2 - 2);
  cv::Mat grey(10, 10, CV_8UC1);
  EXPECT_THROW(draw_id_markers(grey, {{1, 5, 5}}), InputError);
}

// Three mugs in front of a camera at the origin looking along +z (x right, y down), and one
// behind it; a fridge to the left.
struct Scene {
  Memory memory;
  FrameView frame;
  Scene() {
    MemoryUpdate u;
    u.update_id = "reid/0/0";
    auto add = [&](ObjectId ph, const char* cat, Eigen::Vector3d c, FrameId seen) {
      MemoryOp op;
      op.kind = OpKind::kCreate;
      op.object_id = ph;
      op.entry.category = cat;
      op.entry.box = {c - Eigen::Vector3d::Constant(0.05), c + Eigen::Vector3d::Constant(0.05)};
      op.entry.last_seen_frame = seen;
      op.entry.status = TrackStatus::kConfirmed;
      u.ops.push_back(op);
    };
    add(-1, "fridge", {-1.0, 0, 2}, 5);  // 0
    add(-2, "mug", {0.4, 0, 2}, 9);      // 1: seen last, the rules' choice
    add(-3, "mug", {0, 0, 0.5}, 2);      // 2: in the middle of the view
    add(-4, "mug", {-0.4, 0.2, 2}, 3);   // 3
    add(-5, "mug", {0, 0, -2}, 4);       // 4: behind the camera
    memory.apply(u);
    frame.frame_id = 10;
    frame.stamp = 10'000'000'000;
    frame.intrinsics = Intrinsics::from_hfov(320, 240, 90.0 * M_PI / 180.0);
    frame.bgr = cv::Mat(240, 320, CV_8UC3, cv::Scalar(90, 90, 90));
  }
  Narration narration(const std::string& text) const {
    Narration n = parse_narration(text);
    n.frame = frame.frame_id;
    n.stamp = frame.stamp;
    return n;
  }
};

DeciderConfig vlm_config() {
  DeciderConfig c;
  c.backend = Backend::kVlm;
  return c;
}

TEST(Association, TheVlmSeesTheMarkedFrameAndTheCandidateIds) {
  Scene s;
  auto vlm = std::make_shared<ScriptedBackend>(std::deque<std::string>{"3", "in hand"});
  ActionDecider decider(vlm_config(), nullptr, vlm);
  const actions::Decision d =
      decider.decide(s.narration("#C C picks the mug from the table"), s.memory, &s.frame);
  ASSERT_TRUE(d.action) << (d.notes.empty() ? "" : d.notes[0]);
  EXPECT_EQ(d.action->object_ids, (std::vector<ObjectId>{3}));
  EXPECT_EQ(d.action->decided_by, ActionSource::kVlm);
  EXPECT_EQ(d.action->state, ObjectState::kInHand);
  EXPECT_EQ(d.action->state_by, ActionSource::kVlm);
  EXPECT_TRUE(d.notes.empty());
  ASSERT_EQ(vlm->requests.size(), 2u);
  const llm::ChatRequest& assoc = vlm->requests[0];
  ASSERT_EQ(assoc.messages.size(), 1u);
  ASSERT_EQ(assoc.messages[0].images.size(), 1u);
  const llm::ChatImage& image = assoc.messages[0].images[0];
  EXPECT_EQ(image.mime, "image/jpeg");
  const cv::Mat sent = cv::imdecode(
      std::vector<unsigned char>(image.bytes.begin(), image.bytes.end()), cv::IMREAD_COLOR);
  ASSERT_EQ(sent.cols, 320);
  // The mug in the middle of the view (id 2, at 0.5 m) has its marker at the image centre.
  const cv::Vec3b centre = sent.at<cv::Vec3b>(120 + 9, 160);  // below the id's baseline
  EXPECT_GT(centre[2], 100);
  EXPECT_LT(centre[0], 60);
  // The candidates in view are offered; the one behind the camera and the fridge are not.
  const std::string prompt = text_of(assoc);
  EXPECT_NE(prompt.find("1, 2, 3"), std::string::npos) << prompt;
  EXPECT_EQ(prompt.find("4"), std::string::npos) << prompt;
  EXPECT_NE(prompt.find("#C C picks the mug from the table"), std::string::npos);
  EXPECT_NE(text_of(vlm->requests[1]).find("state of object 3"), std::string::npos);
}

TEST(Association, AnIdThatIsNotACandidateFallsBackToTheRules) {
  Scene s;
  auto vlm = std::make_shared<ScriptedBackend>(std::deque<std::string>{"4", "banana"});
  ActionDecider decider(vlm_config(), nullptr, vlm);
  const actions::Decision d =
      decider.decide(s.narration("#C C picks the mug from the table"), s.memory, &s.frame);
  ASSERT_TRUE(d.action);
  EXPECT_EQ(d.action->object_ids, (std::vector<ObjectId>{1}));  // the rules: seen last
  EXPECT_EQ(d.action->decided_by, ActionSource::kRules);
  EXPECT_EQ(d.action->state, ObjectState::kInHand);  // "banana" is no state: the verb rule
  EXPECT_EQ(d.action->state_by, ActionSource::kRules);
  ASSERT_EQ(d.notes.size(), 2u);
  EXPECT_NE(d.notes[0].find("not one of the candidates"), std::string::npos) << d.notes[0];
}

TEST(Association, WithoutAFrameOrAVlmTheRulesDecide) {
  Scene s;
  auto vlm = std::make_shared<ScriptedBackend>(std::deque<std::string>{});
  ActionDecider with_vlm(vlm_config(), nullptr, vlm);
  const auto d = with_vlm.decide(s.narration("#C C picks the mug"), s.memory, nullptr);
  ASSERT_TRUE(d.action);
  EXPECT_EQ(d.action->object_ids, (std::vector<ObjectId>{1}));
  EXPECT_TRUE(vlm->requests.empty());
  ActionDecider rules(DeciderConfig{}, nullptr, nullptr);
  const auto r = rules.decide(s.narration("#C C picks the mug"), s.memory, &s.frame);
  ASSERT_TRUE(r.action);
  EXPECT_EQ(r.action->object_ids, (std::vector<ObjectId>{1}));
  EXPECT_FALSE(rules.decide(s.narration("#C C looks at the mug"), s.memory, &s.frame).action);
  EXPECT_THROW(ActionDecider(vlm_config(), nullptr, nullptr), InputError);
}

TEST(Nouns, TheLlmNamesTheObjectsAndAMalformedReplyFallsBackToTheParser) {
  Scene s;
  // The narration calls the mug a cup; the LLM's list names it "mug".
  auto llm = std::make_shared<ScriptedBackend>(std::deque<std::string>{R"(["mug", "table"])"});
  ActionDecider decider(DeciderConfig{}, llm, nullptr);
  const auto d = decider.decide(s.narration("#C C grabs my coffee mug"), s.memory, nullptr);
  ASSERT_TRUE(d.action);
  EXPECT_EQ(d.objects, (std::vector<std::string>{"mug", "table"}));
  ASSERT_EQ(llm->requests.size(), 1u);
  EXPECT_NE(text_of(llm->requests[0]).find("JSON list"), std::string::npos);
  EXPECT_NE(text_of(llm->requests[0]).find("#C C grabs my coffee mug"), std::string::npos);

  auto bad = std::make_shared<ScriptedBackend>(std::deque<std::string>{"mug and fridge"});
  ActionDecider fallback(DeciderConfig{}, bad, nullptr);
  Narration text_only;  // what an LLM reads: a narration without its nouns
  text_only.text = "#C C opens the fridge";
  const auto f = fallback.decide(text_only, s.memory, nullptr);
  ASSERT_TRUE(f.action);
  EXPECT_EQ(f.objects, (std::vector<std::string>{"fridge"}));
  EXPECT_EQ(f.action->object_ids, (std::vector<ObjectId>{0}));
  ASSERT_EQ(f.notes.size(), 1u);
  EXPECT_NE(f.notes[0].find("not a JSON list"), std::string::npos);
  // No reply at all: the parser too.
  const auto g = fallback.decide(text_only, s.memory, nullptr);
  ASSERT_TRUE(g.action);
  EXPECT_NE(g.notes[0].find("connection"), std::string::npos);
}

TEST(AgentAction, TheVlmOnlyValidatesAndAFailureIsRecorded) {
  Scene s;
  Narration n = s.narration("#C C opens the fridge");
  n.object_ids = {0};
  auto vlm = std::make_shared<ScriptedBackend>(std::deque<std::string>{"no"});
  ActionDecider decider(DeciderConfig{}, nullptr, vlm);  // rules STATE, VLM validation
  const auto d = decider.decide(n, s.memory, &s.frame);
  ASSERT_TRUE(d.action);
  EXPECT_EQ(d.action->decided_by, ActionSource::kAgent);
  EXPECT_EQ(d.action->success, ActionSuccess::kNo);
  ASSERT_EQ(vlm->requests.size(), 1u);  // no association question
  EXPECT_NE(text_of(vlm->requests[0]).find("Did the action succeed"), std::string::npos);
  EXPECT_EQ(vlm->requests[0].messages[0].images.size(), 1u);
  const MemoryUpdate u = action_update(n, *d.action, s.memory);
  ASSERT_EQ(u.ops.size(), 1u);  // recorded, but no STATE change
  EXPECT_EQ(u.ops[0].action.success, ActionSuccess::kNo);

  auto yes = std::make_shared<ScriptedBackend>(std::deque<std::string>{"Yes."});
  EXPECT_EQ(
      ActionDecider(DeciderConfig{}, nullptr, yes).decide(n, s.memory, &s.frame).action->success,
      ActionSuccess::kYes);
  EXPECT_EQ(ActionDecider(DeciderConfig{}, nullptr, nullptr)
                .decide(n, s.memory, &s.frame)
                .action->success,
            ActionSuccess::kAssumed);
  n.object_ids = {99};
  EXPECT_FALSE(
      ActionDecider(DeciderConfig{}, nullptr, nullptr).decide(n, s.memory, nullptr).action);
}

}  // namespace
}  // namespace pom
