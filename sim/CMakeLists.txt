# pom::sim: the procedural apartment simulator (apartments, ray caster, camera paths, scripted
# scenarios, sensor noise) that writes datasets with ground truth. Its command-line tools are in
# tools/sim.
add_library(pom_simulator STATIC
  src/apartment.cpp
  src/noise.cpp
  src/renderer.cpp
  src/scenario.cpp
  src/sim_cli.cpp
  src/simulator.cpp
  src/trajectory.cpp
)
add_library(pom::sim ALIAS pom_simulator)
set_target_properties(pom_simulator PROPERTIES EXPORT_NAME sim)
target_include_directories(pom_simulator PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(pom_simulator PUBLIC pom_memory pom_io pom_evaluation ${OpenCV_LIBS}
                      PRIVATE pom_warnings pom_options nlohmann_json::nlohmann_json)
