# CTest: install the library from the build tree into a fresh prefix, build
# examples/cpp against that prefix alone (find_package(quadgnc)), run it on
# the thesis TBVP and check what it prints: the installed version and a final
# position error below MAX_ERROR_M.
#
#   cmake -DBUILD_DIR=... -DSOURCE_DIR=... -DWORK_DIR=... -DCXX_COMPILER=...
#         -DVERSION=x.y.z -DMAX_ERROR_M=0.05 [-DCONFIG=Release]
#         [-DEXTRA_FLAGS="-fsanitize=..."] -P installed_example.cmake
foreach(v BUILD_DIR SOURCE_DIR WORK_DIR CXX_COMPILER VERSION MAX_ERROR_M)
  if(NOT DEFINED ${v})
    message(FATAL_ERROR "installed_example.cmake: -D${v}= is required")
  endif()
endforeach()

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
  set(run_output "${out}" PARENT_SCOPE)
endfunction()

set(prefix ${WORK_DIR}/prefix)
set(example_build ${WORK_DIR}/build)
file(REMOVE_RECURSE ${WORK_DIR})

set(config_args)
if(CONFIG)
  set(config_args --config ${CONFIG})
endif()
run(${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix} --component Development
    ${config_args})
foreach(f include/quadgnc/flight/flight.hpp include/quadgnc/app/scenario.hpp)
  if(NOT EXISTS ${prefix}/${f})
    message(FATAL_ERROR "not installed: ${f}")
  endif()
endforeach()
file(GLOB_RECURSE package_config ${prefix}/*/quadgncConfig.cmake)
if(NOT package_config)
  message(FATAL_ERROR "no quadgncConfig.cmake under ${prefix}")
endif()

# Only the fresh prefix (and the system's own packages) may be searched.
run(${CMAKE_COMMAND} -S ${SOURCE_DIR}/examples/cpp -B ${example_build}
    -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=${CXX_COMPILER}
    -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF
    "-DCMAKE_CXX_FLAGS=${EXTRA_FLAGS}" "-DCMAKE_EXE_LINKER_FLAGS=${EXTRA_FLAGS}")
file(STRINGS ${example_build}/CMakeCache.txt found_dir REGEX "^quadgnc_DIR:")
string(FIND "${found_dir}" "${prefix}" at)
if(at EQUAL -1)
  message(FATAL_ERROR "find_package(quadgnc) did not use the installed package: ${found_dir}")
endif()
run(${CMAKE_COMMAND} --build ${example_build})

run(${example_build}/fly_thesis_tbvp ${SOURCE_DIR}/scenarios/thesis-tbvp.toml)
message(STATUS "example output:\n${run_output}")
if(NOT run_output MATCHES "quadgnc ([^\n]+)\n")
  message(FATAL_ERROR "no version line")
endif()
if(NOT CMAKE_MATCH_1 STREQUAL VERSION)
  message(FATAL_ERROR "include/quadgnc/version.hpp says ${CMAKE_MATCH_1}, project(VERSION) ${VERSION}")
endif()
if(NOT run_output MATCHES "final position error ([0-9.eE+-]+) m")
  message(FATAL_ERROR "no final position error in the output")
endif()
set(error_m ${CMAKE_MATCH_1})
# if(LESS) compares the two as floating-point numbers.
if(NOT error_m LESS MAX_ERROR_M)
  message(FATAL_ERROR "final position error ${error_m} m, not below ${MAX_ERROR_M} m")
endif()
