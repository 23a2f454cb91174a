# Installs the build tree into WORK_DIR/prefix, then configures, builds and
# runs the consumer project in SOURCE_DIR against it: the core alone, then
# with the components the build has; runs the installed programs.
file(REMOVE_RECURSE ${WORK_DIR})
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
endfunction()
set(prefix ${WORK_DIR}/prefix)
run(${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix})
set(components scenario)
if(EXPECT_IPOPT)
  # ipopt first, alone: the scenario component would load nmpc::ipopt too.
  set(components ipopt)
endif()
string(REPLACE ";" "\\;" components_arg "${components}")
run(${CMAKE_COMMAND} -S ${SOURCE_DIR} -B ${WORK_DIR}/build
    -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_BUILD_TYPE=Release
    "-DWANT_COMPONENTS=${components_arg}" -DWANT_URDF=${EXPECT_URDF})
run(${CMAKE_COMMAND} --build ${WORK_DIR}/build)
run(${WORK_DIR}/build/consumer)
run(${WORK_DIR}/build/consumer_scenario)
if(EXPECT_IPOPT)
  run(${WORK_DIR}/build/consumer_ipopt)
endif()
if(EXPECT_URDF)  # the robot files are installed in <prefix>/share/nmpc/urdf
  run(${WORK_DIR}/build/consumer_urdf ${prefix}/share/nmpc/urdf/panda.urdf)
endif()
# A component the toolkit does not have fails the consumer's configure.
execute_process(COMMAND ${CMAKE_COMMAND} -S ${SOURCE_DIR} -B ${WORK_DIR}/bogus
                        -DCMAKE_PREFIX_PATH=${prefix} -DWANT_BOGUS=ON
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(rc EQUAL 0 OR NOT err MATCHES "no component 'bogus'")
  message(FATAL_ERROR "find_package(nmpc COMPONENTS bogus) did not fail as expected:\n${err}")
endif()
# The installed programs (when built). nmpc_compare finds its scenarios in
# <prefix>/share/nmpc: a file only the prefix has is found by name.
if(NOT EXPECT_APPS)
  message(STATUS "consumer (core, ${components}) ran against ${prefix}; no programs built")
  return()
endif()
run(${prefix}/bin/nmpc_check_jacobians --help)
run(${prefix}/bin/nmpc_check_jacobians --urdf ${prefix}/share/nmpc/urdf/panda.urdf
    --tip panda_link8 --samples 5)
if(NOT EXISTS ${prefix}/share/nmpc/scenarios/paper.yaml)
  message(FATAL_ERROR "no scenario files in ${prefix}/share/nmpc/scenarios")
endif()
file(WRITE ${prefix}/share/nmpc/scenarios/installed_only.yaml "name: installed_only\n")
run(${prefix}/bin/nmpc_compare --scenario installed_only --controllers pd_id --mismatch 0.1
    --duration 0.05 --no-plots --out ${WORK_DIR}/compare)
file(READ ${WORK_DIR}/compare/summary.csv summary)
if(NOT summary MATCHES "\ninstalled_only,pd_id,0.1,")
  message(FATAL_ERROR "the installed nmpc_compare did not run the installed scenario:\n${summary}")
endif()
message(STATUS "consumer (core, ${components}) and installed programs ran against ${prefix}")
