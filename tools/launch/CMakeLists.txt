# pom_launch: a node graph from a launch description (config/graph*.yaml), supervised.
add_executable(pom_launch main.cpp)
target_link_libraries(pom_launch PRIVATE pom_options yaml-cpp pom_warnings)
