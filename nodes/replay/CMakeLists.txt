add_executable(pom_replay main.cpp)
target_link_libraries(pom_replay PRIVATE pom_node_common)
