# CNN runtime benchmark: our network stages, timed for benchmarks/compare_torch.sh.
add_executable(spvloc_bench_nn ${CMAKE_CURRENT_SOURCE_DIR}/bench_nn.cpp)
target_link_libraries(spvloc_bench_nn PRIVATE spvloc spvloc::native spvloc_project_flags)
target_compile_options(spvloc_bench_nn PRIVATE -O3)
