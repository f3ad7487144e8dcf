#include "pom/tools/toolbox.hpp"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>
#include <unordered_map>

#include "action_tools.hpp"
#include "pom/llm/chat.hpp"
#include "pom/memory/errors.hpp"
#include "pom/tools/object_index.hpp"
#include "vqa.hpp"

namespace pom::tools {

using nlohmann::json;

namespace {

std::string fixed(double v, int digits = 2) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(digits);
  s << v;
  return s.str();
}

json vec_json(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

std::string position_text(const Eigen::Vector3d& v) {
  return "(" + fixed(v.x()) + ", " + fixed(v.y()) + ", " + fixed(v.z()) + ")";
}

double seconds(StampNs s) { return double(s) * 1e-9; }

// ---- argument reading ----------------------------------------------------------------------

const ToolSpec& spec_of(const std::string& name) {
  for (const ToolSpec& s : Toolbox::specs()) {
    if (s.name == name) return s;
  }
  std::string known;
  for (const ToolSpec& s : Toolbox::specs()) known += (known.empty() ? "" : ", ") + s.name;
  throw ToolError(404, "unknown tool '" + name + "' (tools: " + known + ")");
}

// The arguments checked against the spec: every key known, every value of its type, required
// ones present; defaults filled in.
json checked_args(const ToolSpec& spec, const json& args) {
  if (!args.is_object()) throw ToolError(400, spec.name + ": arguments must be a JSON object");
  json out = json::object();
  for (const auto& item : args.items()) {
    const std::string& key = item.key();
    const json& value = item.value();
    const auto p = std::find_if(spec.params.begin(), spec.params.end(),
                                [&](const ParamSpec& ps) { return ps.name == key; });
    if (p == spec.params.end()) {
      std::string known;
      for (const ParamSpec& ps : spec.params) known += (known.empty() ? "" : ", ") + ps.name;
      throw ToolError(400, spec.name + ": unknown argument '" + key +
                               "' (arguments: " + (known.empty() ? "none" : known) + ")");
    }
    bool ok = value.is_null() && !p->default_value.is_null();
    if (p->type == "string") ok = ok || value.is_string();
    if (p->type == "integer") ok = ok || value.is_number_integer();
    if (p->type == "number") ok = ok || value.is_number();
    if (p->type == "boolean") ok = ok || value.is_boolean();
    if (p->type == "array") ok = ok || value.is_array();
    // An id given as "12" (LLMs quote numbers) is accepted for integer arguments.
    if (!ok && p->type == "integer" && value.is_string()) {
      const std::string& s = value.get_ref<const std::string&>();
      char* end = nullptr;
      const long long v = std::strtoll(s.c_str(), &end, 10);
      if (!s.empty() && end && *end == '\0') {
        out[key] = v;
        continue;
      }
    }
    if (!ok) throw ToolError(400, spec.name + ": argument '" + key + "' must be a " + p->type);
    out[key] = value.is_null() ? p->default_value : value;
  }
  for (const ParamSpec& p : spec.params) {
    if (out.contains(p.name)) continue;
    if (p.default_value.is_null()) {
      throw ToolError(400, spec.name + ": argument '" + p.name + "' is required");
    }
    out[p.name] = p.default_value;
  }
  return out;
}

// A text argument, trimmed. LLM agents quote their inputs (Appendix F: "Use double quotes"), so
// one pair of surrounding quotes is dropped too; quotes inside are kept (SQL needs them).
std::string text_arg(const json& args, const char* key, const std::string& tool) {
  std::string s = args.at(key).get<std::string>();
  const auto first = s.find_first_not_of(" \t\r\n");
  const auto last = s.find_last_not_of(" \t\r\n");
  s = first == std::string::npos ? "" : s.substr(first, last - first + 1);
  if (s.size() >= 2 && (s.front() == '"' || s.front() == '\'') && s.back() == s.front()) {
    s = s.substr(1, s.size() - 2);
  }
  if (s.empty()) throw ToolError(400, tool + ": argument '" + key + "' is empty");
  constexpr std::size_t kMaxText = 4096;  // a query, not a document
  if (s.size() > kMaxText) throw ToolError(400, tool + ": argument '" + key + "' is too long");
  return s;
}

}  // namespace

// ---- the tools -----------------------------------------------------------------------------

struct Toolbox::Call {
  const Toolbox& box;
  const ToolSources& src;
  const ToolboxConfig& cfg;
  const TextMatcher& matcher;
  mutable std::shared_ptr<const ObjectIndex> ix;  // made on first use

  const ObjectIndex& index() const {
    if (!ix) {
      memory();  // 503 when there is none
      ix = box.index_of(src);
    }
    return *ix;
  }

  const Memory& memory() const {
    if (!src.objects) throw ToolError(503, "the memory is not available yet");
    return *src.objects;
  }
  const StoreReader& store(const std::string& tool) const {
    if (!src.store) {
      throw ToolError(503, tool + " needs the memory owner's store (tool server: set `store`)");
    }
    return *src.store;
  }
  const std::vector<FrameRecord>& frames() const {
    static const std::vector<FrameRecord> none;
    return src.frames ? *src.frames : none;
  }

  // Objects the tools speak of: confirmed and absent ones (tentative only when configured).
  bool listed(const ObjectEntry& e) const {
    return cfg.include_tentative || e.status != TrackStatus::kTentative;
  }
  bool present(const ObjectEntry& e) const { return e.status != TrackStatus::kAbsent; }

  const ObjectEntry& object(std::int64_t id, const std::string& tool) const {
    const ObjectEntry* e = memory().find(id);
    if (!e || !listed(*e)) {
      throw ToolError(404, tool + ": object " + std::to_string(id) + " is not in the memory");
    }
    return *e;
  }

  std::string name_of(const ObjectEntry& e) const {
    return e.category + " " + std::to_string(e.id);
  }

  // "red mug on table 1", from the memory alone (the built-in caption).
  std::string caption(const ObjectEntry& e) const {
    std::string c;
    const std::string colour = matcher.colour_name_of(e.obj_feat);
    if (!colour.empty()) c = colour + " ";
    c += e.category;
    if (e.state != ObjectState::kNormal) c += " (" + std::string(to_string(e.state)) + ")";
    for (const RelatedObject& r : e.related) {
      if (r.relation != Relation::kOn && r.relation != Relation::kIn) continue;
      const ObjectEntry* o = memory().find(r.other_id);
      if (o) c += std::string(" ") + std::string(to_string(r.relation)) + " " + name_of(*o);
    }
    if (e.status == TrackStatus::kAbsent) c += ", no longer where it was last seen";
    return c;
  }

