# pom::llm: an OpenAI-compatible chat-completions client, a client of POM's tool server and the
# ReAct agent loop of Appendix F. Plain C++ over HTTP (cpp-httplib); no DDS, no engine.
add_library(pom_llm STATIC src/base64.cpp src/chat.cpp src/endpoint.cpp
            src/openai_chat_client.cpp src/react.cpp src/tool_client.cpp)
add_library(pom::llm ALIAS pom_llm)
set_target_properties(pom_llm PROPERTIES EXPORT_NAME llm)
target_include_directories(pom_llm PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# httplib stays in the two client .cpp files: it never reaches a public header.
target_link_libraries(pom_llm PUBLIC pom_options nlohmann_json::nlohmann_json
                      PRIVATE PkgConfig::HTTPLIB Threads::Threads pom_warnings)
