# pom::eval: ground truth, the evaluation metrics and reading memory files to score them.
add_library(pom_evaluation STATIC src/evaluation.cpp src/ground_truth.cpp src/memory_file.cpp
            src/report.cpp)
add_library(pom::eval ALIAS pom_evaluation)
set_target_properties(pom_evaluation PROPERTIES EXPORT_NAME eval)
target_include_directories(pom_evaluation PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(pom_evaluation PUBLIC pom_memory
                      PRIVATE pom_warnings nlohmann_json::nlohmann_json SQLite::SQLite3)
