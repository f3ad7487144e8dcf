#include "pom/memory/limits.hpp"

#include "pom/memory/errors.hpp"

namespace pom {

std::string quote_start(std::string_view s, std::size_t n) {
  return s.size() <= n ? std::string(s) : std::string(s.substr(0, n)) + "...";
}

void check_category(std::string_view category, const std::string& what) {
  if (category.empty()) throw InputError(what + ": category is empty");
  check_category_length(category, what);
}

void check_category_length(std::string_view category, const std::string& what) {
  if (category.size() > kMaxCategoryBytes) {
    throw InputError(what + ": category '" + quote_start(category) + "' has " +
                     std::to_string(category.size()) + " bytes (at most " +
                     std::to_string(kMaxCategoryBytes) + ")");
  }
}

void check_image_size(std::int64_t width, std::int64_t height, const std::string& what) {
  if (width <= 0 || height <= 0 || width > kMaxImageSide || height > kMaxImageSide ||
      width * height > kMaxImagePixels) {
    throw InputError(what + " is " + std::to_string(width) + "x" + std::to_string(height) +
                     " (at most " + std::to_string(kMaxImageSide) + " per side and " +
                     std::to_string(kMaxImagePixels) + " pixels)");
  }
}

void check_detection_count(std::size_t n) {
  if (n > kMaxDetectionsPerFrame) {
    throw InputError(std::to_string(n) + " detections in one frame (at most " +
                     std::to_string(kMaxDetectionsPerFrame) + ")");
  }
}

}  // namespace pom
