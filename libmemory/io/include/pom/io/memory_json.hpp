#pragma once
// The memory as JSON (memory.json of pom_offline; the tools' listings; the browser view): a list
// of entries with id, category, state, min, max ([x, y, z]), relations, and bookkeeping fields.

#include <nlohmann/json.hpp>
#include <string>

#include "pom/memory/memory.hpp"

namespace pom {

//! One entry as memory_to_json lists it (metres, world frame).
nlohmann::ordered_json entry_to_json(const ObjectEntry& e);

//! `indent` < 0 gives one line. Tentative entries (seen too few times to be believed) are left
//! out unless `include_tentative`; absent ones are listed with "status": "absent".
std::string memory_to_json(const Memory& memory, int indent = 2, bool include_tentative = false);

}  // namespace pom
