cmake_minimum_required(VERSION 3.21)
project(spvloc_consumer LANGUAGES CXX)
# The two ways a project takes spvloc: the installed package, or the source tree as a
# subdirectory (SPVLOC_SOURCE_DIR set; spvloc then builds none of its own tests or tools).
if(SPVLOC_SOURCE_DIR)
  add_subdirectory(${SPVLOC_SOURCE_DIR} spvloc)
else()
  find_package(spvloc 0.1 REQUIRED)
endif()
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE spvloc::spvloc)
