#include "pom/llm/chat.hpp"

namespace pom::llm {

const char* to_string(ChatError::Kind kind) {
  switch (kind) {
    case ChatError::Kind::kConnection:
      return "connection";
    case ChatError::Kind::kTimeout:
      return "timeout";
    case ChatError::Kind::kHttp:
      return "http";
    case ChatError::Kind::kMalformed:
      return "malformed";
    case ChatError::Kind::kConfig:
      return "config";
  }
  return "?";
}

}  // namespace pom::llm
