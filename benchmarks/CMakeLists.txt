# Benchmarks (SPVLOC_BUILD_BENCHMARKS=ON). Each area keeps its targets in benchmarks/<area>.cmake.
file(GLOB spvloc_benchmark_parts CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(part IN LISTS spvloc_benchmark_parts)
  include(${part})
endforeach()
