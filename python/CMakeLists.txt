# Python bindings: module `quadgnc` (python/quadgnc_module.cpp) over the app
# layer, tested with pytest (python/tests) and the example
# examples/fly_thesis_tbvp.py, both from CTest with the system interpreter.
if(QUADGNC_SANITIZE)
  # An ASan-instrumented extension cannot be loaded into the system python3.
  message(STATUS "quadgnc: Python module skipped in the sanitizer build")
  return()
endif()
if(NOT pybind11_FOUND)
  find_package(pybind11 CONFIG REQUIRED)
endif()

pybind11_add_module(quadgnc_python quadgnc_module.cpp)
set_target_properties(quadgnc_python PROPERTIES OUTPUT_NAME quadgnc)
target_link_libraries(quadgnc_python PRIVATE quadgnc)
target_compile_options(quadgnc_python PRIVATE ${QUADGNC_WARNINGS})

if(QUADGNC_BUILD_TESTS)
  set(py_env "PYTHONPATH=$<TARGET_FILE_DIR:quadgnc_python>" "MPLBACKEND=Agg"
             "QUADGNC_CLI=$<TARGET_FILE:quadgnc_cli>")
  add_test(NAME python.pytest
           COMMAND ${CMAKE_COMMAND} -E env ${py_env}
                   ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${PROJECT_SOURCE_DIR}/python/tests
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  add_test(NAME python.example_fly_thesis_tbvp
           COMMAND ${CMAKE_COMMAND} -E env ${py_env}
                   ${Python_EXECUTABLE} ${PROJECT_SOURCE_DIR}/examples/fly_thesis_tbvp.py
                   ${CMAKE_CURRENT_BINARY_DIR}/fly_thesis_tbvp.png
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(python.pytest python.example_fly_thesis_tbvp PROPERTIES LABELS python)
endif()
