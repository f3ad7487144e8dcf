# libmemory: the engine. Pure C++ (Eigen, OpenCV, PCL, SQLite, yaml-cpp); no DDS here.
file(GLOB POM_MEMORY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(pom_memory STATIC ${POM_MEMORY_SOURCES})
target_include_directories(pom_memory PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_options(pom_memory PRIVATE -Wall -Wextra -Wno-unused-parameter)
target_link_libraries(pom_memory
  PUBLIC Eigen3::Eigen ${OpenCV_LIBS}
  PRIVATE ${PCL_LIBRARIES} yaml-cpp SQLite::SQLite3 nlohmann_json::nlohmann_json Threads::Threads)
# PCL headers stay private to the few translation units that need them.
target_include_directories(pom_memory SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(pom_memory PRIVATE ${PCL_DEFINITIONS})
