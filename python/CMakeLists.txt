# Python: the pybind11 module (bindings/) and the pytest suite of the training package.
find_package(Python3 COMPONENTS Interpreter Development)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bindings/CMakeLists.txt)
  add_subdirectory(bindings)
endif()
