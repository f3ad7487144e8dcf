# Recordings (recording.hpp: DDS samples as CDR in an LCM event log) and the recorder.
# LCM ships no CMake config and its pkg-config file needs glib (BUILD_NOTES.md).
find_path(LCM_INCLUDE_DIR lcm/eventlog.h REQUIRED)
find_library(LCM_LIBRARY lcm REQUIRED)

# The topic table lives with the node runtime (nodes/common/topic_registry.*); it is compiled
# here so that pom_node_common stays as it is.
add_library(pom_recording STATIC recording.cpp raw_dds.cpp
            ${CMAKE_SOURCE_DIR}/nodes/common/topic_registry.cpp)
target_include_directories(pom_recording PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${LCM_INCLUDE_DIR})
target_link_libraries(pom_recording PUBLIC pom_node_common ${LCM_LIBRARY}
                      nlohmann_json::nlohmann_json)

add_executable(pom_record main.cpp)
target_link_libraries(pom_record PRIVATE pom_recording)

# A publisher of known samples for the recording round-trip test (tests/integration).
add_executable(pom_test_publisher test_publisher.cpp)
target_link_libraries(pom_test_publisher PRIVATE pom_recording)
