# pom_offline: the whole pipeline in one process on a dataset folder (no DDS).
add_executable(pom_offline main.cpp)
target_link_libraries(pom_offline PRIVATE pom_memory pom_io pom_options pom_warnings)
