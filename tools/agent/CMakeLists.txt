# pom_agent: asks the LLM (any OpenAI-compatible endpoint) a question about the memory through
# the tool server, with the ReAct loop of Appendix F (pom::llm).
add_library(pom_agent_cli STATIC agent_cli.cpp)
target_include_directories(pom_agent_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pom_agent_cli PUBLIC pom_llm pom_options PRIVATE pom_warnings)

add_executable(pom_agent main.cpp)
target_link_libraries(pom_agent PRIVATE pom_agent_cli pom_warnings)
install(TARGETS pom_agent RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES agent.example.yaml DESTINATION ${POM_DATA_SUBDIR})
