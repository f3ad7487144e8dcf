#include "pom/actions/action_decider.hpp"

#include <algorithm>
#include <cctype>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "pom/memory/errors.hpp"

namespace pom::actions {

namespace {

std::string trim(const std::string& s) {
  const auto first = s.find_first_not_of(" \t\r\n");
  if (first == std::string::npos) return "";
  const auto last = s.find_last_not_of(" \t\r\n");
  return s.substr(first, last - first + 1);
}

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// A one-word answer as models give it: trimmed, lower-cased, one pair of quotes and one final
// period removed ("Yes." -> "yes", "'open'" -> "open").
std::string word_answer(const std::string& reply) {
  std::string s = lower(trim(reply));
  if (!s.empty() && s.back() == '.') s.pop_back();
  if (s.size() >= 2 && (s.front() == '"' || s.front() == '\'') && s.back() == s.front()) {
    s = s.substr(1, s.size() - 2);
  }
  return trim(s);
}

std::string id_list(const std::vector<ObjectId>& ids) {
  std::string out;
  for (ObjectId id : ids) out += (out.empty() ? "" : ", ") + std::to_string(id);
  return out;
}

llm::ChatRequest with_image(std::string text, const std::string& jpeg) {
  llm::ChatRequest r;
  llm::ChatMessage m;
  m.role = "user";
  m.text = std::move(text);
  m.images.push_back({"image/jpeg", jpeg});
  r.messages.push_back(std::move(m));
  return r;
}

}  // namespace

llm::ChatRequest noun_request(const std::string& narration) {
  llm::ChatRequest r;
  r.messages.push_back(
      {"system",
       "You read narrations of a camera wearer's actions (\"#C C\" is the camera wearer) and "
       "name the objects they mention.",
       {}});
  r.messages.push_back(
      {"user",
       "Narration: \"" + narration +
           "\"\nList the objects this narration mentions, the object acted on first, each as "
           "a singular noun. Answer with a JSON list of strings only, for example [\"bottle\", "
           "\"fridge\"] for \"#C C picks the bottle from the fridge\".",
       {}});
  return r;
}

std::optional<std::vector<std::string>> parse_noun_reply(const std::string& reply,
                                                         std::size_t max_nouns) {
  std::string s = trim(reply);
  // One Markdown fence is what chat models add most; it is the only wrapping accepted.
  if (s.rfind("```", 0) == 0) {
    const auto open_end = s.find('\n');
    const auto close = s.rfind("```");
    if (open_end == std::string::npos || close <= open_end) return std::nullopt;
    s = trim(s.substr(open_end + 1, close - open_end - 1));
  }
  const nlohmann::json j = nlohmann::json::parse(s, nullptr, false);
  if (!j.is_array() || j.empty() || j.size() > max_nouns) return std::nullopt;
  std::vector<std::string> out;
  for (const nlohmann::json& v : j) {
    if (!v.is_string()) return std::nullopt;
    const std::string noun = lower(trim(v.get<std::string>()));
    if (noun.empty() || noun.size() > kMaxCategoryBytes) return std::nullopt;
    out.push_back(noun);
  }
  return out;
}

llm::ChatRequest association_request(const std::string& narration, const std::string& noun,
                                     const std::vector<ObjectId>& candidates,
                                     const std::string& jpeg) {
  return with_image("The image is the camera wearer's view at the time of this action: \"" +
                        narration + "\". Each candidate " + noun +
                        " is marked with a red circle holding its id; the ids are " +
                        id_list(candidates) +
                        ". Which id is the object the action is about? Answer with the id only, "
                        "or None if it is none of them.",
                    jpeg);
}

std::optional<ObjectId> parse_id_reply(const std::string& reply,
                                       const std::vector<ObjectId>& candidates) {
  std::string s = word_answer(reply);
  if (s.rfind("id", 0) == 0) s = trim(s.substr(2));
  if (s.empty() || s.size() > 18) return std::nullopt;
  if (!std::all_of(s.begin(), s.end(), [](char c) { return std::isdigit((unsigned char)c); })) {
    return std::nullopt;
  }
  const ObjectId id = std::stoll(s);
  if (std::find(candidates.begin(), candidates.end(), id) == candidates.end()) return std::nullopt;
  return id;
}

llm::ChatRequest state_request(const std::string& narration, ObjectId id, const std::string& jpeg) {
  return with_image("The image is the camera wearer's view at the time of this action: \"" +
                        narration + "\". What is the state of object " + std::to_string(id) +
                        " (marked with its id) after this action: open, close, in hand or "
                        "normal? Answer with one of these words only.",
                    jpeg);
}

std::optional<ObjectState> parse_state_reply(const std::string& reply) {
  const std::string s = word_answer(reply);
  if (s == "closed") return ObjectState::kClose;  // the authors' word (docs/algorithms.md, D)
  try {
    return object_state_from_string(s);
  } catch (const InputError&) {
    return std::nullopt;
  }
}

llm::ChatRequest validation_request(const std::string& narration, const std::vector<ObjectId>& ids,
                                    const std::string& jpeg) {
  return with_image("The image is the agent's view after it did this action: \"" + narration +
                        "\" on object" + (ids.size() == 1 ? " " : "s ") + id_list(ids) +
                        " (marked with " + (ids.size() == 1 ? "its id" : "their ids") +
                        "). Did the action succeed? Answer yes or no.",
                    jpeg);
}

std::optional<bool> parse_yes_no(const std::string& reply) {
  const std::string s = word_answer(reply);
  if (s == "yes") return true;
  if (s == "no") return false;
  return std::nullopt;
}

std::string marked_jpeg(const FrameView& frame, const std::vector<IdMarker>& markers,
                        const DeciderConfig& config) {
  cv::Mat img = frame.bgr.clone();
  draw_id_markers(img, markers, config.marker);
  // Drawn at full size (where the markers were projected), then scaled: a VLM sees the image
  // at its own resolution anyway, and a smaller request travels faster.
  if (config.max_image_width > 0 && img.cols > config.max_image_width) {
    const double f = double(config.max_image_width) / img.cols;
    cv::resize(img, img, cv::Size(), f, f, cv::INTER_AREA);
  }
  std::vector<unsigned char> out;
  if (!cv::imencode(".jpg", img, out, {cv::IMWRITE_JPEG_QUALITY, config.jpeg_quality})) {
    throw InputError("frame " + std::to_string(frame.frame_id) + ": cannot encode it as JPEG");
  }
  return std::string(out.begin(), out.end());
}

ActionDecider::ActionDecider(DeciderConfig config, std::shared_ptr<llm::ChatBackend> llm,
                             std::shared_ptr<llm::ChatBackend> vlm)
    : config_(std::move(config)), llm_(std::move(llm)), vlm_(std::move(vlm)) {
  if (config_.backend == Backend::kVlm && !vlm_) {
    throw InputError("backend: vlm needs a vlm endpoint (vlm.base_url)");
  }
}

std::optional<std::string> ActionDecider::ask(llm::ChatBackend& backend,
                                              const llm::ChatRequest& request, const char* step,
                                              Decision& out) const {
  llm::ChatRequest r = request;
  r.max_tokens = config_.max_reply_tokens;
  try {
    return backend.complete(r).text;
  } catch (const llm::ChatError& e) {
    out.notes.push_back(std::string(step) + ": " + to_string(e.kind()) + " error (" + e.what() +
                        "); using the rules");
    return std::nullopt;
  }
}

std::vector<std::string> ActionDecider::nouns(const Narration& n, Decision& out) const {
  const Narration parsed = completed(n);
  // Objects given with the narration are used as they are; the LLM reads only free text.
  if (!llm_ || !n.objects.empty()) return parsed.objects;
  const auto reply = ask(*llm_, noun_request(n.text), "nouns", out);
  if (!reply) return parsed.objects;
  const auto got = parse_noun_reply(*reply, config_.max_nouns);
  if (!got) {
    out.notes.push_back("nouns: the LLM's reply is not a JSON list of nouns ('" +
                        reply->substr(0, 80) + "'); using the parser");
    return parsed.objects;
  }
  return *got;
}

std::optional<ObjectId> ActionDecider::associate_by_vlm(const Narration& n,
                                                        const std::vector<ObjectId>& ids,
                                                        const Memory& memory,
                                                        const FrameView& frame,
                                                        Decision& out) const {
  const std::vector<IdMarker> markers = project_markers(ids, memory, frame.intrinsics, frame.pose);
  if (markers.empty()) {
    out.notes.push_back("association: no candidate is in view of frame " +
                        std::to_string(frame.frame_id) + "; using the rules");
    return std::nullopt;
  }
  std::vector<ObjectId> shown;
  for (const IdMarker& m : markers) shown.push_back(m.id);
  const auto reply = ask(
      *vlm_,
      association_request(n.text, n.objects.front(), shown, marked_jpeg(frame, markers, config_)),
      "association", out);
  if (!reply) return std::nullopt;
  const auto id = parse_id_reply(*reply, shown);
  if (!id) {
    out.notes.push_back("association: the VLM's reply '" + reply->substr(0, 80) +
                        "' is not one of the candidates " + id_list(shown) + "; using the rules");
  }
  return id;
}

std::optional<ObjectState> ActionDecider::state_by_vlm(const Narration& n, ObjectId id,
                                                       const Memory& memory, const FrameView& frame,
                                                       Decision& out) const {
  const std::vector<IdMarker> markers = project_markers({id}, memory, frame.intrinsics, frame.pose);
  const auto reply =
      ask(*vlm_, state_request(n.text, id, marked_jpeg(frame, markers, config_)), "state", out);
  if (!reply) return std::nullopt;
  const auto state = parse_state_reply(*reply);
  if (!state) {
    out.notes.push_back("state: the VLM's reply '" + reply->substr(0, 80) +
                        "' is not open, close, in hand or normal; using the rules");
  }
  return state;
}

ActionSuccess ActionDecider::validate(const Narration& n, const Memory& memory,
                                      const FrameView* frame, Decision& out) const {
  if (!vlm_) return ActionSuccess::kAssumed;  // Appendix D: nothing else can check it
  if (!frame) {
    out.notes.push_back("validation: no frame of the action; taken as successful");
    return ActionSuccess::kAssumed;
  }
  const std::vector<IdMarker> markers =
      project_markers(n.object_ids, memory, frame->intrinsics, frame->pose);
  const auto reply =
      ask(*vlm_, validation_request(n.text, n.object_ids, marked_jpeg(*frame, markers, config_)),
          "validation", out);
  if (!reply) return ActionSuccess::kAssumed;
  const auto ok = parse_yes_no(*reply);
  if (!ok) {
    out.notes.push_back("validation: the VLM's reply '" + reply->substr(0, 80) +
                        "' is not yes or no; taken as successful");
    return ActionSuccess::kAssumed;
  }
  return *ok ? ActionSuccess::kYes : ActionSuccess::kNo;
}

Decision ActionDecider::decide(const Narration& narration, const Memory& memory,
                               const FrameView* frame) const {
  Decision out;
  Narration n = completed(narration);
  const bool by_vlm = config_.backend == Backend::kVlm;
  const FrameView* seen = frame && !frame->bgr.empty() ? frame : nullptr;
  if (by_vlm && !seen) out.notes.push_back("no frame for the narration; using the rules");
  n.objects = nouns(narration, out);
  out.objects = n.objects;
  const std::optional<ObjectState> rule = rule_state(n.verb);
  ActionDecision d;

  if (!n.object_ids.empty()) {
    // The agent's own action: its targets are known (Appendix D), so no association.
    for (ObjectId id : n.object_ids) {
      if (!memory.find(id)) {
        out.notes.push_back("the agent's target " + std::to_string(id) + " is not in the memory");
        return out;
      }
    }
    d.object_ids = n.object_ids;
    d.decided_by = ActionSource::kAgent;
  } else {
    if (n.objects.empty()) return out;
    const std::vector<ObjectId> candidates = named_candidates(n, memory);
    if (candidates.empty()) return out;
    std::optional<ObjectId> target;
    if (by_vlm && seen) target = associate_by_vlm(n, candidates, memory, *seen, out);
    if (target) {
      d.decided_by = ActionSource::kVlm;
    } else {
      // Without a rule the verb says nothing of the state; the rules association still ranks.
      target = associate_by_rules(n, rule, candidates, memory);
      if (!target) return out;
    }
    d.object_ids = {*target};
    if (const auto r = named_receptacle(n, *target, memory)) d.object_ids.push_back(*r);
  }

  std::optional<ObjectState> state;
  if (by_vlm && seen) state = state_by_vlm(n, d.object_ids.front(), memory, *seen, out);
  if (state) {
    d.state_by = ActionSource::kVlm;
  } else if (rule) {
    state = rule;
  } else {
    out.notes.push_back("no rule for the verb '" + n.verb + "'");
    return out;
  }
  d.state = *state;
  if (d.decided_by == ActionSource::kAgent) d.success = validate(n, memory, seen, out);
  out.action = d;
  return out;
}

}  // namespace pom::actions
