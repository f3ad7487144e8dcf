add_executable(pom_replay main.cpp pacing.cpp recording_replay.cpp)
target_link_libraries(pom_replay PRIVATE pom_node_common pom_recording pom_io pom_warnings)
