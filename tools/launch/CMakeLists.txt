# pom_launch_file: a launch description (config/graph*.yaml) read and checked, and the supervisor
# of its processes; pom_launch: the program (a node graph from a description, supervised).
add_library(pom_launch_file STATIC launch_file.cpp supervisor.cpp)
target_include_directories(pom_launch_file PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pom_launch_file PUBLIC pom_options yaml-cpp PRIVATE pom_warnings)
add_executable(pom_launch main.cpp)
target_link_libraries(pom_launch PRIVATE pom_launch_file pom_options pom_warnings)
