# Command-line tools that do not join the DDS bus.
add_subdirectory(offline)
add_subdirectory(eval)
add_subdirectory(sim)
add_subdirectory(launch)
add_subdirectory(agent)
