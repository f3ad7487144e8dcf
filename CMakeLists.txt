cmake_minimum_required(VERSION 3.22)
project(pom VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()
# Never -march=native: Debian's PCL is built for generic x86-64 and Eigen's alignment
# assumptions then disagree across the library boundary (docs/architecture.md, "Build").

option(POM_BUILD_TESTS "Build the unit and integration tests" ON)
option(POM_BUILD_BENCHMARKS "Build the benchmark programs" ON)
option(POM_WERROR "Treat compiler warnings as errors (CI)" OFF)
option(POM_BUILD_FUZZERS "Build the libFuzzer targets in tests/fuzz (clang)" OFF)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
  set(CMAKE_C_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

include(GNUInstallDirs)
# Every executable lands in build/bin, as it will in <prefix>/bin; the configuration is found
# relative to it (build/share/pom mirrors <prefix>/share/pom).
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/${CMAKE_INSTALL_BINDIR})
set(POM_DATA_SUBDIR ${CMAKE_INSTALL_DATADIR}/pom)
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/${POM_DATA_SUBDIR})
file(CREATE_LINK ${CMAKE_SOURCE_DIR}/config ${CMAKE_BINARY_DIR}/${POM_DATA_SUBDIR}/config SYMBOLIC)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs dnn)
find_package(PCL 1.13 REQUIRED COMPONENTS common filters segmentation search kdtree sample_consensus)
find_package(yaml-cpp REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
# cpp-httplib is a compiled library in Debian, found through pkg-config only.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(CycloneDDS REQUIRED)

# One set of warnings for every target of the project.
add_library(pom_warnings INTERFACE)
target_compile_options(pom_warnings INTERFACE -Wall -Wextra -Wno-unused-parameter
                       $<$<BOOL:${POM_WERROR}>:-Werror>)

add_subdirectory(libmemory)
add_subdirectory(idl)
add_subdirectory(nodes)
add_subdirectory(sim)
add_subdirectory(tools)

include(libmemory/cmake/pom_install.cmake)

if(POM_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
