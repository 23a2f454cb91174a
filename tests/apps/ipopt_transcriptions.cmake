# nmpc_compare's ipopt_nmpc by each transcription of a scenario file
# (controllers.ipopt_nmpc.transcription): the default (auto: OcpIpoptNmpc
# by OcpIpopt's condensed transcription) on the shipped paper and
# torque_limited scenarios; through SCENARIOS, on the same scenarios, the
# paper-specific IpoptNmpc (condensed), OcpIpoptNmpc by multiple shooting
# (exact Hessian), and ocp_condensed named.
# Each pair's RMSE agree within 5e-8 rad (10x below the 6 digits printed;
# measured: 6e-9 torque-limited), no step fails, and their Ipopt
# iteration counts differ (so that the second one did run another class or
# transcription); with PINNED, over the whole 10 s, the RMSE are also the
# figures CasADi + Ipopt and acados give at delta = 0.1 (issue 13):
# 0.111353 / 0.033535 rad, torque-limited 0.327344 / 0.105896, within half
# a unit of their 6th decimal. The default and ocp_condensed named give the
# same RMSE and iterations to every digit of summary.csv.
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
  set(exact_q1_${name} ${q1})
  set(exact_q2_${name} ${q2})
  nano(${q1} q1)
  nano(${q2} q2)
  set(q1_${name} ${q1})
  set(q2_${name} ${q2})
  set(iterations_${name} ${iterations})
  if(NOT failures EQUAL 0)
    message(FATAL_ERROR "${name}: ${failures} failed steps")
  endif()
endforeach()
foreach(same "paper;paper_ocp_condensed" "torque_limited;torque_limited_ocp_condensed")
  list(GET same 0 default)
  list(GET same 1 named)
  if(NOT DEFINED exact_q1_${default} OR NOT DEFINED exact_q1_${named})
    message(FATAL_ERROR "missing a row of ${default} or ${named}:\n${out}")
  endif()
  foreach(field exact_q1 exact_q2 iterations)
    if(NOT ${field}_${default} STREQUAL ${field}_${named})
      message(FATAL_ERROR "${default}: ${field} ${${field}_${default}} by default, "
                          "${${field}_${named}} by ocp_condensed named: auto is not it")
    endif()
  endforeach()
endforeach()
foreach(pair "paper;paper_ms;111353000;33535000"
             "torque_limited;torque_limited_ms;327344000;105896000"
             "paper;paper_condensed;111353000;33535000"
             "torque_limited;torque_limited_condensed;327344000;105896000")
  list(GET pair 0 default)
  list(GET pair 1 other)
  if(NOT DEFINED q1_${default} OR NOT DEFINED q1_${other})
    message(FATAL_ERROR "missing a row of ${default} or ${other}:\n${out}")
  endif()
  expect_near(${q1_${default}} ${q1_${other}} 50 "${default} rmse_q1")
  expect_near(${q2_${default}} ${q2_${other}} 50 "${default} rmse_q2")
  if(iterations_${default} STREQUAL iterations_${other})
    message(FATAL_ERROR "${default}: the same Ipopt iterations (${iterations_${other}}) "
                        "by the default and the other: was the second one run?")
  endif()
  if(PINNED)
    list(GET pair 2 pinned_q1)
    list(GET pair 3 pinned_q2)
    expect_near(${q1_${other}} ${pinned_q1} 500 "${other} rmse_q1 against the pinned figure")
    expect_near(${q2_${other}} ${pinned_q2} 500 "${other} rmse_q2 against the pinned figure")
  endif()
  message(STATUS "${default}: the default and the other ${q1_${other}} / ${q2_${other}} "
                 "(1e-9 rad), Ipopt iterations ${iterations_${default}} and "
                 "${iterations_${other}}")
endforeach()
