# pom_eval: scores a memory (SQLite or memory.json) against a simulator's ground_truth.json.
add_executable(pom_eval main.cpp)
target_link_libraries(pom_eval PRIVATE pom_evaluation pom_options pom_warnings)
