add_executable(pom_tool_server main.cpp tool_service.cpp http_front.cpp)
target_link_libraries(pom_tool_server PRIVATE pom_node_common pom_tools pom_llm PkgConfig::HTTPLIB
                      pom_warnings)
