# pom::node: the node runtime. DDS RAII, QoS profiles, the topic registry, IDL <-> engine
# conversions, options, health, the node runner, claims of the domain and the owner client.
add_library(pom_node_common STATIC claim.cpp claim_topic.cpp convert.cpp dds.cpp node.cpp
            owner_client.cpp pipeline.cpp runner.cpp security.cpp topic_registry.cpp)
add_library(pom::node ALIAS pom_node_common)
set_target_properties(pom_node_common PROPERTIES EXPORT_NAME node)
target_include_directories(pom_node_common PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/pom/node>)
target_link_libraries(pom_node_common PUBLIC pom_memory pom_options pom_idl CycloneDDS::ddsc
                      yaml-cpp Threads::Threads PRIVATE pom_warnings)
