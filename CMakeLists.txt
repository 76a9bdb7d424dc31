cmake_minimum_required(VERSION 3.21)
project(spvloc VERSION 0.1.0 LANGUAGES CXX)
include(GNUInstallDirs)

option(SPVLOC_BUILD_TESTS "Build the doctest suite" ${PROJECT_IS_TOP_LEVEL})
option(SPVLOC_BUILD_EXAMPLES "Build examples/" ${PROJECT_IS_TOP_LEVEL})
option(SPVLOC_BUILD_TOOLS "Build the spvloc command-line tool" ${PROJECT_IS_TOP_LEVEL})
option(SPVLOC_BUILD_BENCHMARKS "Build Google Benchmark targets" OFF)
option(SPVLOC_BUILD_PYTHON "Build the pybind11 modules (training; the spvloc package)" OFF)
option(SPVLOC_INSTALL "Generate install/export rules" ${PROJECT_IS_TOP_LEVEL})
option(SPVLOC_USE_THREADS "Parallelise over a thread team (core/parallel.hpp); OFF: one thread" ON)
option(SPVLOC_WITH_STB "Provide spvloc::image_io (stb)" ON)
option(SPVLOC_SANITIZE "Build tests and tools with ASan + UBSan" OFF)
option(SPVLOC_WERROR "Treat warnings as errors in the project's own targets" OFF)
option(SPVLOC_NATIVE "Build the project's own binaries with -march=native" ON)

if(PROJECT_IS_TOP_LEVEL)
  if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
  endif()
  set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
  set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
endif()

if(NOT TARGET Eigen3::Eigen)
  find_package(Eigen3 3.4 REQUIRED NO_MODULE)
endif()
if(NOT TARGET xtensor)
  find_package(xtensor REQUIRED)
endif()
if(NOT TARGET nlohmann_json::nlohmann_json)
  find_package(nlohmann_json 3.10 REQUIRED)
endif()
# Polygons (docs/scenes.md): GEOS's C API for clean-up, Booleans and triangulation.
if(NOT TARGET GEOS::geos_c)
  find_package(GEOS 3.10 REQUIRED)
endif()

# The header-only library.
add_library(spvloc INTERFACE)
add_library(spvloc::spvloc ALIAS spvloc)
target_compile_features(spvloc INTERFACE cxx_std_20)
target_include_directories(spvloc INTERFACE
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(spvloc INTERFACE Eigen3::Eigen xtensor nlohmann_json::nlohmann_json
  GEOS::geos_c)
if(SPVLOC_USE_THREADS)
  find_package(Threads REQUIRED)
  target_link_libraries(spvloc INTERFACE Threads::Threads)
else()
  target_compile_definitions(spvloc INTERFACE SPVLOC_NO_THREADS)
endif()

# Image decoding/encoding through Debian's compiled stb, EXIF through libexif (io/exif.hpp).
if(SPVLOC_WITH_STB)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(stb REQUIRED IMPORTED_TARGET stb)
  pkg_check_modules(libexif REQUIRED IMPORTED_TARGET libexif)
  add_library(spvloc_image_io INTERFACE)
  add_library(spvloc::image_io ALIAS spvloc_image_io)
  set_target_properties(spvloc_image_io PROPERTIES EXPORT_NAME image_io)
  target_link_libraries(spvloc_image_io INTERFACE spvloc PkgConfig::stb PkgConfig::libexif)
endif()

# Opt-in: tune for this CPU (never part of the library interface).
add_library(spvloc_native INTERFACE)
add_library(spvloc::native ALIAS spvloc_native)
target_compile_options(spvloc_native INTERFACE -march=native)

# Internal: the warnings of every binary of the project.
add_library(spvloc_warnings INTERFACE)
target_compile_options(spvloc_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
  $<$<BOOL:${SPVLOC_WERROR}>:-Werror>)

# Internal: flags of the project's own binaries (tests, tools, benchmarks, the python module):
# warnings, sanitizers, and with SPVLOC_NATIVE this CPU's instruction set, so that the tests
# exercise the same (AVX-512) kernels the tools run. tests/ also builds the kernel tests
# without it, for the portable paths.
add_library(spvloc_project_flags INTERFACE)
target_link_libraries(spvloc_project_flags INTERFACE spvloc_warnings)
if(SPVLOC_SANITIZE)
  target_compile_options(spvloc_project_flags INTERFACE -fsanitize=address,undefined
    -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(spvloc_project_flags INTERFACE -fsanitize=address,undefined)
endif()
if(SPVLOC_NATIVE)
  target_link_libraries(spvloc_project_flags INTERFACE spvloc_native)
  # GCC 12 flags _mm512_undefined_ps() inside its own AVX-512 headers (GCC bug 105593) at
  # every Eigen packet instantiation; the false positive drowns real warnings.
  target_compile_options(spvloc_project_flags INTERFACE
    $<$<AND:$<CXX_COMPILER_ID:GNU>,$<VERSION_LESS:$<CXX_COMPILER_VERSION>,13>>:-Wno-maybe-uninitialized>)
endif()

if(SPVLOC_BUILD_TESTS OR SPVLOC_BUILD_BENCHMARKS)
  add_subdirectory(testing)
endif()
if(SPVLOC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SPVLOC_BUILD_TOOLS)
  add_subdirectory(tools)
endif()
if(SPVLOC_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(SPVLOC_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
if(SPVLOC_BUILD_PYTHON)
  add_subdirectory(python)
endif()

if(SPVLOC_INSTALL)
  include(CMakePackageConfigHelpers)
  set(SPVLOC_CMAKE_DIR ${CMAKE_INSTALL_DATADIR}/cmake/spvloc)
  install(DIRECTORY include/spvloc DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  set(spvloc_export_targets spvloc)
  if(SPVLOC_WITH_STB)
    list(APPEND spvloc_export_targets spvloc_image_io)
  endif()
  install(TARGETS ${spvloc_export_targets} EXPORT spvlocTargets)
  install(EXPORT spvlocTargets NAMESPACE spvloc:: DESTINATION ${SPVLOC_CMAKE_DIR})
  export(EXPORT spvlocTargets NAMESPACE spvloc:: FILE ${PROJECT_BINARY_DIR}/spvlocTargets.cmake)
  configure_package_config_file(cmake/spvlocConfig.cmake.in
    ${PROJECT_BINARY_DIR}/spvlocConfig.cmake INSTALL_DESTINATION ${SPVLOC_CMAKE_DIR})
  write_basic_package_version_file(${PROJECT_BINARY_DIR}/spvlocConfigVersion.cmake
    COMPATIBILITY SameMajorVersion ARCH_INDEPENDENT)
  install(FILES ${PROJECT_BINARY_DIR}/spvlocConfig.cmake ${PROJECT_BINARY_DIR}/spvlocConfigVersion.cmake
    DESTINATION ${SPVLOC_CMAKE_DIR})
endif()
