#pragma once
// Base64 (RFC 4648, standard alphabet, with padding), for the data URLs of chat images.

#include <string>
#include <string_view>

namespace pom::llm {

std::string base64_encode(std::string_view bytes);

}  // namespace pom::llm