  json summary(const ObjectEntry& e) const {
    json rel = json::array();
    for (const RelatedObject& r : e.related) {
      rel.push_back({{"relation", to_string(r.relation)}, {"object_id", r.other_id}});
    }
    return {
        {"object_id", e.id},
        {"category", e.category},
        {"state", to_string(e.state)},
        {"status", to_string(e.status)},
        {"dynamic", e.dynamic},
        {"center", vec_json(e.box.center())},
        {"size", vec_json(e.box.extent())},
        {"volume", e.box.volume()},
        {"related", rel},
        {"first_seen",
         {{"frame_id", e.first_seen_frame}, {"stamp_s", seconds(e.first_seen_stamp)}}},
        {"last_seen", {{"frame_id", e.last_seen_frame}, {"stamp_s", seconds(e.last_seen_stamp)}}},
        {"caption", caption(e)}};
  }

  // ---- scores ------------------------------------------------------------------------------

  //! The text feature of `text` when a text model is configured and its features live in the
  //! space of `model` (the feature model of the slot compared with).
  std::optional<Feature> text_feature(const std::string& text, const std::string& model) const {
    if (!box.text_ || box.text_->model_name() != model) return std::nullopt;
    return box.text_->encode(text);
  }

  // How well `text` names a category, computed once per category and call: a memory holds
  // thousands of objects but a few dozen categories.
  struct CategoryScores {
    const TextMatcher& matcher;
    const std::string& text;
    std::unordered_map<std::string, double> cache;
    double operator()(const std::string& category) {
      const auto it = cache.find(category);
      if (it != cache.end()) return it->second;
      return cache[category] = matcher.category_score(text, category);
    }
  };

  // The text feature per feature model of the index (computed once per model and call;
  // nullopt: no text model for that space, the built-in matcher is used).
  struct TextFeatures {
    const Call& call;
    const ObjectIndex& index;
    const std::string& text;
    std::vector<std::optional<std::optional<Feature>>> by_model;
    const std::optional<Feature>& operator()(std::int32_t model) {
      if (by_model.empty()) by_model.resize(index.models.size());
      auto& slot = by_model[std::size_t(model)];
      if (!slot) slot = call.text_feature(text, index.models[std::size_t(model)]);
      return *slot;
    }
  };

  // A per-category score of the index, computed on first use (a memory holds thousands of
  // objects but a few dozen categories).
  struct PerCategory {
    std::vector<double> value;
    std::function<double(const std::string&)> score;
    const ObjectIndex& index;
    double operator()(std::int32_t c) {
      if (value.empty()) value.assign(index.categories.size(), std::nan(""));
      double& v = value[std::size_t(c)];
      if (std::isnan(v)) v = score(index.categories[std::size_t(c)]);
      return v;
    }
  };

  using Scored = std::vector<std::pair<double, const ObjectEntry*>>;

  // The `limit` best of `scored`, best first; ties in id order.
  static void keep_best(Scored& scored, std::size_t limit) {
    auto better = [](const auto& a, const auto& b) {
      return a.first != b.first ? a.first > b.first : a.second->id < b.second->id;
    };
    if (scored.size() > limit) {
      std::partial_sort(scored.begin(), scored.begin() + std::ptrdiff_t(limit), scored.end(),
                        better);
      scored.resize(limit);
    } else {
      std::sort(scored.begin(), scored.end(), better);
    }
  }

  // Appearance (text vs OBJ feat), in id order: CLIP cosine when the text model matches the
  // features, otherwise the built-in: category words, colour, and the categories of related
  // objects.
  Scored appearance_scores(const std::string& text) const {
    const ObjectIndex& x = index();
    Scored scored;
    TextFeatures clip{*this, x, text, {}};
    // "mug on the desk": the object is named before the first relation word, its support or
    // container after it. A text without one ("red mug") is all head.
    const std::pair<std::string, std::string> parts = split_at_relation(text);
    const std::string& head = parts.first;  // a reference the lambdas below may capture
    const std::string& around = parts.second.empty() ? text : parts.second;
    PerCategory names{{}, [&](const std::string& c) { return matcher.category_score(head, c); }, x};
    PerCategory context_names{
        {}, [&](const std::string& c) { return matcher.category_score(around, c); }, x};
    std::vector<std::pair<const Feature*, std::int32_t>> patches;  // colour, its model in x
    for (const std::string& c : matcher.colours_in(head)) {
      if (const Feature* f = matcher.colour_feature(c)) {
        const std::int32_t m = x.model_index(f->model);
        if (m != ObjectIndex::kNone) patches.emplace_back(f, m);
      }
    }
    // When the text names a category the memory has ("red mug"), only objects it names are
    // candidates and colour ranks them; otherwise ("something red") colour alone decides.
    bool names_a_category = false;
    for (std::size_t c = 0; c < x.categories.size() && !names_a_category; ++c) {
      names_a_category = x.category_listed[c] && names(std::int32_t(c)) > 0;
    }
    // Weights: the category decides, colour ranks objects of a category (and alone, "something
    // red", finds coloured objects), a named support or container breaks the remaining ties.
    constexpr double kColourWeight = 0.5, kRelationWeight = 0.25;
    for (std::size_t i = 0; i < x.entries.size(); ++i) {
      const ObjectEntry& e = *x.entries[i];
      const std::int32_t model = x.obj_model[i];
      if (model != ObjectIndex::kNone) {
        if (const std::optional<Feature>& t = clip(model)) {
          const double s = cosine(*t, e.obj_feat);
          if (s >= cfg.clip_threshold) scored.emplace_back(s, &e);
          continue;
        }
      }
      const double cat = names(x.category[i]);
      if (names_a_category && cat == 0) continue;
      double colour = 0;
      for (const auto& [patch, patch_model] : patches) {
        if (model == patch_model && e.obj_feat.values.size() == patch->values.size()) {
          colour = std::max(colour, std::max(0.0, cosine(*patch, e.obj_feat)));
        }
      }
      if (cat == 0 && colour == 0) continue;
      double rel = 0;
      for (std::uint32_t j = x.related_begin[i]; j < x.related_begin[i + 1]; ++j) {
        rel = std::max(rel, context_names(x.related_category[j]));
      }
      scored.emplace_back(cat + kColourWeight * colour + kRelationWeight * rel, &e);
    }
    return scored;
  }

  Scored appearance(const std::string& text, std::size_t limit) const {
    Scored scored = appearance_scores(text);
    keep_best(scored, limit);
    return scored;
  }

  // (head, context) of a text split at the first relation word; context "" when there is none.
  static std::pair<std::string, std::string> split_at_relation(const std::string& text) {
    static const char* kRelationWords[] = {"on", "in",   "inside", "under", "near",  "beside",
                                           "by", "next", "from",   "at",    "behind"};
    std::istringstream in(text);
    std::string word, head, context;
    bool after = false;
    while (in >> word) {
      std::string lower;
      for (unsigned char c : word) lower.push_back(char(std::tolower(c)));
      if (!after && !head.empty()) {
        for (const char* r : kRelationWords) after = after || lower == r;
      }
      std::string& part = after ? context : head;
      part += (part.empty() ? "" : " ") + word;
    }
    return {head, context};
  }

