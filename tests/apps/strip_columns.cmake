# strip_columns(file columns out): the lines of a CSV file without the
# 0-based `columns` (a list), e.g. the measured timings that differ between
# runs, joined again with commas.
function(strip_columns file columns out)
  file(STRINGS ${file} lines)
  set(result "")
  foreach(line IN LISTS lines)
    string(REPLACE "," ";" fields "${line}")
    list(REMOVE_AT fields ${columns})
    string(JOIN "," kept ${fields})
    string(APPEND result "${kept}\n")
  endforeach()
  set(${out} "${result}" PARENT_SCOPE)
endfunction()
