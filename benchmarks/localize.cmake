# Localization benchmarks: prepare per home and localize vs reference count (Google Benchmark).
find_package(benchmark 1.7 QUIET)
if(benchmark_FOUND)
  add_executable(spvloc_bench_localize ${CMAKE_CURRENT_SOURCE_DIR}/bench_localize.cpp)
  target_link_libraries(spvloc_bench_localize PRIVATE spvloc spvloc_testing spvloc::native
    spvloc_project_flags benchmark::benchmark_main)
  if(TARGET spvloc::image_io)
    target_link_libraries(spvloc_bench_localize PRIVATE spvloc::image_io)
  endif()
else()
  message(STATUS "Google Benchmark not found: spvloc_bench_localize is not built")
endif()
