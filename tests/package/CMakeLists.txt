# A program outside the tree that uses the installed package (package_consumer_test).
cmake_minimum_required(VERSION 3.22)
project(pom_consumer LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(pom REQUIRED)
add_executable(consumer consumer.cpp)
target_link_libraries(consumer PRIVATE pom::memory)
