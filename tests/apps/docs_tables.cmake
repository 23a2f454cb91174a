# The RMSE the docs print are what nmpc_compare gives now: one default run
# (every controller, mismatch 10, 20 and 30 %, both scenarios, 10 s), then
# each row of the results tables, rounded as printed (4 decimals), against
# the run's summary.csv:
#   README.md               the paper scenario at 10 %   (| name | 10 % | q1 | q2 | ...)
#   docs/comparison.md      the paper scenario, 10-30 %  (the same columns)
#   docs/torque_limits.md   torque_limited at 30 %       (| name | q1 | q2 | ...)
# A controller whose closed loop changes fails here until its rows are
# measured again.
file(REMOVE_RECURSE ${OUT})
execute_process(COMMAND ${EXE} --no-plots --out ${OUT}
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "nmpc_compare exited ${rc}\n${out}\n${err}")
endif()
set(program [=[
# summary.csv first: rmse of (scenario, controller, mismatch in %).
FNR == 1 { file++ }
file == 1 && FNR > 1 {
  split($0, f, ",")
  key = f[1] " " f[2] " " int(f[3] * 100 + 0.5)
  q1[key] = sprintf("%.4f", f[4]); q2[key] = sprintf("%.4f", f[5])
  next
}
# A table row: | controller | NN % | q1 | q2 | ... or (torque_limits.md)
# | controller | q1 | q2 | ...
file > 1 && /^\| [a-z0-9_]+ \| / {
  n = split($0, c, "|")
  for (i = 1; i <= n; i++) gsub(/^ +| +$/, "", c[i])
  if (c[3] ~ /^[0-9]+ %$/) {
    key = "paper " c[2] " " (c[3] + 0); a = c[4]; b = c[5]
  } else if (FILENAME ~ /torque_limits/ && c[3] ~ /^[0-9]+\.[0-9]+$/) {
    key = "torque_limited " c[2] " 30"; a = c[3]; b = c[4]
  } else {
    next
  }
  rows++
  if (!(key in q1)) { print FILENAME ": no run for " key; next }
  if (q1[key] != a || q2[key] != b) {
    print FILENAME ": " key " prints " a " / " b ", the run gives " q1[key] " / " q2[key]
  }
}
END { print "rows " rows }
]=])
execute_process(COMMAND awk "${program}" ${OUT}/summary.csv ${DOCS}/README.md
                        ${DOCS}/docs/comparison.md ${DOCS}/docs/torque_limits.md
                RESULT_VARIABLE rc OUTPUT_VARIABLE report ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "awk exited ${rc}: ${err}")
endif()
string(STRIP "${report}" report)
# 8 README rows, 39 in comparison.md, 13 in torque_limits.md.
if(NOT report STREQUAL "rows 60")
  message(FATAL_ERROR "the docs' tables against this run:\n${report}\n(expected: rows 60 and nothing else)")
endif()
message(STATUS "60 rows of README.md, docs/comparison.md and docs/torque_limits.md match the run")
