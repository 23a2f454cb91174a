# nmpc_compare with GP controllers: the first run trains and saves the four
# GPs of the mismatch, the second loads them and gives the same summary.
file(REMOVE_RECURSE ${OUT})
foreach(run first second)
  execute_process(COMMAND ${EXE} --duration 0.3 --mismatch 0.2 --out ${OUT} --no-plots
                          --controllers gp_id,gp_mpc_sparse,gp_nmpc_sparse
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${run} run exited ${rc}\n${out}\n${err}")
  endif()
  file(READ ${OUT}/summary.csv summary_${run})
  set(err_${run} "${err}")
endforeach()
# Saved under delta<trial>_<hash of plant, nominal, excitation, GP options>.
foreach(f fd_q1 fd_q2 id_q1 id_q2)
  file(GLOB saved ${OUT}/gp_models/delta0.2_*_${f}.gp)
  list(LENGTH saved n)
  if(NOT n EQUAL 1)
    message(FATAL_ERROR "GP file ${f} was not saved once: '${saved}'")
  endif()
endforeach()
if(NOT err_first MATCHES "trained the 4 GPs" OR NOT err_second MATCHES "loaded the 4 GPs")
  message(FATAL_ERROR "expected training, then loading:\n${err_first}\n${err_second}")
endif()
# RMSE columns (4, 5) of both runs must agree: the loaded GPs predict alike.
string(REGEX MATCHALL "paper,[a-z_]+,0.2,[^,]+,[^,]+" a "${summary_first}")
string(REGEX MATCHALL "paper,[a-z_]+,0.2,[^,]+,[^,]+" b "${summary_second}")
if(NOT a STREQUAL b OR a STREQUAL "")
  message(FATAL_ERROR "RMSE differ between training and loading:\n${a}\n${b}")
endif()
message(STATUS "GPs trained, saved, reloaded; same RMSE: ${a}")
