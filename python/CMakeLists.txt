# Python: the pybind11 module (bindings/) and the pytest suite of the training package.
# Training needs Debian's torch, which only /usr/bin/python3 has (the python3 first on PATH may be
# another interpreter): pin the interpreter so that the bindings are built for it too.
set(SPVLOC_TORCH_PYTHON /usr/bin/python3 CACHE FILEPATH "Python interpreter with torch and pytest")
if(NOT DEFINED Python3_EXECUTABLE)
  set(Python3_EXECUTABLE ${SPVLOC_TORCH_PYTHON})
endif()
find_package(Python3 COMPONENTS Interpreter Development)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bindings/CMakeLists.txt)
  add_subdirectory(bindings)
endif()

# The model/loss/export suite. test_training_*.py and test_api*.py need the compiled bindings and
# are registered by bindings/ as `python_training` and `python_api`, so they are excluded here.
if(SPVLOC_BUILD_TESTS)
  add_test(NAME python
    COMMAND ${SPVLOC_TORCH_PYTHON} -m pytest -q -p no:cacheprovider
            --ignore-glob=*/test_training_*.py --ignore-glob=*/test_api*.py python/tests
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(python PROPERTIES
    ENVIRONMENT "PYTHONPATH=${PROJECT_SOURCE_DIR}/python" TIMEOUT 900)
endif()
