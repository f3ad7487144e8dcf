find_package(benchmark REQUIRED)
add_executable(bench_update bench_update.cpp)
set_target_properties(bench_update PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(bench_update PRIVATE pom_memory pom_test_support benchmark::benchmark
                      pom_warnings)
