# The launcher: a node graph from a launch description (config/graph*.yaml), supervised.
add_executable(pom_launch main.cpp)
target_link_libraries(pom_launch PRIVATE yaml-cpp)
target_compile_definitions(pom_launch PRIVATE POM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
