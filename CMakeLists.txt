cmake_minimum_required(VERSION 3.22)
project(pom VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()
# Never -march=native: Debian's PCL is built for generic x86-64 and Eigen's alignment
# assumptions then disagree across the library boundary (BUILD_NOTES.md).

option(POM_BUILD_TESTS "Build the unit and integration tests" ON)
option(POM_BUILD_BENCHMARKS "Build the benchmark programs" ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
  set(CMAKE_C_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs dnn)
find_package(PCL 1.13 REQUIRED COMPONENTS common filters segmentation search kdtree sample_consensus)
find_package(yaml-cpp REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
find_package(CycloneDDS REQUIRED)

add_subdirectory(libmemory)
add_subdirectory(idl)
add_subdirectory(nodes)

if(POM_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
