# The README's scenario file example runs: the ```yaml block that starts with
# "# my.yaml" is written to OUT/my.yaml and given to nmpc_compare, which must
# accept it and run (briefly); its trials are named as the README says.
file(READ ${README} readme)
string(FIND "${readme}" "```yaml\n# my.yaml" begin)
if(begin EQUAL -1)
  message(FATAL_ERROR "README.md has no ```yaml block starting with '# my.yaml'")
endif()
math(EXPR begin "${begin} + 8")
string(SUBSTRING "${readme}" ${begin} -1 rest)
string(FIND "${rest}" "```" end)
string(SUBSTRING "${rest}" 0 ${end} yaml)
file(REMOVE_RECURSE ${OUT})
file(WRITE ${OUT}/my.yaml "${yaml}")
execute_process(COMMAND ${EXE} --scenario ${OUT}/my.yaml --controllers pd_id,nmpc
                        --duration 0.2 --no-plots --out ${OUT}
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "the README's scenario example fails (${rc}):\n${yaml}\n${out}\n${err}")
endif()
file(READ ${OUT}/summary.csv summary)
if(NOT summary MATCHES "heavy_tip,nmpc,0.2," OR NOT summary MATCHES "heavy_tip,nmpc,light_model,")
  message(FATAL_ERROR "unexpected rows:\n${summary}")
endif()
message(STATUS "README scenario example runs:\n${summary}")
