# Recordings (recording.hpp: DDS samples as CDR in an LCM event log) and the recorder.
# LCM ships no CMake config and its pkg-config file needs glib.
find_path(LCM_INCLUDE_DIR lcm/eventlog.h REQUIRED)
find_library(LCM_LIBRARY lcm REQUIRED)
# zlib's crc32: the checksum of every sample (recording format version 2).
find_package(ZLIB REQUIRED)

add_library(pom_recording STATIC recording.cpp raw_dds.cpp)
target_include_directories(pom_recording PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${LCM_INCLUDE_DIR})
target_link_libraries(pom_recording PUBLIC pom_node_common ${LCM_LIBRARY}
                      nlohmann_json::nlohmann_json PRIVATE ZLIB::ZLIB pom_warnings)

add_executable(pom_record main.cpp)
target_link_libraries(pom_record PRIVATE pom_recording pom_io pom_warnings)
