# Installs POM as a CMake package (find_package(pom) -> pom::memory, pom::io, ...), its
# executables, headers, config/ and idl/. Included from the top-level CMakeLists.txt.
include(CMakePackageConfigHelpers)

set(POM_PACKAGE_TARGETS pom_warnings pom_options pom_memory pom_io pom_evaluation pom_simulator
    pom_idl pom_node_common)
install(TARGETS ${POM_PACKAGE_TARGETS} EXPORT pomTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS pom_memory_owner pom_detector pom_lifting pom_reid pom_relations pom_vlm_state
                pom_monitor pom_record pom_replay pom_offline pom_eval pom_sim_eval pom_sim pom_sim_bench
                pom_appearance_eval pom_launch
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(PROGRAMS ${CMAKE_SOURCE_DIR}/launch_scripts/make_certs.sh DESTINATION ${CMAKE_INSTALL_BINDIR}
        RENAME pom_make_certs)

foreach(dir libmemory/include libmemory/io/include libmemory/eval/include
            libmemory/options/include sim/include)
  install(DIRECTORY ${CMAKE_SOURCE_DIR}/${dir}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endforeach()
install(DIRECTORY ${CMAKE_SOURCE_DIR}/nodes/common/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/pom/node
        FILES_MATCHING PATTERN "*.hpp")
install(DIRECTORY ${CMAKE_SOURCE_DIR}/config/ DESTINATION ${POM_DATA_SUBDIR}/config)

install(EXPORT pomTargets NAMESPACE pom:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/pom)
configure_package_config_file(${CMAKE_SOURCE_DIR}/libmemory/cmake/pomConfig.cmake.in
  ${CMAKE_BINARY_DIR}/pomConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/pom
  PATH_VARS POM_DATA_SUBDIR)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/pomConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/pomConfig.cmake ${CMAKE_BINARY_DIR}/pomConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/pom)
