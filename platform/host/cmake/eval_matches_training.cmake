# ctest: `ccge eval` of a finished run's policy.bin reproduces the run's last evaluation.
#   cmake -DCCGE=<ccge> -DRUN=<run directory> -DTASK=<task> -DEPISODES=<its --eval-episodes>
#         -P eval_matches_training.cmake
# The run must have evaluated at its last step (the policy it exported). Return, targets,
# crash rate and length of the policy on the same EPISODES episodes must equal eval.csv's last
# row exactly (both are printed with %.9g): same episodes, same network, same arithmetic.
foreach(v CCGE RUN TASK EPISODES)
  if(NOT DEFINED ${v})
    message(FATAL_ERROR "eval_matches_training.cmake: -D${v}=... is required")
  endif()
endforeach()
set(json ${RUN}/eval-check.json)
file(REMOVE ${json})
execute_process(COMMAND ${CCGE} eval --task ${TASK} --policy ${RUN} --episodes ${EPISODES}
                        --json ${json}
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "ccge eval failed (${rc}):\n${out}\n${err}")
endif()
message(STATUS "${out}")
file(READ ${json} summary)
string(REGEX MATCH "\"policy\": {[^}]*}" policy "${summary}")
file(STRINGS ${RUN}/eval.csv lines)
list(GET lines 0 header)
list(GET lines -1 last)
string(REPLACE "," ";" names "${header}")
string(REPLACE "," ";" values "${last}")
foreach(field mean_return mean_targets crash_rate mean_length)
  list(FIND names ${field} i)
  if(i LESS 0)
    message(FATAL_ERROR "eval.csv has no column ${field}")
  endif()
  list(GET values ${i} want)
  # The number as written (string(JSON) would reformat it).
  string(REGEX MATCH "\"${field}\": ([^,\n]*)" m "${policy}")
  set(got "${CMAKE_MATCH_1}")
  if(NOT got STREQUAL want)
    message(FATAL_ERROR "${field}: ccge eval gives ${got}, the run's last evaluation ${want}")
  endif()
  message(STATUS "${field}: ${got} (the same as eval.csv)")
endforeach()
