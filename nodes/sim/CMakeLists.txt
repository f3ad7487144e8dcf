# Box-scene ray caster (tests, benchmark, demo scene).
add_library(pom_sim_core STATIC box_scene.cpp demo_scene.cpp)
target_include_directories(pom_sim_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pom_sim_core PUBLIC pom_memory)
target_link_libraries(pom_sim_core PUBLIC ${OpenCV_LIBS})

add_executable(pom_demo_scene demo_scene_main.cpp)
target_link_libraries(pom_demo_scene PRIVATE pom_sim_core)
