# End-to-end check of the shipped model (models/README.md): generates HOMES procedural homes
# with seeds from SEED (disjoint from training, validation and the model card's held-out set),
# cuts a FoV 90° / pitch-roll ±10° test set from them, runs `spvloc eval` with MODEL and fails
# when, under the paper's protocol, the top-1 or top-3 recall at 1 m falls below MIN_RECALL /
# MIN_TOP3 (fractions), or the top-1 recall with the top 3 refined once and re-ranked
# (--refine 1 --refine-candidates 3) falls below MIN_RERANK, or the top-3 recall with the
# candidates spaced 1 m apart (--candidate-spacing 1) falls below MIN_SPACED_TOP3 or its top-1
# differs from the plain one; and when the default (recommended) pipeline's top-1 falls below
# MIN_RECOMMENDED, or its confidence's AUROC below MIN_AUROC (the file must carry a confidence
# model fitted for that pipeline).
# One thread: ctest runs two tests at once on two cores.
# cmake -DSPVLOC=bin/spvloc -DMODEL=m.safetensors -DOUT=dir -DSEED=N -DHOMES=K
#       -DMIN_RECALL=r -DMIN_TOP3=r -DMIN_RERANK=r -DMIN_SPACED_TOP3=r -DMIN_RECOMMENDED=r
#       -DMIN_AUROC=a -P shipped_model.cmake
foreach(var SPVLOC MODEL OUT SEED HOMES MIN_RECALL MIN_TOP3 MIN_RERANK MIN_SPACED_TOP3
        MIN_RECOMMENDED MIN_AUROC)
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
set(eval ${SPVLOC} eval --testset ${OUT}/testset --model ${MODEL} --threads 1)
run(${eval} --protocol paper --json ${OUT}/eval.json)
run(${eval} --protocol paper --refine 1 --refine-candidates 3 --json ${OUT}/eval_rerank.json)
run(${eval} --protocol paper --candidate-spacing 1 --json ${OUT}/eval_spaced.json)
run(${eval} --json ${OUT}/eval_recommended.json)

file(READ ${OUT}/eval.json report)
string(JSON queries GET "${report}" n)
string(JSON recall GET "${report}" 6d recall_1m)
string(JSON top3 GET "${report}" 6d top3_recall_1m)
string(JSON chance GET "${report}" chance_recall_1m)
file(READ ${OUT}/eval_rerank.json report)
string(JSON rerank GET "${report}" 6d recall_1m)
file(READ ${OUT}/eval_spaced.json report)
string(JSON spaced_top1 GET "${report}" 6d recall_1m)
string(JSON spaced_top3 GET "${report}" 6d top3_recall_1m)
file(READ ${OUT}/eval_recommended.json report)
string(JSON recommended GET "${report}" 6d recall_1m)
string(JSON auroc ERROR_VARIABLE no_calibration GET "${report}" calibration auroc)
if(no_calibration)
  message(FATAL_ERROR "${MODEL} has no confidence model for the recommended pipeline "
                      "(spvloc eval --fit-confidence on the selection set)")
endif()
message(STATUS "${queries} queries: top-1 R@1m ${recall}, top-3 ${top3}, re-ranked top-1 "
               "${rerank}, spaced top-3 ${spaced_top3}, recommended top-1 ${recommended} "
               "(confidence AUROC ${auroc}), chance ${chance} (floors ${MIN_RECALL} / "
               "${MIN_TOP3} / ${MIN_RERANK} / ${MIN_SPACED_TOP3} / ${MIN_RECOMMENDED} / "
               "${MIN_AUROC})")
if(recall LESS MIN_RECALL OR top3 LESS MIN_TOP3 OR rerank LESS MIN_RERANK OR
   spaced_top3 LESS MIN_SPACED_TOP3 OR recommended LESS MIN_RECOMMENDED OR auroc LESS MIN_AUROC)
  message(FATAL_ERROR "below the model card's floor: top-1 ${recall} < ${MIN_RECALL}, "
                      "top-3 ${top3} < ${MIN_TOP3}, re-ranked ${rerank} < ${MIN_RERANK}, "
                      "spaced top-3 ${spaced_top3} < ${MIN_SPACED_TOP3}, recommended top-1 "
                      "${recommended} < ${MIN_RECOMMENDED} or AUROC ${auroc} < ${MIN_AUROC}")
endif()
if(NOT spaced_top1 EQUAL recall)
  message(FATAL_ERROR "spacing the candidates changed the top-1: ${spaced_top1} != ${recall}")
endif()