  // Environment (text vs CTX feat), the `limit` best: CLIP cosine when possible; built-in:
  // nearness to objects the text names, or to the objects that make the room it names.
  Scored environment(const std::string& text, std::size_t limit) const {
    const ObjectIndex& x = index();
    Scored scored;
    TextFeatures clip{*this, x, text, {}};
    // A room's category must be named whole by the object's ("office chair" is not any chair).
    const std::vector<std::string> room = matcher.room_categories(text);
    // The anchor weight of a category: 1 for a category of the named room, else how well the
    // text names it.
    PerCategory anchor_weight{{},
                              [&](const std::string& category) {
                                for (const std::string& c : room) {
                                  if (matcher.category_score(category, c) >= 1) return 1.0;
                                }
                                return matcher.category_score(text, category);
                              },
                              x};
    std::vector<std::size_t> builtin;                        // entries scored by the built-in
    std::map<double, std::vector<Eigen::Vector3d>> anchors;  // centres by weight
    for (std::size_t i = 0; i < x.entries.size(); ++i) {
      if (!x.present[i]) continue;
      if (x.ctx_model[i] != ObjectIndex::kNone) {
        if (const std::optional<Feature>& t = clip(x.ctx_model[i])) {
          // CLIP scores keep VideoAgent's threshold.
          const double s = cosine(*t, x.entries[i]->ctx_feat);
          if (s >= cfg.clip_threshold) scored.emplace_back(s, x.entries[i]);
          continue;
        }
      }
      builtin.push_back(i);
      const double w = anchor_weight(x.category[i]);
      if (w >= 0.5) anchors[w].push_back(x.centre[i]);
    }
    // Each object takes the best w exp(-d^2 / 2 sigma^2) over the anchors within the radius where
    // it still reaches environment_min_score. Anchors of one weight give their best through the
    // nearest of them, found in a grid: a few lookups per object, not one per anchor.
    const double two_sigma2 = 2 * cfg.environment_sigma_m * cfg.environment_sigma_m;
    const double radius = std::sqrt(two_sigma2 * std::log(1 / cfg.environment_min_score));
    std::vector<std::pair<double, NearestGrid>> by_weight;  // log w, its anchors
    for (auto& [w, centres] : anchors) {
      by_weight.emplace_back(std::log(w), NearestGrid(std::move(centres), radius));
    }
    if (!by_weight.empty()) {
      for (std::size_t i : builtin) {
        double best = -std::numeric_limits<double>::infinity();
        for (const auto& [log_w, grid] : by_weight) {
          const double d2 = grid.nearest_squared(x.centre[i]);
          if (std::isfinite(d2)) best = std::max(best, log_w - d2 / two_sigma2);
        }
        const double s = std::exp(best);  // 0 when no anchor is near
        if (s >= cfg.environment_min_score) scored.emplace_back(s, x.entries[i]);
      }
    }
    keep_best(scored, limit);
    return scored;
  }

  int k_of(const json& args) const {
    const int k = args.at("k").get<int>();
    if (k < 1 || k > cfg.max_k) {
      throw ToolError(400, "argument 'k' must be in [1, " + std::to_string(cfg.max_k) + "]");
    }
    return k;
  }

  // ---- tools -------------------------------------------------------------------------------

  ToolResult query_db(const json& args) const {
    const std::string sql = text_arg(args, "sql", "query_db");
    std::vector<std::vector<std::string>> rows;
    try {
      rows = store("query_db").query(sql, cfg.max_rows, cfg.max_query_seconds);
    } catch (const InputError& e) {
      throw ToolError(400, std::string("query_db: ") + e.what());
    } catch (const StoreError& e) {
      throw ToolError(503, std::string("query_db: ") + e.what());
    }
    json columns = rows.empty() ? json::array() : json(rows.front());
    json data = json::array();
    std::string note;
    std::ostringstream text;
    text << "[";
    // More than max_rows rows: the last one is the store's note of the cut.
    const bool cut = rows.size() > cfg.max_rows + 1;
    for (std::size_t i = 1; i < rows.size(); ++i) {
      if (cut && i + 1 == rows.size()) {
        note = rows[i][0];
        break;
      }
      data.push_back(rows[i]);
      text << (i > 1 ? ", " : "") << "(";
      for (std::size_t j = 0; j < rows[i].size(); ++j) {
        text << (j ? ", " : "") << rows[i][j];
      }
      text << (rows[i].size() == 1 ? ",)" : ")");
    }
    text << "]";
    if (!note.empty()) text << " " << note;
    json r = {{"columns", columns}, {"rows", data}, {"row_count", data.size()}};
    if (!note.empty()) r["note"] = note;
    return {r, text.str()};
  }

  // The top k of `scored` as the two retrieval tools answer: a summary per object and the
  // paper's sentence, each object labelled by its caption (appearance) or category.
  ToolResult retrieval_result(const std::string& q, int k,
                              const std::vector<std::pair<double, const ObjectEntry*>>& scored,
                              bool appearance_tool) const {
    json hits = json::array();
    std::string list;
    for (const auto& [s, e] : scored) {
      if (int(hits.size()) == k) break;
      json h = summary(*e);
      h["score"] = s;
      const std::string label =
          appearance_tool ? h["caption"].get<std::string>() : e->category;  // caption made once
      list += (list.empty() ? "" : ", ") + std::to_string(e->id) + ": '" + label + "'";
      hits.push_back(std::move(h));
    }
    std::string text;
    if (appearance_tool) {
      text = hits.empty() ? "No object satisfies '" + q + "'."
                          : "The objects that satisfy '" + q + "' are " + list + ".";
    } else {
      text = hits.empty() ? "No object is in the environment '" + q + "'."
                          : "The objects in the environment '" + q + "' are " + list + ".";
    }
    return {{{"query", q}, {"method", method(appearance_tool)}, {"objects", hits}}, text};
  }

  ToolResult retrieve_by_appearance(const json& args) const {
    const std::string q = text_arg(args, "text", "retrieve_objects_by_appearance");
    const int k = k_of(args);
    return retrieval_result(q, k, appearance(q, std::size_t(k)), true);
  }

  ToolResult retrieve_by_environment(const json& args) const {
    const std::string q = text_arg(args, "text", "retrieve_objects_by_environment");
    const int k = k_of(args);
    return retrieval_result(q, k, environment(q, std::size_t(k)), false);
  }

