add_subdirectory(sim)
add_subdirectory(offline)
add_subdirectory(eval)
