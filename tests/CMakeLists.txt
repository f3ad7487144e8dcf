include(GoogleTest)
set(POM_SHARED_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH
    "Folder with the real TUM RGB-D fixtures (tests skip when absent)")

# One executable per unit-test file: tests/unit/<concept>_test.cpp.
file(GLOB POM_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/*_test.cpp)
foreach(src ${POM_UNIT_TESTS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE pom_memory pom_sim_core GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    POM_SHARED_DATA_DIR="${POM_SHARED_DATA_DIR}" POM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endforeach()

# A lifting node written only against the IDL (swap_lifting_node_test).
add_executable(alt_lifting integration/alt_lifting.cpp)
target_link_libraries(alt_lifting PRIVATE pom_idl)

file(GLOB POM_INTEGRATION_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/integration/*_test.cpp)
foreach(src ${POM_INTEGRATION_TESTS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE pom_memory pom_sim_core GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    POM_SHARED_DATA_DIR="${POM_SHARED_DATA_DIR}" POM_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    POM_BINARY_DIR="${CMAKE_BINARY_DIR}")
  target_link_libraries(${name} PRIVATE nlohmann_json::nlohmann_json pom_node_common SQLite::SQLite3)
  # Integration tests run the real executables.
  add_dependencies(${name} pom_offline pom_demo_scene pom_eval pom_memory_owner pom_detector pom_lifting
                   pom_reid pom_relations pom_replay alt_lifting pom_record
                   pom_test_publisher pom_launch pom_vlm_state)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endforeach()

if(POM_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