  std::string method(bool appearance) const {
    if (box.text_) return "text model " + box.text_->model_name();
    return appearance ? "built-in: category words, colour descriptor, related categories"
                      : "built-in: distance to the objects the text names (or its room's)";
  }

  ToolResult temporal_loc(const json& args) const {
    const std::string q = text_arg(args, "text", "temporal_loc");
    const auto& fr = frames();
    // Score of a frame: CLIP text vs its CTX feature when the model matches; otherwise the
    // best appearance score of the objects visible in it (more matching objects first on ties).
    const ObjectIndex& x = index();
    std::vector<double> object_score(x.entries.size(), std::nan(""));  // per entry; NaN: no match
    for (const auto& [s, e] : appearance_scores(q)) object_score[std::size_t(x.slot(e->id))] = s;
    std::vector<std::tuple<double, int, std::size_t>> scored;  // score, matches, index
    std::optional<Feature> clip;
    bool clip_tried = false;
    for (std::size_t i = 0; i < fr.size(); ++i) {
      const FrameRecord& f = fr[i];
      if (!f.ctx_feat.empty() && !clip_tried) {
        clip = text_feature(q, f.ctx_feat.model);
        clip_tried = true;
      }
      if (clip && f.ctx_feat.model == clip->model) {
        scored.emplace_back(cosine(*clip, f.ctx_feat), 0, i);
        continue;
      }
      double best = 0;
      int matches = 0;
      for (ObjectId id : f.visible_ids) {
        const std::int32_t slot = x.slot(id);
        if (slot == ObjectIndex::kNone || std::isnan(object_score[std::size_t(slot)])) continue;
        best = std::max(best, object_score[std::size_t(slot)]);
        ++matches;
      }
      if (best > 0) scored.emplace_back(best, matches, i);
    }
    std::stable_sort(scored.begin(), scored.end(), [](const auto& a, const auto& b) {
      return std::get<0>(a) != std::get<0>(b) ? std::get<0>(a) > std::get<0>(b)
                                              : std::get<1>(a) > std::get<1>(b);
    });
    std::set<FrameId> keyframes;
    if (src.store) {
      for (FrameId id : src.store->keyframe_ids()) keyframes.insert(id);
    }
    json out = json::array();
    std::vector<StampNs> taken;
    std::string ids;
    const auto gap = StampNs(cfg.temporal_min_gap_s * 1e9);
    // Best first, at least `gap` apart; a short video with fewer such moments fills the rest
    // with the next best frames.
    std::vector<bool> used(scored.size(), false);
    std::vector<std::size_t> order;
    for (int pass = 0; pass < 2; ++pass) {
      for (std::size_t j = 0; j < scored.size(); ++j) {
        if (int(order.size()) == cfg.temporal_results) break;
        if (used[j]) continue;
        const StampNs stamp = fr[std::get<2>(scored[j])].stamp;
        if (pass == 0 && std::any_of(taken.begin(), taken.end(),
                                     [&](StampNs t) { return std::llabs(t - stamp) < gap; })) {
          continue;
        }
        used[j] = true;
        taken.push_back(stamp);
        order.push_back(j);
      }
    }
    std::sort(order.begin(), order.end());  // by score again
    for (std::size_t j : order) {
      const auto& [s, m, i] = scored[j];
      const FrameRecord& f = fr[i];
      out.push_back({{"frame_id", f.frame_id},
                     {"stamp_s", seconds(f.stamp)},
                     {"score", s},
                     {"keyframe", keyframes.count(f.frame_id) > 0},
                     {"camera", vec_json(f.pose.t)},
                     {"visible_ids", f.visible_ids}});
      ids += (ids.empty() ? "" : ", ") + std::to_string(f.frame_id);
    }
    const std::string text = out.empty() ? "No frame matches '" + q + "'."
                                         : "The most relevant frame indices are [" + ids + "]";
    return {{{"query", q}, {"method", method(true)}, {"frames", out}}, text};
  }

  ToolResult spatial_loc(const json& args) const {
    const std::string q = text_arg(args, "text", "spatial_loc");
    auto scored = environment(q, std::size_t(std::max(0, cfg.spatial_top_objects)));
    // Appendix F clusters "objects that have strong CTX similarities": those within
    // spatial_strong_fraction of the best score. Weak matches (objects a room away from what the
    // text names) would otherwise outweigh a few strong ones by their number.
    if (!scored.empty()) {
      const double strong = cfg.spatial_strong_fraction * scored.front().first;
      scored.erase(std::find_if(scored.begin(), scored.end(),
                                [&](const auto& p) { return p.first < strong; }),
                   scored.end());
    }
    // DBSCAN with min_samples 1 is single-linkage clustering at radius eps: grow each cluster
    // from a seed through every point within eps of a member. At most spatial_top_objects
    // points, so the quadratic scan is cheaper than building a tree.
    const std::size_t n = scored.size();
    std::vector<int> label(n, -1);
    int clusters = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (label[i] >= 0) continue;
      label[i] = clusters;
      std::vector<std::size_t> todo = {i};
      while (!todo.empty()) {
        const std::size_t a = todo.back();
        todo.pop_back();
        for (std::size_t b = 0; b < n; ++b) {
          if (label[b] >= 0) continue;
          if (box_gap(*scored[a].second, *scored[b].second) <= cfg.cluster_eps_m) {
            label[b] = clusters;
            todo.push_back(b);
          }
        }
      }
      ++clusters;
    }
    struct Cluster {
      double score = 0;
      Eigen::Vector3d weighted = Eigen::Vector3d::Zero();
      std::vector<ObjectId> ids;
      std::set<std::string> categories;
    };
    std::vector<Cluster> cs(static_cast<std::size_t>(clusters));
    for (std::size_t i = 0; i < n; ++i) {
      Cluster& c = cs[std::size_t(label[i])];
      c.score += scored[i].first;
      c.weighted += scored[i].first * scored[i].second->box.center();
      c.ids.push_back(scored[i].second->id);
      c.categories.insert(scored[i].second->category);
    }
    std::stable_sort(cs.begin(), cs.end(),
                     [](const Cluster& a, const Cluster& b) { return a.score > b.score; });
    json out = json::array();
    std::string text;
    for (const Cluster& c : cs) {
      if (int(out.size()) == cfg.spatial_results) break;
      const Eigen::Vector3d centre = c.weighted / c.score;
      out.push_back({{"position", vec_json(centre)}, {"score", c.score}, {"object_ids", c.ids}});
      std::string cats;
      for (const std::string& s : c.categories) cats += (cats.empty() ? "" : ", ") + s;
      text += (text.empty() ? "" : "; ") + position_text(centre) + " near " + cats;
    }
    text = out.empty() ? "No place matches '" + q + "'."
                       : "The top-" + std::to_string(out.size()) + " positions for '" + q +
                             "' are " + text + ".";
    return {{{"query", q},
             {"method", method(false) + "; DBSCAN eps " + fixed(cfg.cluster_eps_m) +
                            " m, min_samples 1, clusters ranked by summed score"},
             {"positions", out}},
            text};
  }

