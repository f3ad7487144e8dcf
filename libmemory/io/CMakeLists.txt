# pom::io: dataset folders (POM layout, TUM RGB-D) read and written, and the memory as JSON.
add_library(pom_io STATIC src/dataset.cpp src/dataset_writer.cpp src/image_header.cpp
            src/memory_json.cpp src/overlay.cpp)
add_library(pom::io ALIAS pom_io)
set_target_properties(pom_io PROPERTIES EXPORT_NAME io)
target_include_directories(pom_io PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(pom_io PUBLIC pom_memory nlohmann_json::nlohmann_json
                      PRIVATE pom_warnings yaml-cpp)
