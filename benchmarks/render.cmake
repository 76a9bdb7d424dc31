# Render benchmarks: our BVH against Embree 3 on the same panorama rays (benchmark-only dependency).
find_package(embree 3 QUIET)
if(embree_FOUND)
  add_executable(spvloc_bench_render_embree ${CMAKE_CURRENT_SOURCE_DIR}/render_vs_embree.cpp)
  target_link_libraries(spvloc_bench_render_embree PRIVATE spvloc spvloc::native spvloc_project_flags
    embree)
  if(TARGET spvloc::image_io)
    target_link_libraries(spvloc_bench_render_embree PRIVATE spvloc::image_io)
  endif()
else()
  message(STATUS "Embree 3 not found: spvloc_bench_render_embree is not built (apt install libembree-dev)")
endif()
