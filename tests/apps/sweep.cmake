# nmpc_compare --sweep: the runs do not depend on the number of threads,
# and shards merged give what one run gives (issue: scenario files and
# sweeps). Timings (mean_ms, median_ms, max_ms: columns 16-18 of
# sweep_runs.csv) are measured and differ; everything else must be equal.
include(${CMAKE_CURRENT_LIST_DIR}/strip_columns.cmake)
file(REMOVE_RECURSE ${OUT})
set(common --scenario ${SCENARIOS} --duration 0.3 --sweep 5 --seed 11 --no-plots
           --controllers ${CONTROLLERS})
function(run name)
  execute_process(COMMAND ${EXE} ${common} --out ${OUT}/${name} ${ARGN}
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${name} (${ARGN}) exited ${rc}\n${out}\n${err}")
  endif()
endfunction()
run(threads1 --threads 1)
run(threads2 --threads 2)
foreach(i 0 1 2)
  run(shard${i} --shard ${i}/3 --threads 2)
endforeach()
execute_process(COMMAND ${EXE} merge --no-plots --out ${OUT}/merged
                        ${OUT}/shard2 ${OUT}/shard0 ${OUT}/shard1/sweep_runs.csv
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "merge exited ${rc}\n${out}\n${err}")
endif()
# A merge of one run's own rows rewrites its summary byte for byte (the
# 17-digit numbers read back exactly).
execute_process(COMMAND ${EXE} merge --no-plots --out ${OUT}/remerged ${OUT}/threads2
                RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE err)
file(READ ${OUT}/threads2/sweep_summary.csv a)
file(READ ${OUT}/remerged/sweep_summary.csv b)
if(NOT rc EQUAL 0 OR NOT a STREQUAL b)
  message(FATAL_ERROR "merge of one run changed its summary (${rc}, ${err}):\n${a}\n${b}")
endif()

strip_columns(${OUT}/threads1/sweep_runs.csv "16;17;18" one)
strip_columns(${OUT}/threads2/sweep_runs.csv "16;17;18" two)
strip_columns(${OUT}/merged/sweep_runs.csv "16;17;18" merged)
string(REGEX MATCHALL "\n" lines "${one}")
list(LENGTH lines n)
string(REPLACE "," ";" controller_list "${CONTROLLERS}")
list(LENGTH controller_list c)
math(EXPR expected "1 + 2 * 5 * ${c}")
if(NOT n EQUAL expected)
  message(FATAL_ERROR "expected ${expected} lines in sweep_runs.csv, got ${n}:\n${one}")
endif()
if(NOT one STREQUAL two)
  message(FATAL_ERROR "runs differ between 1 and 2 threads:\n${one}\n${two}")
endif()
if(NOT one STREQUAL merged)
  message(FATAL_ERROR "3 shards merged differ from one run:\n${one}\n${merged}")
endif()
# The summary's RMSE rows (reproducible) are equal too; timing rows exist.
foreach(f threads1 merged)
  file(STRINGS ${OUT}/${f}/sweep_summary.csv rows_${f} REGEX ",rmse_q[12],")
  file(STRINGS ${OUT}/${f}/sweep_summary.csv timing_${f} REGEX ",mean_ms,")
endforeach()
list(LENGTH rows_merged r)
math(EXPR expected "2 * 2 * ${c}")
if(NOT rows_threads1 STREQUAL rows_merged OR NOT r EQUAL expected)
  message(FATAL_ERROR "summary RMSE rows differ:\n${rows_threads1}\n${rows_merged}")
endif()
list(LENGTH timing_merged t)
math(EXPR expected "2 * ${c}")
if(NOT t EQUAL expected)
  message(FATAL_ERROR "expected ${expected} mean_ms rows:\n${timing_merged}")
endif()

# Merging a shard twice, or a file that is not a sweep, is refused (exit 2).
foreach(bad "${OUT}/shard0;${OUT}/shard0" "${OUT}/threads1/sweep_summary.csv" "${OUT}/nothing")
  execute_process(COMMAND ${EXE} merge --no-plots --out ${OUT}/bad ${bad}
                  RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE err)
  if(NOT rc EQUAL 2 OR err STREQUAL "")
    message(FATAL_ERROR "merge ${bad}: exit ${rc}, expected 2 with a message\n${err}")
  endif()
  message(STATUS "merge ${bad}: ${err}")
endforeach()
message(STATUS "sweep: 1 thread == 2 threads == 3 shards merged\n${one}")
