# Parity data: the PyTorch model writes seeded weights and every stage output for each
# configuration (python/tools/make_parity.py); the nn tests compare against them.
set(SPVLOC_PARITY_DIR ${PROJECT_BINARY_DIR}/parity)
foreach(config paper resnet18 mini mini-deep mini-wide mini-q256)
  add_test(NAME nn_parity_data_${config}
    COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${PROJECT_SOURCE_DIR}/python
            /usr/bin/python3 ${PROJECT_SOURCE_DIR}/python/tools/make_parity.py
            --config ${config} --out ${SPVLOC_PARITY_DIR})
  set_tests_properties(nn_parity_data_${config} PROPERTIES FIXTURES_SETUP parity_data)
endforeach()
set_tests_properties(nn PROPERTIES FIXTURES_REQUIRED parity_data
  ENVIRONMENT SPVLOC_PARITY_DIR=${SPVLOC_PARITY_DIR})
