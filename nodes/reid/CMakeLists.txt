add_executable(pom_reid main.cpp)
target_link_libraries(pom_reid PRIVATE pom_node_common pom_warnings)
