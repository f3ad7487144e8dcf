find_package(benchmark REQUIRED)
add_executable(bench_update bench_update.cpp)
target_link_libraries(bench_update PRIVATE pom_memory pom_sim_core benchmark::benchmark)
