add_executable(pom_monitor main.cpp)
target_link_libraries(pom_monitor PRIVATE pom_node_common)
