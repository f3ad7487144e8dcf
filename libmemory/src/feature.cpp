#include "pom/memory/feature.hpp"

#include <cmath>
#include <string>

#include "pom/memory/errors.hpp"

namespace pom {
namespace {

void check_comparable(const Feature& a, const Feature& b) {
  if (a.model != b.model) {
    throw FeatureModelMismatch("cannot compare a feature of model '" + a.model +
                               "' with one of model '" + b.model + "'");
  }
  if (a.values.size() != b.values.size()) {
    throw FeatureModelMismatch("features of model '" + a.model + "' have sizes " +
                               std::to_string(a.values.size()) + " and " +
                               std::to_string(b.values.size()));
  }
}

}  // namespace

double cosine(const Feature& a, const Feature& b) {
  if (a.empty() || b.empty()) {
    throw InputError("cosine of an empty feature (models '" + a.model + "', '" + b.model + "')");
  }
  check_comparable(a, b);
  double dot = 0, na = 0, nb = 0;
  for (std::size_t i = 0; i < a.values.size(); ++i) {
    dot += double(a.values[i]) * b.values[i];
    na += double(a.values[i]) * a.values[i];
    nb += double(b.values[i]) * b.values[i];
  }
  if (na <= 0 || nb <= 0) return 0.0;
  return dot / std::sqrt(na * nb);
}

void blend_into(Feature& x, const Feature& y, double r) {
  if (y.empty()) return;
  if (x.empty()) {
    x = y;
    return;
  }
  check_comparable(x, y);
  const float keep = float(1.0 - r), take = float(r);
  for (std::size_t i = 0; i < x.values.size(); ++i) {
    x.values[i] = keep * x.values[i] + take * y.values[i];
  }
}

void check_finite(const Feature& f, const char* what) {
  for (float v : f.values) {
    if (!std::isfinite(v)) {
      throw InputError(std::string(what) + " (model '" + f.model + "') has a non-finite value");
    }
  }
}

}  // namespace pom
