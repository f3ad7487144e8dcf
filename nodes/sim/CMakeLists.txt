# The simulator: box-scene ray caster and demo scene (tests, benchmark, demo), and the
# procedural apartment simulator pom_sim (renderer, apartment, trajectory, scenario, noise).
add_library(pom_sim_core STATIC
  box_scene.cpp demo_scene.cpp dataset_writer.cpp
  renderer.cpp apartment.cpp trajectory.cpp scenario.cpp noise.cpp simulator.cpp sim_cli.cpp)
target_include_directories(pom_sim_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pom_sim_core PUBLIC pom_memory)
target_link_libraries(pom_sim_core PUBLIC ${OpenCV_LIBS})
target_link_libraries(pom_sim_core PRIVATE nlohmann_json::nlohmann_json)
target_compile_options(pom_sim_core PRIVATE -Wall -Wextra -Wno-unused-parameter)

add_executable(pom_demo_scene demo_scene_main.cpp)
target_link_libraries(pom_demo_scene PRIVATE pom_sim_core)

add_executable(pom_sim sim_main.cpp)
target_link_libraries(pom_sim PRIVATE pom_sim_core)

# Rendering speed on one core: pom_sim_bench [--frames N] [--width W --height H].
add_executable(pom_sim_bench sim_bench_main.cpp)
target_link_libraries(pom_sim_bench PRIVATE pom_sim_core)
