# CLI checks of prepare/localize (binary from the spvloc_cli target). The doctest case "CLI
# fixtures" writes random mini weights, a home, a home without floors and query photos.
if(SPVLOC_BUILD_TOOLS)
  set(loc_cli ${SPVLOC_TEST_OUTPUT_DIR}/localize_cli)
  set(spvloc_bin $<TARGET_FILE:spvloc_cli>)
  add_test(NAME localize_cli_fixtures COMMAND ${target} "--test-case=CLI fixtures*")
  set_tests_properties(localize_cli_fixtures PROPERTIES FIXTURES_SETUP localize_cli_data)
  add_test(NAME localize_cli_prepare COMMAND ${spvloc_bin} prepare ${loc_cli}/home
           --model ${loc_cli}/mini_a.safetensors --grid rooms --out ${loc_cli}/cache_a.safetensors)
  set_tests_properties(localize_cli_prepare PROPERTIES FIXTURES_REQUIRED localize_cli_data
    FIXTURES_SETUP localize_cli_cache PASS_REGULAR_EXPRESSION "[0-9]+ reference panoramas \\(rooms grid")
  # name | pass regex | ^-separated arguments after `spvloc localize` (or `spvloc prepare ...`)
  set(loc_cases
    "json_from_cache|\"candidates\": ..*\"position_m\": ..*\"quaternion_wxyz\": ..*\"score\":.*\"reference_index\":.*\"timing_ms\"|--cache^${loc_cli}/cache_a.safetensors^--model^${loc_cli}/mini_a.safetensors^--image^${loc_cli}/query.png^--fov^90^--json"
    "verified_json|\"confidence\": null,.*\"ambiguous\": [a-z]+,.*\"candidates\": ..*\"verification\": 0\\.[0-9]+.*\"confidence\": null.*\"verify\": [0-9]|--cache^${loc_cli}/cache_a.safetensors^--model^${loc_cli}/mini_a.safetensors^--image^${loc_cli}/query.png^--fov^90^--json"
    "list_fields|\"image\":\".*query.png\".*\"yaw_deg\":.*\"roll_deg\":.*\"room\":[n{].*\"error\":{\"translation_m\".*\n.*\"image\":\".*a.png\"|--scene^${loc_cli}/home^--model^${loc_cli}/mini_a.safetensors^--list^${loc_cli}/fields.txt^--json"
    "list_bad_field|line 1: unknown field 'focal=24'|--scene^${loc_cli}/home^--model^${loc_cli}/mini_a.safetensors^--list^${loc_cli}/bad_field.txt"
    "list_without_fov|query.png: no FoV: give --fov DEG.*a.png: no FoV.*3 of 3 images failed|--cache^${loc_cli}/cache_a.safetensors^--model^${loc_cli}/mini_a.safetensors^--list^${loc_cli}/batch.txt"
    "cache_with_grid|--grid-step sets how references are prepared. a --cache holds references|--cache^${loc_cli}/cache_a.safetensors^--model^${loc_cli}/mini_a.safetensors^--image^${loc_cli}/query.png^--fov^90^--grid-step^2"
    "batch_viz_folder|wrote .*batch_viz/a.png.*wrote .*batch_viz/b.png|--cache^${loc_cli}/cache_a.safetensors^--model^${loc_cli}/mini_a.safetensors^--images^${loc_cli}/queries^--fov^60^--viz^${loc_cli}/batch_viz"
    "exif_fov|FoV 6[0-9].[0-9] deg from EXIF FocalLengthIn35mmFilm 26 mm.*\"fov_deg\": 6[0-9].*\"fov_source\": \"EXIF FocalLengthIn35mmFilm 26 mm\"|--cache^${loc_cli}/cache_a.safetensors^--model^${loc_cli}/mini_a.safetensors^--image^${loc_cli}/exif.jpg^--json"
    "scene_refine_viz|wrote .*viz.png|--scene^${loc_cli}/home^--model^${loc_cli}/mini_a.safetensors^--image^${loc_cli}/query.png^--fov^70^--grid^rooms^--refine^2^--top^2^--viz^${loc_cli}/viz.png^--gt^1,1,1.4,30"
    "rerank_json|\"refined_score\":.*\"refined_score\":.*\"timing_ms\"|--scene^${loc_cli}/home^--model^${loc_cli}/mini_a.safetensors^--image^${loc_cli}/query.png^--fov^70^--grid^rooms^--refine^1^--top^2^--refine-candidates^2^--json"
    "rerank_without_refine|--refine-candidates must be 1 without refinement|--cache^${loc_cli}/cache_a.safetensors^--model^${loc_cli}/mini_a.safetensors^--image^${loc_cli}/query.png^--fov^90^--refine-candidates^2"
    "rerank_beyond_top|--refine-candidates must be in \\[1, --top = 2\\], got 3|--cache^${loc_cli}/cache_a.safetensors^--model^${loc_cli}/mini_a.safetensors^--image^${loc_cli}/query.png^--fov^90^--top^2^--refine^1^--refine-candidates^3"
    "batch_folder|\"image\":\".*a.png\".*\n.*\"image\":\".*b.jpg\"|--cache^${loc_cli}/cache_a.safetensors^--model^${loc_cli}/mini_a.safetensors^--images^${loc_cli}/queries^--fov^60^--json"
    "unreadable_image|error: .*missing.png: cannot read image|--cache^${loc_cli}/cache_a.safetensors^--model^${loc_cli}/mini_a.safetensors^--image^${loc_cli}/missing.png^--fov^90"
    "empty_image|error: .*empty.png: cannot read image|--cache^${loc_cli}/cache_a.safetensors^--model^${loc_cli}/mini_a.safetensors^--image^${loc_cli}/empty.png^--fov^90"
    "batch_goes_on|localize: error: .*empty.png: cannot read image.*queries/a.png.*1 of 3 images failed|--cache^${loc_cli}/cache_a.safetensors^--model^${loc_cli}/mini_a.safetensors^--list^${loc_cli}/batch.txt^--fov^90^--json"
    "fov_missing|query.png: no FoV: give --fov DEG .or fov= on its --list line.. the photo has no EXIF|--cache^${loc_cli}/cache_a.safetensors^--model^${loc_cli}/mini_a.safetensors^--image^${loc_cli}/query.png"
    "fov_out_of_range|--fov 180.0+ must lie in \\(0, 180\\)|--cache^${loc_cli}/cache_a.safetensors^--model^${loc_cli}/mini_a.safetensors^--image^${loc_cli}/query.png^--fov^180"
    "cache_other_model|error: reference cache .*does not match: model fingerprint|--cache^${loc_cli}/cache_a.safetensors^--model^${loc_cli}/mini_b.safetensors^--image^${loc_cli}/query.png^--fov^90"
    "scene_and_cache|give exactly one of --scene SCENE or --cache CACHE|--model^${loc_cli}/mini_a.safetensors^--image^${loc_cli}/query.png^--fov^90"
    "panorama_json|\"panorama\": true,.*\"heading_deg\":.*\"candidates\": ..*\"support\":.*\"agreeing_views\":.*\"error\":|--cache^${loc_cli}/cache_a.safetensors^--model^${loc_cli}/mini_a.safetensors^--image^${loc_cli}/pano.png^--panorama^--json^--gt^1,1,1.4,30"
    "panorama_viz|wrote .*pano_viz.png .view [0-9]+ of the panorama.|--scene^${loc_cli}/home^--model^${loc_cli}/mini_a.safetensors^--image^${loc_cli}/pano.png^--panorama^--views^4^--viz^${loc_cli}/pano_viz.png"
    "panorama_with_fov|an equirectangular panorama has no --fov|--cache^${loc_cli}/cache_a.safetensors^--model^${loc_cli}/mini_a.safetensors^--image^${loc_cli}/pano.png^--panorama^--fov^90"
    "views_without_panorama|--views N cuts panoramas: it needs --panorama|--cache^${loc_cli}/cache_a.safetensors^--model^${loc_cli}/mini_a.safetensors^--image^${loc_cli}/query.png^--fov^90^--views^4"
    "wide_fov_panorama|pano.png: a 2:1 image with a FoV of 179 deg looks like an equirectangular panorama|--cache^${loc_cli}/cache_a.safetensors^--model^${loc_cli}/mini_a.safetensors^--image^${loc_cli}/pano.png^--fov^179"
    "panorama_not_2to1|query.png.*twice as wide as high, got 128x128|--cache^${loc_cli}/cache_a.safetensors^--model^${loc_cli}/mini_a.safetensors^--image^${loc_cli}/query.png^--panorama"
    "prepare_no_floor|error: .*no room with a floor|prepare^${loc_cli}/no_floor^--model^${loc_cli}/mini_a.safetensors^--out^${loc_cli}/nf.safetensors")
  foreach(case IN LISTS loc_cases)
    string(REPLACE "|" ";" parts "${case}")
    string(REPLACE "^" ";" parts "${parts}")
    list(GET parts 0 name)
    list(GET parts 1 regex)
    list(SUBLIST parts 2 -1 cli_args)
    list(GET cli_args 0 first)
    if(NOT first STREQUAL "prepare")
      list(PREPEND cli_args localize)
    endif()
    add_test(NAME localize_cli_${name} COMMAND ${spvloc_bin} ${cli_args})
    set_tests_properties(localize_cli_${name} PROPERTIES
      FIXTURES_REQUIRED "localize_cli_data;localize_cli_cache" PASS_REGULAR_EXPRESSION "${regex}")
  endforeach()
  # A panorama test set (FoV 360, written by the doctest case) scored by spvloc eval.
  add_test(NAME localize_cli_panorama_set COMMAND ${target} "--test-case=panorama test sets*")
  set_tests_properties(localize_cli_panorama_set PROPERTIES FIXTURES_SETUP localize_panorama_set
    RESOURCE_LOCK localize_cli_files)
  add_test(NAME localize_cli_panorama_eval COMMAND ${spvloc_bin} eval
           --testset ${SPVLOC_TEST_OUTPUT_DIR}/panorama_testset/set
           --model ${loc_cli}/mini_a.safetensors --views 2 --protocol paper)
  set_tests_properties(localize_cli_panorama_eval PROPERTIES
    FIXTURES_REQUIRED "localize_cli_data;localize_panorama_set" RESOURCE_LOCK localize_cli_files
    PASS_REGULAR_EXPRESSION "[0-9]+ queries in 1 scene.*\n6D .*\n2D ")
  # The module's own suite (test `localize`) runs the "CLI fixtures" case too and rewrites the
  # files while the CLI cases read them: never run them at the same time.
  list(TRANSFORM loc_cases REPLACE "^([^|]*)\\|.*" "localize_cli_\\1" OUTPUT_VARIABLE loc_case_tests)
  set_tests_properties(localize localize_cli_fixtures localize_cli_prepare ${loc_case_tests}
    PROPERTIES RESOURCE_LOCK localize_cli_files)
