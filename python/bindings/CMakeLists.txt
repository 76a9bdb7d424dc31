# spvloc_py: the pybind11 module the training package imports (scene generator, renderers,
# training-sample synthesis). Built for /usr/bin/python3 with Debian's pybind11.
find_package(pybind11 CONFIG REQUIRED)
pybind11_add_module(spvloc_py module.cpp)
target_link_libraries(spvloc_py PRIVATE spvloc::spvloc spvloc_project_flags)
# Placed where the training package looks for it (spvloc_train/data.py: <build>/python).
set_target_properties(spvloc_py PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python)

# spvloc: the Python API for inference (python/spvloc/ around the compiled spvloc._core),
# assembled in <build>/python/spvloc so that PYTHONPATH=<build>/python imports it, and installed
# by `cmake --install` into SPVLOC_PYTHON_INSTALL_DIR (relative to the prefix).
if(TARGET spvloc::image_io) # photos are read with stb and libexif
  pybind11_add_module(spvloc_core localizer_module.cpp)
  target_link_libraries(spvloc_core PRIVATE spvloc::spvloc spvloc::image_io spvloc_project_flags)
  set_target_properties(spvloc_core PROPERTIES OUTPUT_NAME _core
    LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python/spvloc)
  file(GLOB spvloc_package_sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/python/spvloc/*.py)
  foreach(source ${spvloc_package_sources})
    get_filename_component(name ${source} NAME)
    configure_file(${source} ${PROJECT_BINARY_DIR}/python/spvloc/${name} COPYONLY)
  endforeach()
  if(SPVLOC_INSTALL)
    set(SPVLOC_PYTHON_INSTALL_DIR
      lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages
      CACHE STRING "Where cmake --install puts the spvloc Python package (relative to the prefix)")
    install(TARGETS spvloc_core LIBRARY DESTINATION ${SPVLOC_PYTHON_INSTALL_DIR}/spvloc)
    install(FILES ${spvloc_package_sources} DESTINATION ${SPVLOC_PYTHON_INSTALL_DIR}/spvloc)
  endif()
  file(GLOB spvloc_api_tests CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/python/tests/test_api*.py)
  if(SPVLOC_BUILD_TESTS)
    add_test(NAME python_api
      COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${spvloc_api_tests}
      WORKING_DIRECTORY ${PROJECT_BINARY_DIR})
    set_tests_properties(python_api PROPERTIES
      ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;SPVLOC_BUILD_DIR=${PROJECT_BINARY_DIR};SPVLOC_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
      TIMEOUT 900)
  endif()
endif()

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
