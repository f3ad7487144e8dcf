add_executable(pom_offline main.cpp)
target_link_libraries(pom_offline PRIVATE pom_memory)
