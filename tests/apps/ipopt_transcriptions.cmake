# nmpc_compare's ipopt_nmpc by both transcriptions of a scenario file
# (controllers.ipopt_nmpc.transcription): the condensed IpoptNmpc on the
# shipped paper and torque_limited scenarios, the multiple-shooting
# OcpIpoptNmpc (exact Hessian) on the same scenarios through SCENARIOS.
# Each pair's RMSE agree to the 6 digits printed; with PINNED, over the
# whole 10 s, they are also the figures CasADi + Ipopt and acados give at
# delta = 0.1 (issue 13): 0.111353 / 0.033535 rad, torque-limited
# 0.327344 / 0.105896.
# `value` (summary.csv's 12 decimals, 0 <= value < 10) rounded to 6
# decimals, as nmpc_compare prints it.
function(round6 value out)
  if(NOT value MATCHES "^([0-9])\\.([0-9][0-9][0-9][0-9][0-9][0-9][0-9])")
    message(FATAL_ERROR "unexpected value ${value}")
  endif()
  # A leading 1 keeps the digits' zeros from reading as octal.
  math(EXPR scaled "(1${CMAKE_MATCH_1}${CMAKE_MATCH_2} + 5) / 10 - 10000000")
  math(EXPR whole "${scaled} / 1000000")
  math(EXPR fraction "${scaled} % 1000000 + 1000000")
  string(SUBSTRING "${fraction}" 1 6 fraction)
  set(${out} "${whole}.${fraction}" PARENT_SCOPE)
endfunction()

file(REMOVE_RECURSE ${OUT})
execute_process(COMMAND ${EXE} --duration ${DURATION} --mismatch 0.1 --out ${OUT} --no-plots
                        --controllers ipopt_nmpc --scenario paper,torque_limited,${SCENARIOS}
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "nmpc_compare exited ${rc}\n${out}\n${err}")
endif()
file(STRINGS ${OUT}/summary.csv lines)
foreach(line IN LISTS lines)
  string(REPLACE "," ";" f "${line}")
  list(GET f 0 name)
  if(name STREQUAL "scenario")
    continue()  # the header
  endif()
  list(GET f 3 q1)
  list(GET f 4 q2)
  round6(${q1} q1)
  round6(${q2} q2)
  set(rmse_${name} "${q1}/${q2}")
endforeach()
foreach(pair "paper;paper_ms;0.111353/0.033535"
             "torque_limited;torque_limited_ms;0.327344/0.105896")
  list(GET pair 0 condensed)
  list(GET pair 1 shooting)
  list(GET pair 2 pinned)
  if(NOT DEFINED rmse_${condensed} OR NOT DEFINED rmse_${shooting})
    message(FATAL_ERROR "missing a row of ${condensed} or ${shooting}:\n${out}")
  endif()
  if(NOT rmse_${condensed} STREQUAL rmse_${shooting})
    message(FATAL_ERROR "${condensed}: condensed ${rmse_${condensed}}, "
                        "multiple shooting ${rmse_${shooting}}")
  endif()
  if(PINNED AND NOT rmse_${shooting} STREQUAL pinned)
    message(FATAL_ERROR "${shooting}: ${rmse_${shooting}}, the other solvers' ${pinned}")
  endif()
  message(STATUS "${condensed}: both transcriptions ${rmse_${shooting}}")
endforeach()