  // Distance between two boxes (0 when they touch or overlap): furniture is clustered by
  // where its surfaces are, not by centres metres apart on a 2 m counter.
  static double box_gap(const ObjectEntry& a, const ObjectEntry& b) {
    const Eigen::Vector3d d = (a.box.min - b.box.max).cwiseMax(b.box.min - a.box.max).cwiseMax(0.0);
    return d.norm();
  }

  // ---- listings ----------------------------------------------------------------------------

  ToolResult list_objects(const json& args) const {
    const std::string category = args.at("category").get<std::string>();
    const std::string state = args.at("state").get<std::string>();
    const std::string relation = args.at("relation").get<std::string>();
    const std::int64_t related_to = args.at("related_to").get<std::int64_t>();
    const std::string presence = args.at("presence").get<std::string>();
    const json& region = args.at("region");
    const int limit = args.at("limit").get<int>();
    if (limit < 1 || limit > 100000)
      throw ToolError(400, "list_objects: 'limit' must be in [1, 100000]");
    std::optional<ObjectState> st;
    if (!state.empty()) {
      try {
        st = object_state_from_string(state);
      } catch (const InputError&) {
        throw ToolError(400, "list_objects: 'state' must be normal, open, close or in hand");
      }
    }
    std::optional<Relation> rel;
    if (!relation.empty()) {
      try {
        rel = relation_from_string(relation);
      } catch (const InputError&) {
        throw ToolError(400, "list_objects: 'relation' must be on, uphold, in or contain");
      }
    }
    if (presence != "any" && presence != "present" && presence != "absent") {
      throw ToolError(400, "list_objects: 'presence' must be any, present or absent");
    }
    std::optional<Aabb> box;
    if (!region.empty()) {
      if (region.size() != 6 ||
          !std::all_of(region.begin(), region.end(), [](const json& v) { return v.is_number(); })) {
        throw ToolError(
            400, "list_objects: 'region' must be [min_x, min_y, min_z, max_x, max_y, max_z]");
      }
      box = Aabb{{region[0].get<double>(), region[1].get<double>(), region[2].get<double>()},
                 {region[3].get<double>(), region[4].get<double>(), region[5].get<double>()}};
    }
    json out = json::array();
    std::string text;
    std::size_t total = 0;
    CategoryScores names{matcher, category, {}};
    for (const auto& [id, e] : memory().entries()) {
      if (!listed(e)) continue;
      if (!category.empty() && names(e.category) < 1 && e.category != category) {
        continue;
      }
      if (st && e.state != *st) continue;
      if (presence == "present" && !present(e)) continue;
      if (presence == "absent" && present(e)) continue;
      if (rel || related_to >= 0) {
        const bool hit =
            std::any_of(e.related.begin(), e.related.end(), [&](const RelatedObject& r) {
              return (!rel || r.relation == *rel) && (related_to < 0 || r.other_id == related_to);
            });
        if (!hit) continue;
      }
      if (box && !box->contains(e.box.center(), 0.0)) continue;
      ++total;
      if (int(out.size()) >= limit) continue;
      out.push_back(summary(e));
      text += (text.empty() ? "" : ", ") + std::to_string(e.id) + ": '" + caption(e) + "'";
    }
    text = total == 0 ? "No object matches."
                      : std::to_string(total) + " object" + (total == 1 ? "" : "s") + ": " + text +
                            (std::size_t(out.size()) < total ? ", ..." : "") + ".";
    return {{{"objects", out}, {"total", total}}, text};
  }

  ToolResult get_object(const json& args) const {
    const ObjectEntry& e = object(args.at("object_id").get<std::int64_t>(), "get_object");
    json r = summary(e);
    r["observation_count"] = e.observation_count;
    r["revision"] = e.revision;
    r["category_votes"] = e.category_votes;
    r["features"] = {
        {"obj", e.obj_feat.model}, {"dino", e.dino_feat.model}, {"ctx", e.ctx_feat.model}};
    std::string text = "Object " + std::to_string(e.id) + ": " + caption(e) + ", centre " +
                       position_text(e.box.center()) + ", size " + position_text(e.box.extent()) +
                       ", state " + std::string(to_string(e.state)) + ", seen from frame " +
                       std::to_string(e.first_seen_frame) + " to frame " +
                       std::to_string(e.last_seen_frame) + ".";
    if (src.store) {
      const std::vector<FrameId> f = src.store->frames_of(e.id);
      r["frames"] = {{"count", f.size()},
                     {"first", f.empty() ? json() : json(f.front())},
                     {"last", f.empty() ? json() : json(f.back())}};
      json history = json::array();
      std::string changes;
      for (const HistoryEvent& h : src.store->history_of(e.id)) {
        history.push_back({{"field", to_string(h.field)},
                           {"frame_id", h.frame},
                           {"stamp_s", seconds(h.stamp)},
                           {"value", h.value}});
        if (h.field != HistoryField::kBox) {
          changes += (changes.empty() ? "" : "; ") + std::string(to_string(h.field)) + " '" +
                     h.value + "' at frame " + std::to_string(h.frame);
        }
      }
      r["history"] = history;
      if (!changes.empty()) text += " History: " + changes + ".";
    }
    return {r, text};
  }

  ToolResult list_relations(const json& args) const {
    const std::int64_t only = args.at("object_id").get<std::int64_t>();
    if (only >= 0) object(only, "list_relations");
    json out = json::array();
    std::string text;
    for (const auto& [id, e] : memory().entries()) {
      if (!listed(e) || (only >= 0 && id != only)) continue;
      for (const RelatedObject& r : e.related) {
        const ObjectEntry* o = memory().find(r.other_id);
        if (!o) continue;
        out.push_back(
            {{"object_id", id}, {"relation", to_string(r.relation)}, {"other_id", r.other_id}});
        if (r.relation == Relation::kOn || r.relation == Relation::kIn || only >= 0) {
          text += (text.empty() ? "" : ", ") + name_of(e) + " " +
                  std::string(to_string(r.relation)) + " " + name_of(*o);
        }
      }
    }
    return {{{"relations", out}}, text.empty() ? "No relations." : text + "."};
  }

