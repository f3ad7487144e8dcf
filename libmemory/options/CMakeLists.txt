# pom::options: one declared, typed parser of flags (CLI11) and YAML keys for every node and
# tool; it never exits the process.
add_library(pom_options STATIC src/yaml_section.cpp src/option_set.cpp src/install_paths.cpp
            src/stop.cpp)
add_library(pom::options ALIAS pom_options)
set_target_properties(pom_options PROPERTIES EXPORT_NAME options)
target_include_directories(pom_options PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(pom_options PUBLIC yaml-cpp CLI11::CLI11 PRIVATE pom_warnings)
