# libFuzzer targets (clang only; POM_BUILD_FUZZERS=ON). tests/fuzz/run_fuzzers.sh configures a
# clang build with -fsanitize=fuzzer-no-link,address,undefined for the whole tree, builds these and
# runs each for a bounded time from the seeds pom_fuzz_seeds writes.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "POM_BUILD_FUZZERS needs clang (CMAKE_CXX_COMPILER=clang++)")
endif()

function(pom_add_fuzzer name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(${name} PRIVATE POM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
endfunction()

pom_add_fuzzer(fuzz_config pom_memory)
pom_add_fuzzer(fuzz_dataset pom_io)
pom_add_fuzzer(fuzz_recording pom_recording)
pom_add_fuzzer(fuzz_idl pom_recording)

add_executable(pom_fuzz_seeds make_fuzz_seeds.cpp)
target_link_libraries(pom_fuzz_seeds PRIVATE pom_recording pom_test_support)
set_target_properties(pom_fuzz_seeds PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
