# Test support shared by tests/ and benchmarks/ (never installed, not part of the library):
# synthetic weights for any NetworkConfig, a counting operator new, a thread-count guard.
add_library(spvloc_testing INTERFACE)
target_include_directories(spvloc_testing INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(spvloc_testing INTERFACE spvloc)
