# One doctest executable per module: tests/<module>/test_*.cpp -> spvloc_tests_<module>.
find_package(doctest REQUIRED)

add_library(spvloc_test_main OBJECT main.cpp)
target_link_libraries(spvloc_test_main PUBLIC spvloc doctest::doctest spvloc_project_flags)

set(SPVLOC_TEST_DATA_DIR ${CMAKE_CURRENT_SOURCE_DIR}/fixtures)
set(SPVLOC_TEST_OUTPUT_DIR ${PROJECT_BINARY_DIR}/test-output)
file(MAKE_DIRECTORY ${SPVLOC_TEST_OUTPUT_DIR})

file(GLOB spvloc_test_modules LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}
  ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(module IN LISTS spvloc_test_modules)
  file(GLOB module_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/test_*.cpp)
  if(NOT module_sources)
    continue()
  endif()
  set(target spvloc_tests_${module})
  add_executable(${target} ${module_sources})
  target_link_libraries(${target} PRIVATE spvloc_test_main spvloc spvloc_testing doctest::doctest
    spvloc_project_flags)
  if(TARGET spvloc::image_io)
    target_link_libraries(${target} PRIVATE spvloc::image_io)
  endif()
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${target} PRIVATE
    SPVLOC_TEST_DATA_DIR="${SPVLOC_TEST_DATA_DIR}"
    SPVLOC_TEST_OUTPUT_DIR="${SPVLOC_TEST_OUTPUT_DIR}"
    SPVLOC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_test(NAME ${module} COMMAND ${target})
  # A module may add fixtures or extra tests (e.g. generated parity data).
  include(${CMAKE_CURRENT_SOURCE_DIR}/${module}/tests.cmake OPTIONAL)
endforeach()

# The kernel tests once more for the baseline instruction set: the portable (Eigen, scalar)
# paths that the -march=native binaries above do not take.
if(SPVLOC_NATIVE)
  add_executable(spvloc_tests_portable main.cpp tensor/test_tensor.cpp nn/test_ops.cpp)
  target_link_libraries(spvloc_tests_portable PRIVATE spvloc doctest::doctest spvloc_warnings)
  add_test(NAME portable_kernels COMMAND spvloc_tests_portable)
endif()

# Header self-containment: one translation unit per public header.
file(GLOB_RECURSE spvloc_public_headers CONFIGURE_DEPENDS RELATIVE ${PROJECT_SOURCE_DIR}/include
  ${PROJECT_SOURCE_DIR}/include/spvloc/*.hpp)
set(header_sources)
foreach(header IN LISTS spvloc_public_headers)
  string(MAKE_C_IDENTIFIER ${header} header_id)
  set(tu ${CMAKE_CURRENT_BINARY_DIR}/headers/${header_id}.cpp)
  file(CONFIGURE OUTPUT ${tu} CONTENT "#include <${header}>\n#include <${header}>\n")
  list(APPEND header_sources ${tu})
endforeach()
add_library(spvloc_header_check OBJECT ${header_sources})
target_link_libraries(spvloc_header_check PRIVATE spvloc spvloc_project_flags)
if(TARGET spvloc::image_io)
  target_link_libraries(spvloc_header_check PRIVATE spvloc::image_io)
endif()

# Compile tests of the NetworkConfig and ReferenceGrid concepts: a valid configuration or grid
# policy compiles (SPVLOC_VALID_<WHAT>), and an invalid one fails with an error naming the concept
# (the build runs as the test).
foreach(concept IN ITEMS network_config reference_grid)
  foreach(expect IN ITEMS valid invalid)
    set(target spvloc_compile_${expect}_${concept})
    add_executable(${target} EXCLUDE_FROM_ALL compile/${concept}.cpp)
    target_link_libraries(${target} PRIVATE spvloc spvloc_project_flags)
    add_test(NAME compile_${expect}_${concept}
      COMMAND ${CMAKE_COMMAND} --build ${PROJECT_BINARY_DIR} --target ${target})
  endforeach()
endforeach()
target_compile_definitions(spvloc_compile_valid_network_config PRIVATE SPVLOC_VALID_CONFIG)
target_compile_definitions(spvloc_compile_valid_reference_grid PRIVATE SPVLOC_VALID_GRID)
set_tests_properties(compile_invalid_network_config PROPERTIES
  PASS_REGULAR_EXPRESSION "satisfaction of [^ ]*NetworkConfig<")
set_tests_properties(compile_invalid_reference_grid PROPERTIES
  PASS_REGULAR_EXPRESSION "satisfaction of [^ ]*ReferenceGrid<")

# Module boundaries (DESIGN.md section 2): arrows point down only.
add_test(NAME module_boundaries
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/check_boundaries.cmake)

# Consumer tests: a tiny project that takes spvloc with find_package (after an install) and
# with add_subdirectory.
foreach(mode IN ITEMS find_package subdirectory)
  add_test(NAME consumer_${mode}
    COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DBINARY_DIR=${PROJECT_BINARY_DIR}
            -DMODE=${mode} -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/consumer.cmake)
endforeach()

# Formatting of every C++ source (clang-format --dry-run -Werror).
find_program(CLANG_FORMAT NAMES clang-format-14 clang-format)
if(CLANG_FORMAT)
  add_test(NAME format
    COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DCLANG_FORMAT=${CLANG_FORMAT}
            -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/check_format.cmake)
endif()