  ToolResult get_frame(const json& args) const {
    const FrameId id = args.at("frame_id").get<std::int64_t>();
    const FrameRecord* f = frame(id);
    if (!f)
      throw ToolError(404,
                      "get_frame: frame " + std::to_string(id) + " is not in the temporal memory");
    json vis = json::array();
    std::string text;
    for (ObjectId o : f->visible_ids) {
      const ObjectEntry* e = memory().find(o);
      if (!e || !listed(*e)) continue;
      vis.push_back({{"object_id", o}, {"category", e->category}});
      text += (text.empty() ? "" : ", ") + std::to_string(o) + ": '" + e->category + "'";
    }
    const bool key = src.store && src.store->keyframe(id).has_value();
    return {{{"frame_id", id},
             {"stamp_s", seconds(f->stamp)},
             {"camera", vec_json(f->pose.t)},
             {"visible", vis},
             {"keyframe", key}},
            "Frame " + std::to_string(id) + " at " + fixed(seconds(f->stamp)) + " s shows " +
                (text.empty() ? "no known object" : text) + "."};
  }

  const FrameRecord* frame(FrameId id) const {
    const auto& fr = frames();
    const auto it = std::lower_bound(
        fr.begin(), fr.end(), id, [](const FrameRecord& f, FrameId v) { return f.frame_id < v; });
    return it != fr.end() && it->frame_id == id ? &*it : nullptr;
  }

  // ---- Appendix G preconditions ------------------------------------------------------------

  const ObjectEntry* held() const {
    for (ObjectId id : memory().held_ids()) {
      const ObjectEntry* e = memory().find(id);
      if (e && e->state == ObjectState::kInHand) return e;
    }
    return nullptr;
  }

  ToolResult inventory(const json&) const {
    const ObjectEntry* h = held();
    if (!h) return {{{"in_hand", json()}}, "You have nothing in your hand."};
    return {{{"in_hand", summary(*h)}}, "You have " + name_of(*h) + " in your hand."};
  }

  static bool articulated_category(const TextMatcher& m, const std::string& category) {
    static const char* kArticulated[] = {"fridge",     "cabinet",  "drawer", "microwave", "oven",
                                         "dishwasher", "wardrobe", "closet", "door"};
    for (const char* a : kArticulated) {
      if (m.category_score(category, a) >= 1) return true;
    }
    return false;
  }

  ToolResult check_action(const json& args) const {
    std::string action = args.at("action").get<std::string>();
    std::transform(action.begin(), action.end(), action.begin(),
                   [](unsigned char c) { return char(std::toupper(c)); });
    const std::int64_t target_id = args.at("object_id").get<std::int64_t>();
    const std::int64_t receptacle_id = args.at("receptacle_id").get<std::int64_t>();
    const json& at = args.at("agent_position");
    Eigen::Vector3d agent;
    std::string agent_from;
    if (at.is_array() && at.size() == 3 &&
        std::all_of(at.begin(), at.end(), [](const json& v) { return v.is_number(); })) {
      agent = {at[0].get<double>(), at[1].get<double>(), at[2].get<double>()};
      agent_from = "given";
    } else if (!at.empty()) {
      throw ToolError(400, "check_action: 'agent_position' must be [x, y, z]");
    } else if (!frames().empty()) {
      agent = frames().back().pose.t;
      agent_from = "the camera at frame " + std::to_string(frames().back().frame_id);
    } else {
      throw ToolError(422, "check_action: no agent position given and no frame recorded");
    }
    auto reply = [&](bool ok, const std::string& msg, json extra = json::object()) {
      extra["action"] = action;
      extra["ok"] = ok;
      extra["message"] = msg;
      extra["agent_position"] = vec_json(agent);
      extra["agent_position_from"] = agent_from;
      return ToolResult{extra, msg};
    };
    auto find = [&](std::int64_t id) -> const ObjectEntry* {
      const ObjectEntry* e = memory().find(id);
      return e && listed(*e) && present(*e) ? e : nullptr;
    };
    auto distance = [&](const ObjectEntry& e) {
      // From the agent to the nearest point of the box: a 2 m counter is reachable at its end.
      const Eigen::Vector3d p = agent.cwiseMax(e.box.min).cwiseMin(e.box.max);
      return (p - agent).norm();
    };
    const ObjectEntry* in_hand = held();
    const std::string t = std::to_string(target_id);
    if (action == "PICK") {
      if (in_hand)
        return reply(false, "You have " + name_of(*in_hand) +
                                " in your hand currently. Cannot pick another object!");
      const ObjectEntry* e = find(target_id);
      if (!e) return reply(false, "Object " + t + " does not exist!");
      const double side = e->box.extent().maxCoeff();
      if (e->box.volume() > cfg.pickable_max_volume || side > cfg.pickable_max_side ||
          std::any_of(e->related.begin(), e->related.end(), [](const RelatedObject& r) {
            return r.relation == Relation::kUphold || r.relation == Relation::kContain;
          })) {
        return reply(false, name_of(*e) + " cannot be picked up!");
      }
      const double d = distance(*e);
      if (d > cfg.reach_m)
        return reply(false, name_of(*e) + " is too far away! (" + fixed(d) + " m)",
                     {{"distance", d}});
      return reply(true, "PICK " + name_of(*e) + " is possible.", {{"distance", d}});
    }
    if (action == "PLACE") {
      if (!in_hand)
        return reply(false, "You have no object in your hand! Cannot perform PLACE action.");
      const std::int64_t rid = receptacle_id >= 0 ? receptacle_id : target_id;
      const ObjectEntry* r = find(rid);
      if (!r) return reply(false, "Object " + std::to_string(rid) + " does not exist!");
      const Eigen::Vector3d size = r->box.extent();
      const bool receptacle = articulated_category(matcher, r->category) ||
                              size.x() * size.y() >= 4 * in_hand->box.extent().head<2>().prod();
      if (!receptacle || r->id == in_hand->id)
        return reply(false, name_of(*r) + " is not a receptacle!");
      const double d = distance(*r);
      if (d > cfg.reach_m)
        return reply(false, name_of(*r) + " is too far away! (" + fixed(d) + " m)",
                     {{"distance", d}});
      if (r->state == ObjectState::kClose) {
        return reply(
            false, "Cannot perform PLACE action because " + name_of(*r) + " is currently closed!");
      }
      // Free top area: the receptacle's footprint minus what stands on it.
      double used = 0;
      for (const auto& [id, o] : memory().entries()) {
        if (id == in_hand->id || !listed(o) || !present(o)) continue;
        for (const RelatedObject& rel : o.related) {
          if (rel.other_id == r->id && rel.relation == Relation::kOn)
            used += o.box.extent().head<2>().prod();
        }
      }
      const double free_area = size.x() * size.y() - used;
      const double need = in_hand->box.extent().head<2>().prod();
      if (!articulated_category(matcher, r->category) && free_area < need) {
        return reply(false, "Cannot place " + name_of(*in_hand) + " on " + name_of(*r) + "!",
                     {{"free_area", free_area}, {"needed_area", need}});
      }
      return reply(true, "PLACE " + name_of(*in_hand) + " on " + name_of(*r) + " is possible.",
                   {{"distance", d}, {"free_area", free_area}, {"needed_area", need}});
    }
    if (action == "OPEN" || action == "CLOSE") {
      const ObjectEntry* e = find(target_id);
      if (!e) return reply(false, "Object " + t + " does not exist!");
      if (!articulated_category(matcher, e->category) && e->state != ObjectState::kOpen &&
          e->state != ObjectState::kClose) {
        return reply(false, name_of(*e) + " is not an articulated receptacle!");
      }
      const double d = distance(*e);
      if (d > cfg.reach_m)
        return reply(false, name_of(*e) + " is too far away! (" + fixed(d) + " m)",
                     {{"distance", d}});
      if (action == "OPEN" && e->state == ObjectState::kOpen)
        return reply(false, name_of(*e) + " is already open!");
      if (action == "CLOSE" && e->state == ObjectState::kClose)
        return reply(false, name_of(*e) + " is already closed!");
      return reply(true, action + " " + name_of(*e) + " is possible.", {{"distance", d}});
    }
    throw ToolError(400, "check_action: 'action' must be PICK, PLACE, OPEN or CLOSE");
  }

