#pragma once
// Visual feature vectors (OBJ / DINO / CTX feat of Appendix A). A feature carries the name of
// the model that produced it; comparing features of two models is an error, never a number.

#include <string>
#include <vector>

namespace pom {

struct Feature {
  std::string model;          //!< e.g. "builtin_color_v1", "onnx:clip-vit-b32"
  std::vector<float> values;  //!< not necessarily unit length after averaging

  bool empty() const { return values.empty(); }
  bool operator==(const Feature& o) const { return model == o.model && values == o.values; }
};

//! Cosine similarity. Throws FeatureModelMismatch when the models or sizes differ, InputError
//! when either is empty. A zero vector has similarity 0 with everything.
double cosine(const Feature& a, const Feature& b);

//! x <- (1 - r) x + r y (the moving average of Appendix C). An empty `x` becomes `y`.
//! Throws FeatureModelMismatch when both are set and their models differ.
void blend_into(Feature& x, const Feature& y, double r);

//! Throws InputError naming `what` if a value is not finite.
void check_finite(const Feature& f, const char* what);

}  // namespace pom
