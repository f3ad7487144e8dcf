#include "pom/tools/text_match.hpp"

#include <algorithm>
#include <cctype>
#include <map>
#include <opencv2/core.hpp>
#include <set>

namespace pom::tools {
namespace {

// Plural to singular, enough for category names ("mugs", "boxes", "shelves", "glasses").
std::string singular(std::string w) {
  if (w.size() > 4 && w.compare(w.size() - 3, 3, "ves") == 0)
    return w.substr(0, w.size() - 3) + "f";
  if (w.size() > 4 && w.compare(w.size() - 3, 3, "ies") == 0)
    return w.substr(0, w.size() - 3) + "y";
  for (const char* end : {"ches", "shes", "sses", "xes"}) {
    const std::size_t n = std::char_traits<char>::length(end);
    if (w.size() > n + 1 && w.compare(w.size() - n, n, end) == 0) return w.substr(0, w.size() - 2);
  }
  if (w.size() > 3 && w.back() == 's' && w[w.size() - 2] != 's' && w[w.size() - 2] != 'u') {
    w.pop_back();
  }
  return w;
}

// Words that name the same thing (both directions; singular spelling).
const std::map<std::string, std::vector<std::string>>& synonyms() {
  static const std::map<std::string, std::vector<std::string>> table = {
      {"fridge", {"refrigerator"}},
      {"refrigerator", {"fridge"}},
      {"sofa", {"couch"}},
      {"couch", {"sofa"}},
      {"tv", {"television"}},
      {"television", {"tv"}},
      {"phone", {"cellphone", "smartphone"}},
      {"cup", {"mug"}},
      {"mug", {"cup"}},
      {"bin", {"trash", "garbage"}},
      {"laptop", {"computer"}},
      {"monitor", {"screen", "display"}},
  };
  return table;
}

// sRGB of the colour words (CSS / X11 values).
struct NamedColour {
  const char* name;
  int r, g, b;
};
constexpr NamedColour kColours[] = {
    {"red", 200, 30, 30},     {"orange", 240, 140, 20}, {"yellow", 235, 215, 40},
    {"green", 40, 160, 60},   {"blue", 40, 80, 200},    {"purple", 130, 50, 160},
    {"pink", 240, 150, 180},  {"brown", 120, 75, 40},   {"black", 20, 20, 20},
    {"white", 240, 240, 240}, {"gray", 128, 128, 128},
};

// The categories that make each kind of room (the simulator's and common indoor ones).
const std::map<std::string, std::vector<std::string>>& rooms() {
  static const std::map<std::string, std::vector<std::string>> table = {
      {"kitchen",
       {"fridge", "refrigerator", "counter", "oven", "stove", "microwave", "sink", "dishwasher",
        "kettle", "toaster", "teapot", "milk", "juice", "cheese", "yogurt", "cereal box",
        "dining table"}},
      {"living room",
       {"sofa", "couch", "tv", "television", "coffee table", "armchair", "tv stand", "remote",
        "bookshelf"}},
      {"bedroom", {"bed", "wardrobe", "nightstand", "dresser", "pillow", "closet"}},
      {"office", {"desk", "monitor", "keyboard", "laptop", "office chair", "printer", "mouse"}},
      {"bathroom", {"toilet", "bathtub", "shower", "towel", "sink"}},
      {"dining room", {"dining table", "chair"}},
  };
  return table;
}

bool contains_all(const std::vector<std::string>& hay, const std::vector<std::string>& needles) {
  for (const std::string& n : needles) {
    if (std::find(hay.begin(), hay.end(), n) == hay.end()) return false;
  }
  return !needles.empty();
}

}  // namespace

std::vector<std::string> words_of(const std::string& text) {
  std::vector<std::string> out;
  std::string w;
  auto flush = [&] {
    if (!w.empty()) out.push_back(singular(w));
    w.clear();
  };
  for (unsigned char c : text) {
    if (std::isalnum(c)) {
      w.push_back(char(std::tolower(c)));
    } else {
      flush();
    }
  }
  flush();
  for (std::string& word : out) {
    if (word == "grey") word = "gray";
    if (word == "colour") word = "color";
  }
  return out;
}

TextMatcher::TextMatcher() {
  const auto encoder = make_encoder(EncoderConfig::builtin("builtin_color"));
  colour_model_ = encoder->model_name();
  for (const NamedColour& c : kColours) {
    // A patch the size of a typical crop, uniform: what a plain object of that colour gives.
    const cv::Mat patch(64, 64, CV_8UC3, cv::Scalar(c.b, c.g, c.r));
    colours_.push_back({c.name, encoder->encode(patch)});
  }
}

double TextMatcher::category_score(const std::string& query, const std::string& category) const {
  const std::vector<std::string> q = words_of(query);
  const std::vector<std::string> cat = words_of(category);
  if (cat.empty()) return 0;
  int found = 0;
  for (const std::string& w : cat) {
    bool hit = std::find(q.begin(), q.end(), w) != q.end();
    if (!hit) {
      const auto it = synonyms().find(w);
      if (it != synonyms().end()) {
        for (const std::string& s : it->second)
          hit = hit || std::find(q.begin(), q.end(), s) != q.end();
      }
    }
    found += hit;
  }
  return double(found) / double(cat.size());
}

std::vector<std::string> TextMatcher::colours_in(const std::string& query) const {
  std::vector<std::string> out;
  for (const std::string& w : words_of(query)) {
    for (const Colour& c : colours_) {
      if (c.name == w && std::find(out.begin(), out.end(), w) == out.end()) out.push_back(w);
    }
  }
  return out;
}

const Feature* TextMatcher::colour_feature(const std::string& name) const {
  for (const Colour& c : colours_) {
    if (c.name == name) return &c.feature;
  }
  return nullptr;
}

std::string TextMatcher::colour_name_of(const Feature& obj_feat, double min_cosine,
                                        double margin) const {
  if (obj_feat.model != colour_model_ || obj_feat.empty()) return "";
  double best = -1, second = -1;
  std::string name;
  for (const Colour& c : colours_) {
    if (c.feature.values.size() != obj_feat.values.size()) return "";
    const double s = cosine(c.feature, obj_feat);
    if (s > best) {
      second = best;
      best = s;
      name = c.name;
    } else if (s > second) {
      second = s;
    }
  }
  return best >= min_cosine && best - second >= margin ? name : "";
}

std::vector<std::string> TextMatcher::room_categories(const std::string& query) const {
  const std::vector<std::string> q = words_of(query);
  std::set<std::string> out;
  for (const auto& [room, categories] : rooms()) {
    if (contains_all(q, words_of(room))) out.insert(categories.begin(), categories.end());
  }
  return {out.begin(), out.end()};
}

}  // namespace pom::tools
