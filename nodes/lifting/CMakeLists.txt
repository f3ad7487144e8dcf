add_executable(pom_lifting main.cpp)
target_link_libraries(pom_lifting PRIVATE pom_node_common)
