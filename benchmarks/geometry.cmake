# Geometry benchmarks: perspective crops and the panorama ray table (Google Benchmark).
find_package(benchmark 1.7 QUIET)
if(benchmark_FOUND)
  add_executable(spvloc_bench_geometry ${CMAKE_CURRENT_SOURCE_DIR}/bench_geometry.cpp)
  target_link_libraries(spvloc_bench_geometry PRIVATE spvloc spvloc::native spvloc_project_flags
    benchmark::benchmark_main)
else()
  message(STATUS "Google Benchmark not found: spvloc_bench_geometry is not built")
endif()
