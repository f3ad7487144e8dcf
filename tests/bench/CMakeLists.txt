find_package(benchmark REQUIRED)
add_executable(bench_update bench_update.cpp)
set_target_properties(bench_update PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(bench_update PRIVATE pom_memory pom_test_support benchmark::benchmark
                      pom_warnings)
# bench_tools: latency of every perception tool at 10,000 objects and 10,000 frames.
add_executable(bench_tools bench_tools.cpp)
set_target_properties(bench_tools PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(bench_tools PRIVATE pom_tools pom_warnings)
# bench_view: the browser view at 10,000 objects in headless chromium (load time, frame rate).
add_executable(bench_view bench_view.cpp)
set_target_properties(bench_view PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(bench_view PRIVATE pom_webdriver pom_warnings)
target_compile_definitions(bench_view PRIVATE POM_BENCH_DIR="${CMAKE_CURRENT_BINARY_DIR}")
add_dependencies(bench_view bench_tools pom_memory_owner pom_view)
# bench_detector: per-frame time of each detector backend and image encoder on a dataset.
add_executable(bench_detector bench_detector.cpp)
set_target_properties(bench_detector PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(bench_detector PRIVATE pom_memory pom_io pom_warnings)
# bench_inprocess: pom_offline's loop on decoded frames, the in-process side of
# bench_realtime.sh.
add_executable(bench_inprocess bench_inprocess.cpp)
set_target_properties(bench_inprocess PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(bench_inprocess PRIVATE pom_memory pom_io pom_warnings)
# bench_late_joiner: time for a process joining a running graph to hold the whole memory
# (pom/object, transient-local), for bench_scale.sh.
add_executable(bench_late_joiner bench_late_joiner.cpp)
set_target_properties(bench_late_joiner PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(bench_late_joiner PRIVATE pom_node_common pom_warnings)