  // ---- VQA ---------------------------------------------------------------------------------

  ToolResult frame_vqa(const json& args) const {
    const std::string question = text_arg(args, "question", "frame_vqa");
    const FrameId id = args.at("frame_id").get<std::int64_t>();
    const FrameRecord* f = frame(id);
    if (!f)
      throw ToolError(404,
                      "frame_vqa: frame " + std::to_string(id) + " is not in the temporal memory");
    std::vector<const ObjectEntry*> visible;
    for (ObjectId o : f->visible_ids) {
      const ObjectEntry* e = memory().find(o);
      if (e && listed(*e)) visible.push_back(e);
    }
    // The frame's keyframe, else the nearest kept one (keyframes are a cadence, not every frame).
    std::optional<Keyframe> key;
    FrameId key_id = -1;
    if (src.store) {
      key = src.store->keyframe(id);
      key_id = id;
      if (!key) {
        const std::vector<FrameId> ids = src.store->keyframe_ids();
        auto it = std::min_element(ids.begin(), ids.end(), [&](FrameId a, FrameId b) {
          return std::llabs(a - id) < std::llabs(b - id);
        });
        if (it != ids.end()) {
          key_id = *it;
          key = src.store->keyframe(key_id);
        }
      }
    }
    VqaContext ctx{question, visible, memory(), matcher, nullptr, ""};
    ctx.subject = "frame " + std::to_string(id) + " at " + fixed(seconds(f->stamp)) + " s";
    json r = {{"frame_id", id}, {"question", question}};
    if (key_id >= 0) r["keyframe_id"] = key_id;
    return answer(ctx, key ? &key->jpeg : nullptr, r, "frame_vqa");
  }

  ToolResult object_vqa(const json& args) const {
    const std::string question = text_arg(args, "question", "object_vqa");
    const ObjectEntry& e = object(args.at("object_id").get<std::int64_t>(), "object_vqa");
    json r = {{"object_id", e.id}, {"question", question}};
    std::string image;
    if (src.store && box.vlm_) {
      if (auto best = best_view(e)) {
        r["keyframe_id"] = best->first;
        image = best->second;
      }
    }
    VqaContext ctx{question, {&e}, memory(), matcher, &e, ""};
    ctx.subject = name_of(e);
    return answer(ctx, image.empty() ? nullptr : &image, r, "object_vqa");
  }

  // The keyframe where the object's projected box is largest and least cut by the border, with
  // the box drawn in red (the visual prompt of Appendix F's object captions).
  std::optional<std::pair<FrameId, std::string>> best_view(const ObjectEntry& e) const {
    const std::vector<FrameId> seen = src.store->frames_of(e.id);
    const std::vector<FrameId> keys = src.store->keyframe_ids();
    std::vector<FrameId> both;
    std::set_intersection(seen.begin(), seen.end(), keys.begin(), keys.end(),
                          std::back_inserter(both));
    double best = 0;
    FrameId best_id = -1;
    std::vector<cv::Point2d> best_corners;
    for (FrameId id : both) {
      const FrameRecord* f = frame(id);
      const std::optional<Keyframe> k = f ? src.store->keyframe(id) : std::nullopt;
      if (!k) continue;
      std::vector<cv::Point2d> corners;
      const double score = projected_score(e.box, f->pose, k->intrinsics, corners);
      if (score > best) {
        best = score;
        best_id = id;
        best_corners = corners;
      }
    }
    if (best_id < 0) return std::nullopt;
    const Keyframe k = *src.store->keyframe(best_id);
    cv::Mat img =
        cv::imdecode(cv::Mat(1, int(k.jpeg.size()), CV_8UC1, const_cast<char*>(k.jpeg.data())),
                     cv::IMREAD_COLOR);
    if (img.empty()) return std::nullopt;
    draw_box(img, best_corners);
    std::vector<unsigned char> bytes;
    cv::imencode(".jpg", img, bytes, {cv::IMWRITE_JPEG_QUALITY, 90});
    return std::make_pair(best_id, std::string(bytes.begin(), bytes.end()));
  }

  ToolResult answer(VqaContext& ctx, const std::string* jpeg, json r,
                    const std::string& tool) const {
    if (box.vlm_ && jpeg) {
      try {
        const auto t0 = std::chrono::steady_clock::now();
        // ask_vlm reads only the question and whether an object is asked about: nothing of
        // the sources is touched after this.
        VqaContext own{ctx.question, {}, ctx.memory, ctx.matcher, ctx.object, ctx.subject};
        if (src.release_before_vlm) src.release_before_vlm();
        const VqaReply v = ask_vlm(*box.vlm_, own, *jpeg);
        r["description"] = v.description;
        r["answer"] = v.answer;
        r["source"] = "vlm " + box.vlm_->name();
        r["vlm_seconds"] =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        return {r, "Description: " + v.description + "\nAnswer to the question: " + v.answer};
      } catch (const llm::ChatError& e) {
        throw ToolError(503, tool + ": the VLM failed: " + std::string(e.what()));
      }
    }
    const VqaReply v = answer_from_memory(ctx);
    r["description"] = v.description;
    r["answer"] = v.answer;
    r["source"] = box.vlm_ ? "memory (no keyframe for it)" : "memory (no VLM configured)";
    r["needs_vlm"] = v.needs_vlm;
    return {r, "Description: " + v.description + "\nAnswer to the question: " + v.answer};
  }
};

// ---- registry ------------------------------------------------------------------------------

