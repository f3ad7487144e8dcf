# The message contracts, compiled by idlc into one static C library (compiled once).
idlc_generate(TARGET pom_idl_generated FILES ${CMAKE_CURRENT_SOURCE_DIR}/pom.idl
              DEFAULT_EXTENSIBILITY final)
add_library(pom_idl STATIC ${CMAKE_CURRENT_SOURCE_DIR}/pom_idl.c)
target_link_libraries(pom_idl PRIVATE pom_idl_generated PUBLIC CycloneDDS::ddsc)
target_include_directories(pom_idl PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
