# The bad-input table runs the spvloc binary: it needs the tool and its path.
if(SPVLOC_BUILD_TOOLS)
  target_compile_definitions(${target} PRIVATE SPVLOC_CLI_PATH="$<TARGET_FILE:spvloc_cli>")
  add_dependencies(${target} spvloc_cli)
  set_tests_properties(${module} PROPERTIES TIMEOUT 600)
  # Every subcommand's --help explains every option of its usage line.
  foreach(command convert-zind eval info localize prepare render synth testset version)
    add_test(NAME cli_help_${command} COMMAND ${CMAKE_COMMAND} -DSPVLOC=$<TARGET_FILE:spvloc_cli>
             -DCOMMAND=${command} -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/help.cmake)
  endforeach()
else()
  set_tests_properties(${module} PROPERTIES DISABLED TRUE)
  target_compile_definitions(${target} PRIVATE SPVLOC_CLI_PATH="")
endif()
