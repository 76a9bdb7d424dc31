# The spvloc command-line tool: one binary, one source file per subcommand in commands/.
file(GLOB spvloc_command_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/commands/*.cpp)
add_executable(spvloc_cli spvloc.cpp ${spvloc_command_sources})
set_target_properties(spvloc_cli PROPERTIES OUTPUT_NAME spvloc)
target_include_directories(spvloc_cli PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(spvloc_cli PRIVATE spvloc spvloc_project_flags)
if(TARGET spvloc::image_io)
  target_link_libraries(spvloc_cli PRIVATE spvloc::image_io)
endif()
