# pom::tools: the perception tools of Appendix F over the memory (no DDS, no HTTP): what the
# tool server (nodes/tool_server) serves and the tests call directly.
add_library(pom_tools STATIC src/action_tools.cpp src/object_index.cpp src/text_match.cpp src/toolbox.cpp src/vqa.cpp)
add_library(pom::tools ALIAS pom_tools)
set_target_properties(pom_tools PROPERTIES EXPORT_NAME tools)
target_include_directories(pom_tools PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(pom_tools PUBLIC pom_memory pom_llm nlohmann_json::nlohmann_json
                      PRIVATE pom_warnings)