endif()

# The shipped model (models/README.md) on a small fixed test set: 6 homes with seeds
# 20001000–20001005 (outside training, validation and the model card's held-out homes), 244
# queries, FoV 90, pitch/roll ±10, global 1.2 m grid. Measured for the shipped file (the long
# run's step 81,000, mini-q256, 2026-12-25): paper protocol top-1 R@1m 69.3 %, top-3 84.8 %,
# top-1 with the top 3 refined and re-ranked 73.0 %, top-3 with the candidates spaced 1 m apart
# 92.6 %; the recommended pipeline (default) top-1 73.8 % with a confidence AUROC of 0.732;
# chance 3.3 %. The floors sit 4–5 points (AUROC 0.08) below.
# Retraining the model means refitting its confidence and re-measuring and moving them.
if(SPVLOC_BUILD_TOOLS)
  add_test(NAME localize_shipped_model COMMAND ${CMAKE_COMMAND} -DSPVLOC=$<TARGET_FILE:spvloc_cli>
    -DMODEL=${PROJECT_SOURCE_DIR}/models/spvloc-mini.safetensors
    -DOUT=${SPVLOC_TEST_OUTPUT_DIR}/shipped_model -DSEED=20001000 -DHOMES=6
    -DMIN_RECALL=0.65 -DMIN_TOP3=0.80 -DMIN_RERANK=0.68 -DMIN_SPACED_TOP3=0.88
    -DMIN_RECOMMENDED=0.69 -DMIN_AUROC=0.65
    -P ${CMAKE_CURRENT_SOURCE_DIR}/localize/shipped_model.cmake)
  set_tests_properties(localize_shipped_model PROPERTIES TIMEOUT 900)
endif()
