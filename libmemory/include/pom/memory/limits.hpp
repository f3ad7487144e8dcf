#pragma once
// The bounds every input path holds a frame, a detection, a pose and a name to, in one place:
// the dataset reader (pom::io, pom_offline, pom_replay --dataset, pom_record --import), the IDL
// conversions of the node graph (nodes/common/convert.cpp) and the engine's own checks
// (validate_frame, Memory::prepare). Anything past a bound is refused with an InputError that
// names the bound; nothing is truncated silently.

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace pom {

//! Detections in one frame. A frame with more is refused as a whole (an open-vocabulary
//! detector gives tens to hundreds; thousands would be a broken or hostile source).
constexpr std::size_t kMaxDetectionsPerFrame = 4096;
//! Bytes of a category name (an object noun: "mug", "kitchen cabinet"), also of a narration's
//! object noun and of each category an entry has votes for.
constexpr std::size_t kMaxCategoryBytes = 128;
//! Distinct categories an entry may hold votes for (each is a detection's category).
constexpr std::size_t kMaxCategoryVotes = 1024;

//! Image width and height, pixels, and their product: 8192 per side, 4096 x 4096 in all (a 4K
//! or 12-megapixel camera fits). Intrinsics, image files and image messages are held to it.
constexpr int kMaxImageSide = 8192;
constexpr std::int64_t kMaxImagePixels = std::int64_t(4096) * 4096;

//! Pose bounds. A quaternion read from a file must have norm 1 within this (it is then
//! normalised); a rotation matrix must satisfy |RᵀR − I| <= this (max coefficient) and det R > 0.
//! The real TUM sequences and the simulator's poses are unit to better than 1e-4.
constexpr double kMaxRotationError = 1e-3;
//! |t| of a camera-to-world translation, metres: a building or a campus, not the orbit of the
//! moon. A larger one is a unit mistake (millimetres) or garbage, and would overflow the
//! spatial grid.
constexpr double kMaxTranslationM = 1e4;

//! Bounds of an action of the action buffer (a narration is one sentence).
constexpr std::size_t kMaxActionText = 1024;   //!< bytes of ActionRecord::narration
constexpr std::size_t kMaxActionVerb = 64;     //!< bytes of ActionRecord::verb
constexpr std::size_t kMaxActionObjects = 16;  //!< ActionRecord::object_ids, narration nouns
//! Bytes of the reason kept with a refused update id (longer ones are cut).
constexpr std::size_t kMaxRefusalReason = 4096;

//! Throws InputError "<what>: category '<first bytes>...' has N bytes (at most 128)". The
//! message never holds more than the first 32 bytes of the name.
void check_category_length(std::string_view category, const std::string& what);
//! The same, and "<what>: category is empty" for an empty one.
void check_category(std::string_view category, const std::string& what);
//! Throws InputError "<what> is WxH (at most 8192 per side and 16777216 pixels)" when a side
//! is <= 0 or a bound is passed.
void check_image_size(std::int64_t width, std::int64_t height, const std::string& what);
//! Throws InputError "N detections in one frame (at most 4096)".
void check_detection_count(std::size_t n);
//! `s` cut to its first `n` bytes with "..." when longer: for quoting input in a message.
std::string quote_start(std::string_view s, std::size_t n = 32);

}  // namespace pom
