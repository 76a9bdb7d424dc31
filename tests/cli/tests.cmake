# The bad-input table runs the spvloc binary: it needs the tool and its path.
if(SPVLOC_BUILD_TOOLS)
  target_compile_definitions(${target} PRIVATE SPVLOC_CLI_PATH="$<TARGET_FILE:spvloc_cli>")
  add_dependencies(${target} spvloc_cli)
  set_tests_properties(${module} PROPERTIES TIMEOUT 600)
else()
  set_tests_properties(${module} PROPERTIES DISABLED TRUE)
  target_compile_definitions(${target} PRIVATE SPVLOC_CLI_PATH="")
endif()
