# The node runtime: DDS RAII, QoS profiles, IDL <-> libmemory conversions, args, health.
add_library(pom_node_common STATIC dds.cpp convert.cpp node.cpp pipeline.cpp)
target_include_directories(pom_node_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pom_node_common PUBLIC pom_memory pom_idl CycloneDDS::ddsc yaml-cpp
                      Threads::Threads)
target_compile_definitions(pom_node_common PRIVATE POM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
