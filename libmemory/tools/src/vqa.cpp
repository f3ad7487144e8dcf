#include "vqa.hpp"

#include <opencv2/imgproc.hpp>
#include <sstream>

#include "pom/llm/chat.hpp"

namespace pom::tools {
namespace {

bool has_word(const std::vector<std::string>& words, const char* w) {
  return std::find(words.begin(), words.end(), w) != words.end();
}

std::string name_of(const ObjectEntry& e) { return e.category + " " + std::to_string(e.id); }

std::string where_of(const ObjectEntry& e, const Memory& memory) {
  std::string s;
  for (const RelatedObject& r : e.related) {
    if (r.relation != Relation::kOn && r.relation != Relation::kIn) continue;
    const ObjectEntry* o = memory.find(r.other_id);
    if (o) s += (s.empty() ? "" : " and ") + std::string(to_string(r.relation)) + " " + name_of(*o);
  }
  const Eigen::Vector3d c = e.box.center();
  std::ostringstream p;
  p.setf(std::ios::fixed);
  p.precision(2);
  p << "at (" << c.x() << ", " << c.y() << ", " << c.z() << ")";
  return s.empty() ? p.str() : s + ", " + p.str();
}

std::string describe(const ObjectEntry& e, const Memory& memory, const TextMatcher& m) {
  std::string colour = m.colour_name_of(e.obj_feat);
  std::string s = (colour.empty() ? "" : colour + " ") + name_of(e);
  if (e.state != ObjectState::kNormal) s += " (" + std::string(to_string(e.state)) + ")";
  for (const RelatedObject& r : e.related) {
    if (r.relation != Relation::kOn && r.relation != Relation::kIn) continue;
    const ObjectEntry* o = memory.find(r.other_id);
    if (o) s += " " + std::string(to_string(r.relation)) + " " + name_of(*o);
  }
  return s;
}

// The object the question is about: object_vqa's subject, else the one whose category the
// question names best (ties: the first).
const ObjectEntry* named_object(const VqaContext& ctx) {
  if (ctx.object) return ctx.object;
  const ObjectEntry* best = nullptr;
  double best_score = 0;
  for (const ObjectEntry* e : ctx.objects) {
    const double s = ctx.matcher.category_score(ctx.question, e->category);
    if (s > best_score) {
      best_score = s;
      best = e;
    }
  }
  return best_score >= 1 ? best : nullptr;
}

}  // namespace

VqaReply ask_vlm(llm::ChatBackend& vlm, const VqaContext& ctx, const std::string& jpeg) {
  llm::ChatRequest req;
  req.temperature = 0;
  req.max_tokens = 512;
  std::string prompt =
      ctx.object ? "The object asked about is inside the red box. First describe that object and "
                   "its surroundings, then answer the question.\n"
                 : "First describe the image, then answer the question.\n";
  prompt +=
      "Reply in exactly this form:\nDescription: <one or two sentences>\nAnswer to the "
      "question: <the answer>\n\nQuestion: " +
      ctx.question;
  req.messages.push_back({"user", prompt, {llm::ChatImage{"image/jpeg", jpeg}}});
  const llm::ChatReply reply = vlm.complete(req);
  VqaReply v;
  const std::string& t = reply.text;
  const std::string kAnswer = "Answer to the question:";
  const std::string kDescription = "Description:";
  const auto a = t.find(kAnswer);
  const auto d = t.find(kDescription);
  auto trim = [](std::string s) {
    const auto b = s.find_first_not_of(" \t\r\n");
    const auto e = s.find_last_not_of(" \t\r\n");
    return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
  };
  if (a == std::string::npos) {
    // A VLM that ignored the format: its whole reply is the answer.
    v.answer = trim(t);
    v.description = d == std::string::npos ? "" : trim(t.substr(d + kDescription.size()));
    return v;
  }
  v.answer = trim(t.substr(a + kAnswer.size()));
  const std::size_t from = d == std::string::npos || d > a ? 0 : d + kDescription.size();
  v.description = trim(t.substr(from, a - from));
  return v;
}

VqaReply answer_from_memory(const VqaContext& ctx) {
  VqaReply v;
  std::string listed;
  for (const ObjectEntry* e : ctx.objects) {
    listed += (listed.empty() ? "" : ", ") + describe(*e, ctx.memory, ctx.matcher);
  }
  if (ctx.object) {
    const Eigen::Vector3d size = ctx.object->box.extent();
    std::ostringstream s;
    s.setf(std::ios::fixed);
    s.precision(2);
    s << "The memory holds " << listed << ", about " << size.x() << " x " << size.y() << " x "
      << size.z() << " m, " << where_of(*ctx.object, ctx.memory) << ".";
    v.description = s.str();
  } else {
    v.description = listed.empty() ? "The memory knows no object in " + ctx.subject + "."
                                   : "In " + ctx.subject + " the memory sees " + listed + ".";
  }

  const std::vector<std::string> q = words_of(ctx.question);
  const ObjectEntry* target = named_object(ctx);
  if (has_word(q, "how") && (has_word(q, "many") || has_word(q, "much"))) {
    // "How many mugs": count the objects of the category the question names.
    std::map<std::string, int> counts;
    for (const ObjectEntry* e : ctx.objects) {
      if (ctx.matcher.category_score(ctx.question, e->category) >= 1) ++counts[e->category];
    }
    if (!counts.empty()) {
      std::string a;
      for (const auto& [cat, n] : counts)
        a += (a.empty() ? "" : ", ") + std::to_string(n) + " " + cat;
      v.answer = a + ".";
      return v;
    }
    if (!ctx.object) {
      v.answer = "0: the memory sees none in " + ctx.subject + ".";
      return v;
    }
  }
  if (target && (has_word(q, "color") || has_word(q, "colored"))) {
    const std::string colour = ctx.matcher.colour_name_of(target->obj_feat);
    if (!colour.empty()) {
      v.answer = "The " + target->category + " is " + colour + ".";
      return v;
    }
  }
  if (target && (has_word(q, "open") || has_word(q, "closed") || has_word(q, "close") ||
                 has_word(q, "state"))) {
    v.answer = "The " + name_of(*target) + " is " +
               (target->state == ObjectState::kClose ? std::string("closed")
                                                     : std::string(to_string(target->state))) +
               ".";
    return v;
  }
  if (target && (has_word(q, "where") || has_word(q, "location"))) {
    v.answer = "The " + name_of(*target) + " is " + where_of(*target, ctx.memory) + ".";
    return v;
  }
  if (target && has_word(q, "what") &&
      (has_word(q, "object") || has_word(q, "thi") || has_word(q, "this") ||
       has_word(q, "category"))) {
    v.answer = "It is a " + target->category + ".";
    return v;
  }
  v.needs_vlm = true;
  v.answer =
      "This question needs a VLM to look at the image, and none is configured (vlm.base_url); "
      "the memory alone cannot answer it.";
  return v;
}

double projected_score(const Aabb& box, const Pose& pose, const Intrinsics& K,
                       std::vector<cv::Point2d>& corners) {
  corners.clear();
  int inside = 0;
  double min_u = 1e18, min_v = 1e18, max_u = -1e18, max_v = -1e18;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d w(i & 1 ? box.max.x() : box.min.x(), i & 2 ? box.max.y() : box.min.y(),
                            i & 4 ? box.max.z() : box.min.z());
    const Eigen::Vector3d c = pose.to_camera(w);
    if (c.z() <= 1e-3) {
      corners.emplace_back(-1, -1);
      continue;
    }
    const double u = K.fx * c.x() / c.z() + K.cx, v = K.fy * c.y() / c.z() + K.cy;
    corners.emplace_back(u, v);
    inside += u >= 0 && v >= 0 && u < K.width && v < K.height;
    min_u = std::min(min_u, u);
    max_u = std::max(max_u, u);
    min_v = std::min(min_v, v);
    max_v = std::max(max_v, v);
  }
  if (inside == 0) return 0;
  const double w =
      std::clamp(max_u, 0.0, double(K.width)) - std::clamp(min_u, 0.0, double(K.width));
  const double h =
      std::clamp(max_v, 0.0, double(K.height)) - std::clamp(min_v, 0.0, double(K.height));
  return std::max(0.0, w) * std::max(0.0, h) * inside / 8.0;
}

void draw_box(cv::Mat& bgr, const std::vector<cv::Point2d>& c) {
  if (c.size() != 8) return;
  const cv::Scalar kRed(0, 0, 255);
  for (int a = 0; a < 8; ++a) {
    for (int bit : {1, 2, 4}) {
      const int b = a | bit;
      if (b == a) continue;
      if (c[a].x < 0 && c[a].y < 0) continue;  // behind the camera
      if (c[b].x < 0 && c[b].y < 0) continue;
      cv::line(bgr, c[a], c[b], kRed, 2, cv::LINE_AA);
    }
  }
}

}  // namespace pom::tools