const std::vector<ToolSpec>& Toolbox::specs() {
  auto p = [](std::string name, std::string type, std::string description, json def = nullptr) {
    return ParamSpec{std::move(name), std::move(type), std::move(description), std::move(def)};
  };
  static const std::vector<ToolSpec> table = {
      {"query_db",
       "Runs one read-only SQL statement over the memory's tables (Objects(object_id, category, "
       "volume), Objects_Frames(object_id, frame_id), object_details, object_relations, frames, "
       "object_history, ...) and returns the rows. Input: the SQL statement.",
       {p("sql", "string", "one SELECT statement")}},
      {"retrieve_objects_by_appearance",
       "Returns the objects whose appearance best matches a description (e.g. \"red mug\"), with "
       "their ids and captions. Input: the description.",
       {p("text", "string", "what the object looks like"), p("k", "integer", "results", 5)}},
      {"retrieve_objects_by_environment",
       "Returns the objects that are in a described environment (e.g. \"kitchen\", \"front "
       "door\"). Input: the description of the environment.",
       {p("text", "string", "the environment"), p("k", "integer", "results", 10)}},
      {"temporal_loc",
       "Returns the top-5 frame ids that match a description (e.g. \"when I open the fridge\"). "
       "Input: the description.",
       {p("text", "string", "what the frame shows")}},
      {"spatial_loc",
       "Returns the top-3 3D positions that match a place description (e.g. \"bedroom\"). Input: "
       "the description.",
       {p("text", "string", "the place")}},
      {"frame_vqa",
       "Describes a frame and answers a question about it. Input: (question, frame_id).",
       {p("question", "string", "the question"), p("frame_id", "integer", "the frame")},
       true},
      {"object_vqa",
       "Describes an object (its best view, box drawn) and answers a question about it. Input: "
       "(question, object_id).",
       {p("question", "string", "the question"), p("object_id", "integer", "the object")},
       true},
      {"list_objects",
       "Lists objects, optionally filtered by category, state (normal/open/close/in hand), "
       "relation (on/in/uphold/contain) to an object, presence (present/absent) or region.",
       {p("category", "string", "category words", ""), p("state", "string", "STATE", ""),
        p("relation", "string", "relation kind", ""),
        p("related_to", "integer", "the other object of the relation", -1),
        p("presence", "string", "any, present or absent", "any"),
        p("region", "array", "[min_x, min_y, min_z, max_x, max_y, max_z] metres", json::array()),
        p("limit", "integer", "objects listed at most", 100)}},
      {"get_object",
       "Everything the memory holds about one object: category, state, box, relations, the "
       "frames it was seen in and its history. Input: the object id.",
       {p("object_id", "integer", "the object")}},
      {"list_relations",
       "Lists the relations (on, in, uphold, contain) of one object or of all. Input: an object "
       "id or nothing.",
       {p("object_id", "integer", "the object (-1: all)", -1)}},
      {"get_frame",
       "What the memory knows of a frame: its time, camera position and the objects seen in it. "
       "Input: the frame id.",
       {p("frame_id", "integer", "the frame")}},
      {"inventory", "What the agent holds in hand.", {}},
      {"check_action",
       "Whether an embodied action (PICK, PLACE, OPEN, CLOSE) on an object is possible now, and "
       "why not. Input: (action, object_id[, receptacle_id]).",
       {p("action", "string", "PICK, PLACE, OPEN or CLOSE"),
        p("object_id", "integer", "the target (PLACE: the receptacle, or give receptacle_id)"),
        p("receptacle_id", "integer", "PLACE: the receptacle", -1),
        p("agent_position", "array", "[x, y, z]; default: the last camera position",
          json::array())}},
      {"list_actions",
       "Lists the recorded actions (the action buffer): when, the verb, the objects and the "
       "STATE it gave them, oldest first. Input: optionally an object id, a start time in "
       "seconds, a limit.",
       {p("object_id", "integer", "only actions on this object (-1: all)", -1),
        p("since_s", "number", "only actions at or after this time, s (-1: all)", -1),
        p("limit", "integer", "the newest this many", 50)}},
  };
  return table;
}

Toolbox::Toolbox(ToolboxConfig config, std::shared_ptr<const TextEncoder> text,
                 std::shared_ptr<llm::ChatBackend> vlm)
    : config_(config), text_(std::move(text)), vlm_(std::move(vlm)) {}

Toolbox::~Toolbox() = default;

std::shared_ptr<const ObjectIndex> Toolbox::index_of(const ToolSources& sources) const {
  if (sources.generation == 0)
    return ObjectIndex::build(*sources.objects, config_.include_tentative);
  std::lock_guard<std::mutex> lock(index_mu_);
  if (!index_ || index_memory_ != sources.objects || index_generation_ != sources.generation) {
    index_ = ObjectIndex::build(*sources.objects, config_.include_tentative);
    index_memory_ = sources.objects;
    index_generation_ = sources.generation;
  }
  return index_;
}

std::vector<std::string> Toolbox::categories(const Memory& memory) const {
  std::set<std::string> out;
  for (const auto& [id, e] : memory.entries()) {
    if (config_.include_tentative || e.status != TrackStatus::kTentative) out.insert(e.category);
  }
  return {out.begin(), out.end()};
}

ToolResult Toolbox::call(const std::string& name, const json& raw,
                         const ToolSources& sources) const {
  const ToolSpec& spec = spec_of(name);
  const json args = checked_args(spec, raw);
  const Call c{*this, sources, config_, matcher_, nullptr};
  try {
    if (name == "query_db") return c.query_db(args);
    if (name == "retrieve_objects_by_appearance") return c.retrieve_by_appearance(args);
    if (name == "retrieve_objects_by_environment") return c.retrieve_by_environment(args);
    if (name == "temporal_loc") return c.temporal_loc(args);
    if (name == "spatial_loc") return c.spatial_loc(args);
    if (name == "frame_vqa") return c.frame_vqa(args);
    if (name == "object_vqa") return c.object_vqa(args);
    if (name == "list_objects") return c.list_objects(args);
    if (name == "get_object") return c.get_object(args);
    if (name == "list_relations") return c.list_relations(args);
    if (name == "get_frame") return c.get_frame(args);
    if (name == "inventory") return c.inventory(args);
    if (name == "check_action") return c.check_action(args);
    if (name == "list_actions") return list_actions(args, sources);
  } catch (const ToolError&) {
    throw;
  } catch (const StoreError& e) {
    throw ToolError(503, name + ": " + e.what());
  } catch (const FeatureModelMismatch& e) {
    throw ToolError(422, name + ": " + e.what());
  } catch (const InputError& e) {
    throw ToolError(400, name + ": " + e.what());
  }
  throw ToolError(404, "unknown tool '" + name + "'");
}

}  // namespace pom::tools
