add_executable(pom_detector main.cpp)
target_link_libraries(pom_detector PRIVATE pom_node_common)
