# pom_sim writes a simulated scenario as a dataset folder; pom_sim_bench measures rendering.
add_executable(pom_sim main.cpp)
target_link_libraries(pom_sim PRIVATE pom_simulator pom_options pom_warnings)
# Rendering speed on one core: pom_sim_bench [--frames N] [--width W --height H].
add_executable(pom_sim_bench sim_bench_main.cpp)
target_link_libraries(pom_sim_bench PRIVATE pom_simulator pom_options pom_warnings)
