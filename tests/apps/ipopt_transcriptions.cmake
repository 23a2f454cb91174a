# nmpc_compare's ipopt_nmpc by each transcription of a scenario file
# (controllers.ipopt_nmpc.transcription): the condensed IpoptNmpc on the
# shipped paper and torque_limited scenarios; through SCENARIOS, on the same
# scenarios, OcpIpoptNmpc by multiple shooting (exact Hessian) and by
# OcpIpopt's condensed transcription (Gauss-Newton).
# Each pair's RMSE agree within 5e-8 rad (10x below the 6 digits printed;
# measured: 6e-9 torque-limited), no step fails, and their Ipopt
# iteration counts differ (so that the second one did run the other
# transcription); with PINNED, over the whole 10 s, the RMSE are also the
# figures CasADi + Ipopt and acados give at delta = 0.1 (issue 13):
# 0.111353 / 0.033535 rad, torque-limited 0.327344 / 0.105896, within half
# a unit of their 6th decimal.
cmake_policy(SET CMP0054 NEW)

# `value` (0 <= value < 10, summary.csv's %.12g) in units of 1e-9, truncated.
function(nano value out)
  if(NOT value MATCHES "^([0-9])(\\.([0-9]*))?$")
    message(FATAL_ERROR "unexpected value ${value}")
  endif()
  string(SUBSTRING "${CMAKE_MATCH_3}000000000" 0 9 fraction)
  # A leading 1 keeps the digits' zeros from reading as octal.
  math(EXPR n "1${CMAKE_MATCH_1}${fraction} - 10000000000")
  set(${out} ${n} PARENT_SCOPE)
endfunction()

# Fails unless |a - b| <= tolerance (all in units of 1e-9).
function(expect_near a b tolerance what)
  math(EXPR d "${a} - ${b}")
  if(d LESS 0)
    math(EXPR d "-(${d})")
  endif()
  if(d GREATER tolerance)
    message(FATAL_ERROR "${what}: ${a} and ${b} (1e-9 rad) differ by ${d}")
  endif()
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
  list(GET f 13 iterations)
  list(GET f 14 failures)
  nano(${q1} q1)
  nano(${q2} q2)
  set(q1_${name} ${q1})
  set(q2_${name} ${q2})
  set(iterations_${name} ${iterations})
  if(NOT failures EQUAL 0)
    message(FATAL_ERROR "${name}: ${failures} failed steps")
  endif()
endforeach()
foreach(pair "paper;paper_ms;111353000;33535000"
             "torque_limited;torque_limited_ms;327344000;105896000"
             "paper;paper_ocp_condensed;111353000;33535000"
             "torque_limited;torque_limited_ocp_condensed;327344000;105896000")
  list(GET pair 0 condensed)
  list(GET pair 1 shooting)
  if(NOT DEFINED q1_${condensed} OR NOT DEFINED q1_${shooting})
    message(FATAL_ERROR "missing a row of ${condensed} or ${shooting}:\n${out}")
  endif()
  expect_near(${q1_${condensed}} ${q1_${shooting}} 50 "${condensed} rmse_q1")
  expect_near(${q2_${condensed}} ${q2_${shooting}} 50 "${condensed} rmse_q2")
  if(iterations_${condensed} STREQUAL iterations_${shooting})
    message(FATAL_ERROR "${condensed}: the same Ipopt iterations (${iterations_${shooting}}) "
                        "by both transcriptions: was the second one run?")
  endif()
  if(PINNED)
    list(GET pair 2 pinned_q1)
    list(GET pair 3 pinned_q2)
    expect_near(${q1_${shooting}} ${pinned_q1} 500 "${shooting} rmse_q1 against the pinned figure")
    expect_near(${q2_${shooting}} ${pinned_q2} 500 "${shooting} rmse_q2 against the pinned figure")
  endif()
  message(STATUS "${condensed}: both transcriptions ${q1_${shooting}} / ${q2_${shooting}} "
                 "(1e-9 rad), Ipopt iterations ${iterations_${condensed}} and "
                 "${iterations_${shooting}}")
endforeach()
