#pragma once
// The built-in text side of retrieval, for memories without a text model (docs/tools.md,
// "Built-in text matching"). A query is matched against what the memory knows in words:
// categories (with a few synonyms and plurals), colour names (a colour word becomes the
// built-in colour descriptor of a patch of that colour, compared with the OBJ feature), and
// rooms (a room word stands for the categories that make a room what it is).

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pom/memory/feature.hpp"
#include "pom/memory/image_encoder.hpp"

namespace pom::tools {

//! Lower-case words of `text` (letters and digits; '_' and punctuation split), singular.
std::vector<std::string> words_of(const std::string& text);

class TextMatcher {
 public:
  TextMatcher();

  //! How well `query` names `category`: the share of the category's words found in the query
  //! (synonyms count), 0..1 ("red mug" vs "mug" = 1; "coffee table" vs "table" = 0.5 the other
  //! way round).
  double category_score(const std::string& query, const std::string& category) const;
  //! The colour words of `query` ("red", "dark blue" counts as "blue"), in lexicon spelling.
  std::vector<std::string> colours_in(const std::string& query) const;
  //! The built-in colour descriptor (builtin_color_v1) of a uniform patch of colour `name`;
  //! nullptr for an unknown name.
  const Feature* colour_feature(const std::string& name) const;
  //! The colour name whose patch is nearest `obj_feat`, when clear (cosine >= min_cosine and
  //! ahead of the second by `margin`); "" otherwise or for features of another model. The
  //! defaults are set on rendered plain objects: their own colour scores 0.5-0.8, shading
  //! makes brown and gray the usual runners-up (0.1-0.2 behind).
  std::string colour_name_of(const Feature& obj_feat, double min_cosine = 0.45,
                             double margin = 0.05) const;
  //! Categories that make the room or area named in `query` ("kitchen" -> fridge, counter, ...).
  //! Empty when the query names no room.
  std::vector<std::string> room_categories(const std::string& query) const;

  //! Model name of the colour features ("builtin_color_v1").
  const std::string& colour_model() const { return colour_model_; }

 private:
  struct Colour {
    std::string name;
    Feature feature;
  };
  std::vector<Colour> colours_;
  std::string colour_model_;
};

}  // namespace pom::tools
