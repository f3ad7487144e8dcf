# The message contracts, compiled by idlc into one static C library (compiled once).
idlc_generate(TARGET pom_idl_generated FILES ${CMAKE_CURRENT_SOURCE_DIR}/pom.idl
              DEFAULT_EXTENSIBILITY final)
# The generated pom.c / pom.h go straight into pom_idl (idlc_generate's interface target would
# carry build-tree source paths into the installed package).
get_target_property(POM_IDL_SOURCES pom_idl_generated INTERFACE_SOURCES)
add_library(pom_idl STATIC ${POM_IDL_SOURCES})
add_library(pom::idl ALIAS pom_idl)
set_target_properties(pom_idl PROPERTIES EXPORT_NAME idl)
target_link_libraries(pom_idl PUBLIC CycloneDDS::ddsc)
target_include_directories(pom_idl PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/pom/idl>)
install(FILES ${CMAKE_CURRENT_SOURCE_DIR}/pom.idl DESTINATION ${POM_DATA_SUBDIR}/idl)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/pom.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/pom/idl)
