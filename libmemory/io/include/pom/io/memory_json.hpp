#pragma once
// The memory as JSON (memory.json of pom_offline; the tools' listings): a list of entries with
// id, category, state, min, max ([x, y, z]), relations, and bookkeeping fields.

#include <string>

#include "pom/memory/memory.hpp"

namespace pom {

//! `indent` < 0 gives one line.
std::string memory_to_json(const Memory& memory, int indent = 2);

}  // namespace pom
