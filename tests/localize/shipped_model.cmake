# End-to-end check of the shipped model (models/README.md): generates HOMES procedural homes
# with seeds from SEED (disjoint from training, validation and the model card's held-out set),
# cuts a FoV 90° / pitch-roll ±10° test set from them, runs `spvloc eval` with MODEL and fails
# when the top-1 or top-3 recall at 1 m falls below MIN_RECALL / MIN_TOP3 (fractions). One
# thread: ctest runs two tests at once on two cores.
# cmake -DSPVLOC=bin/spvloc -DMODEL=m.safetensors -DOUT=dir -DSEED=N -DHOMES=K
#       -DMIN_RECALL=r -DMIN_TOP3=r -P shipped_model.cmake
foreach(var SPVLOC MODEL OUT SEED HOMES MIN_RECALL MIN_TOP3)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "shipped_model.cmake: -D${var}=... is required")
  endif()
endforeach()

function(run)
  execute_process(COMMAND ${ARGV} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGV}\n${out}\n${err}")
  endif()
endfunction()

file(REMOVE_RECURSE ${OUT})
set(scenes)
math(EXPR last "${SEED} + ${HOMES} - 1")
foreach(seed RANGE ${SEED} ${last})
  run(${SPVLOC} synth --seed ${seed} --furnished --out ${OUT}/home_${seed})
  list(APPEND scenes ${OUT}/home_${seed})
endforeach()
run(${SPVLOC} testset ${scenes} --out ${OUT}/testset --fov 90 --pitch-range 10 --roll-range 10
    --per-pano 2 --furniture both --seed 1)
run(${SPVLOC} eval --testset ${OUT}/testset --model ${MODEL} --threads 1 --json ${OUT}/eval.json)

file(READ ${OUT}/eval.json report)
string(JSON queries GET "${report}" n)
string(JSON recall GET "${report}" 6d recall_1m)
string(JSON top3 GET "${report}" 6d top3_recall_1m)
string(JSON chance GET "${report}" chance_recall_1m)
message(STATUS "${queries} queries: top-1 R@1m ${recall}, top-3 ${top3}, chance ${chance} "
               "(floors ${MIN_RECALL} / ${MIN_TOP3})")
if(recall LESS MIN_RECALL OR top3 LESS MIN_TOP3)
  message(FATAL_ERROR "recall below the model card's floor: top-1 ${recall} < ${MIN_RECALL} "
                      "or top-3 ${top3} < ${MIN_TOP3}")
endif()
