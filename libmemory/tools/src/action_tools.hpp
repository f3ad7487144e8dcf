#pragma once
// Private to pom::tools: the tool over the action buffer of Appendix D (list_actions), kept out
// of toolbox.cpp, which holds the perception tools.

#include <nlohmann/json.hpp>

#include "pom/tools/toolbox.hpp"

namespace pom::tools {

//! list_actions(object_id = -1, since_s = -1, limit = 50): the recorded actions, oldest first,
//! optionally only those naming `object_id` and those at or after `since_s` (seconds of the
//! stamp clock), the newest `limit` of them. From Memory::actions() of sources.objects; a
//! replica keeps none, so when it is empty and sources.store is set they are read from the
//! store's actions table. `args` are checked against the spec already.
ToolResult list_actions(const nlohmann::json& args, const ToolSources& sources);

}  // namespace pom::tools
