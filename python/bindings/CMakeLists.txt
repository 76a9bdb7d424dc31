# spvloc_py: the pybind11 module the training package imports (scene generator, renderers,
# training-sample synthesis). Built for /usr/bin/python3 with Debian's pybind11.
find_package(pybind11 CONFIG REQUIRED)
pybind11_add_module(spvloc_py module.cpp)
target_link_libraries(spvloc_py PRIVATE spvloc::spvloc spvloc_project_flags)
# Placed where the training package looks for it (spvloc_train/data.py: <build>/python).
set_target_properties(spvloc_py PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python)

# The training tests (python/tests/test_training_*.py); they need torch, so they run under
# the interpreter that has it (Python3_EXECUTABLE, /usr/bin/python3 on Debian).
file(GLOB spvloc_training_tests CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/python/tests/test_training_*.py)
if(SPVLOC_BUILD_TESTS AND Python3_EXECUTABLE AND spvloc_training_tests)
  add_test(NAME python_training
    COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${spvloc_training_tests}
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}/python)
  set_tests_properties(python_training PROPERTIES
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python:${PROJECT_SOURCE_DIR}/python;SPVLOC_BUILD_DIR=${PROJECT_BINARY_DIR}"
    TIMEOUT 900)
endif()
