# pom_eval: scores a memory (SQLite or memory.json) against a simulator's ground_truth.json.
add_executable(pom_eval main.cpp)
target_link_libraries(pom_eval PRIVATE pom_evaluation pom_options pom_warnings)
# pom_sim_eval: the scenario table over many seeds in one process (mean and worst seed).
add_executable(pom_sim_eval sim_eval_main.cpp)
target_link_libraries(pom_sim_eval PRIVATE pom_simulator pom_evaluation pom_memory pom_options
                                           pom_warnings)
# pom_appearance_eval: visual scores of crop pairs (same object, same category, different
# category) from simulated scenes, for each built-in DINO-slot backend.
add_executable(pom_appearance_eval appearance_eval_main.cpp)
target_link_libraries(pom_appearance_eval PRIVATE pom_simulator pom_memory pom_options
                                                  nlohmann_json::nlohmann_json pom_warnings)
