# pom::actions: the VLM-based memory update of Appendix D (narration -> objects by an LLM,
# association and STATE by a VLM over the frame with id markers, validation of the agent's own
# actions), with the built-in rules of pom::memory as the fallback of every step. Kept out of
# pom_memory, which does not depend on pom::llm.
add_library(pom_actions STATIC src/action_decider.cpp)
add_library(pom::actions ALIAS pom_actions)
set_target_properties(pom_actions PROPERTIES EXPORT_NAME actions)
target_include_directories(pom_actions PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(pom_actions PUBLIC pom_memory pom_llm
                      PRIVATE nlohmann_json::nlohmann_json pom_warnings)
