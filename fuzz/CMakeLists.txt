# libFuzzer targets for spvloc's readers. A project of its own, configured with clang:
#   cmake -S fuzz -B build-fuzz -DCMAKE_CXX_COMPILER=clang++
# (scripts/fuzz.sh does this). Every target is built with -fsanitize=fuzzer,address,undefined.
cmake_minimum_required(VERSION 3.21)
project(spvloc_fuzz LANGUAGES CXX)

if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "libFuzzer needs clang: configure with -DCMAKE_CXX_COMPILER=clang++")
endif()
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

# The library itself, without its tests, tools or thread team (one input at a time).
set(SPVLOC_USE_THREADS OFF CACHE BOOL "" FORCE)
set(SPVLOC_WITH_STB OFF CACHE BOOL "" FORCE)
set(SPVLOC_INSTALL OFF CACHE BOOL "" FORCE)
add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/.. spvloc EXCLUDE_FROM_ALL)

# Everything, including the library's headers, carries the fuzzer's instrumentation.
add_library(spvloc_fuzz_flags INTERFACE)
target_compile_options(spvloc_fuzz_flags INTERFACE -fsanitize=fuzzer,address,undefined
  -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
target_link_options(spvloc_fuzz_flags INTERFACE -fsanitize=fuzzer,address,undefined)

set(SPVLOC_FUZZ_TARGETS s3d zind safetensors reference_cache image csv)
foreach(name IN LISTS SPVLOC_FUZZ_TARGETS)
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_link_libraries(fuzz_${name} PRIVATE spvloc::spvloc spvloc_fuzz_flags)
endforeach()
target_sources(fuzz_image PRIVATE stb_impl.cpp)
