# ctest: a resumed run ends exactly where an uninterrupted one does.
#   cmake -DCCGE=<ccge> -DDIR=<dir> -DTASK=<task> -DALGO=<algo> -DSTEPS=<total>
#         -DSPLIT=<steps of the first half> -DCKPT=<checkpoint every> [-DEXTRA=<flags;...>]
#         -P train_resume_equal.cmake
# Run A trains STEPS steps uninterrupted; run B trains SPLIT steps, then resumes to STEPS;
# run C trains STEPS with a single evaluation (evaluations must not touch the training).
# policy.bin, policy.hpp, best_policy.bin, best_policy.hpp and episodes.csv must be identical
# (the best policy survives the resume in the checkpoint), and eval.csv identical but for
# its timing columns; `ccge export` of A's checkpoint must reproduce A's policy, and
# `ccge export --best` its best policy, when A ended on an episode boundary (EXPORT_EQUAL).
foreach(v CCGE DIR TASK ALGO STEPS SPLIT CKPT)
  if(NOT DEFINED ${v})
    message(FATAL_ERROR "train_resume_equal.cmake: -D${v}=... is required")
  endif()
endforeach()
file(REMOVE_RECURSE ${DIR})
set(common --task ${TASK} --algo ${ALGO} --eval-episodes 3 --checkpoint-every ${CKPT} ${EXTRA})

function(run name)
  execute_process(COMMAND ${CCGE} ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out
                  ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${name} failed (${rc}):\n${out}\n${err}")
  endif()
  message(STATUS "${name}: ok")
endfunction()

run("A (uninterrupted)" train ${common} --steps ${STEPS} --eval-every ${CKPT} --out ${DIR}/a)
run("B (first part)" train ${common} --steps ${SPLIT} --eval-every ${CKPT} --out ${DIR}/b)
run("B (resumed)" train --resume ${DIR}/b --steps ${STEPS})
run("C (one evaluation)" train ${common} --steps ${STEPS} --eval-every ${STEPS} --out ${DIR}/c)

function(same what a b)
  file(SHA256 ${a} ha)
  file(SHA256 ${b} hb)
  if(NOT ha STREQUAL hb)
    message(FATAL_ERROR "${what}: ${a} and ${b} differ")
  endif()
  message(STATUS "${what}: identical (${ha})")
endfunction()

same("policy.bin, resumed" ${DIR}/a/policy.bin ${DIR}/b/policy.bin)
same("policy.hpp, resumed" ${DIR}/a/policy.hpp ${DIR}/b/policy.hpp)
same("best_policy.bin, resumed" ${DIR}/a/best_policy.bin ${DIR}/b/best_policy.bin)
same("best_policy.hpp, resumed" ${DIR}/a/best_policy.hpp ${DIR}/b/best_policy.hpp)
same("episodes.csv, resumed" ${DIR}/a/episodes.csv ${DIR}/b/episodes.csv)
same("policy.bin, one evaluation" ${DIR}/a/policy.bin ${DIR}/c/policy.bin)

# eval.csv without the three timing columns (steps_per_second, train_time_s, wall_time_s).
function(eval_without_timing path out_var)
  file(STRINGS ${path} lines)
  set(result "")
  foreach(line IN LISTS lines)
    string(REGEX REPLACE ",[^,]*,[^,]*,[^,]*$" "" line "${line}")
    string(APPEND result "${line}\n")
  endforeach()
  set(${out_var} "${result}" PARENT_SCOPE)
endfunction()
eval_without_timing(${DIR}/a/eval.csv eval_a)
eval_without_timing(${DIR}/b/eval.csv eval_b)
if(NOT eval_a STREQUAL eval_b)
  message(FATAL_ERROR "eval.csv differs (timing columns aside):\nA:\n${eval_a}\nB:\n${eval_b}")
endif()
message(STATUS "eval.csv, resumed: identical but for timing")

if(EXPORT_EQUAL)
  run("export of A's checkpoint" export --checkpoint ${DIR}/a/checkpoint.bin --out ${DIR}/export)
  same("policy.bin, exported" ${DIR}/a/policy.bin ${DIR}/export/policy.bin)
  if(EXISTS ${DIR}/export/best_policy.bin)
    message(FATAL_ERROR "export without --best wrote best_policy.bin")
  endif()
  run("export --best of A's checkpoint" export --best --checkpoint ${DIR}/a/checkpoint.bin
      --out ${DIR}/export)
  same("best_policy.bin, exported" ${DIR}/a/best_policy.bin ${DIR}/export/best_policy.bin)
  same("policy.bin, after export --best" ${DIR}/a/policy.bin ${DIR}/export/policy.bin)
  # The header differs from training's in its provenance line only.
  foreach(which a export)
    file(STRINGS ${DIR}/${which}/best_policy.hpp lines_${which} REGEX "ccge (train|export) \\(")
    file(READ ${DIR}/${which}/best_policy.hpp text)
    string(REGEX REPLACE "[^\n]*ccge (train|export) \\([^\n]*" "" body_${which} "${text}")
  endforeach()
  if(NOT lines_export MATCHES "ccge export \\(.*best evaluation at step")
    message(FATAL_ERROR "best_policy.hpp, exported: provenance line '${lines_export}'")
  endif()
  if(NOT body_a STREQUAL body_export)
    message(FATAL_ERROR "best_policy.hpp, exported: differs from training's beyond provenance")
  endif()
  message(STATUS "best_policy.hpp, exported: identical but for provenance (${lines_export})")
endif()
message(STATUS "resume equality: PASS")
