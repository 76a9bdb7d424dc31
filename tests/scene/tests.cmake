# CLI checks of the scene commands (binary from the spvloc_cli target).
if(SPVLOC_BUILD_TOOLS)
  set(scene_cli_out ${SPVLOC_TEST_OUTPUT_DIR}/scene_cli)
  # synth refuses a folder that holds files (an earlier run's home): start from none.
  add_test(NAME scene_cli_synth_clean COMMAND ${CMAKE_COMMAND} -E rm -rf ${scene_cli_out}/home5)
  set_tests_properties(scene_cli_synth_clean PROPERTIES FIXTURES_SETUP scene_cli_fresh)
  add_test(NAME scene_cli_synth
    COMMAND $<TARGET_FILE:spvloc_cli> synth --seed 5 --out ${scene_cli_out}/home5 --furnished)
  set_tests_properties(scene_cli_synth PROPERTIES FIXTURES_REQUIRED scene_cli_fresh)
  add_test(NAME scene_cli_info_synth COMMAND $<TARGET_FILE:spvloc_cli> info ${scene_cli_out}/home5 --json)
  set_tests_properties(scene_cli_info_synth PROPERTIES DEPENDS scene_cli_synth
    PASS_REGULAR_EXPRESSION "\"floor_area_m2\": [0-9.]+.*\"panoramas\": [1-9]"
    FAIL_REGULAR_EXPRESSION "\"rooms\": 0[,\n]")
  add_test(NAME scene_cli_convert_zind
    COMMAND $<TARGET_FILE:spvloc_cli> convert-zind ${SPVLOC_TEST_DATA_DIR}/scene/zind_tour/0001
            ${scene_cli_out}/zind)
  set_tests_properties(scene_cli_convert_zind PROPERTIES
    PASS_REGULAR_EXPRESSION "scene_00010: floor_01, 2 rooms, 4 panoramas \\(1 images\\)")
  add_test(NAME scene_cli_info_zind
    COMMAND $<TARGET_FILE:spvloc_cli> info ${scene_cli_out}/zind/scene_00010 --json)
  set_tests_properties(scene_cli_info_zind PROPERTIES DEPENDS scene_cli_convert_zind
    PASS_REGULAR_EXPRESSION "\"doors\": 1,.*\"floor_area_m2\": 31.5[0-9]*,.*\"panoramas\": 4,.*\"rooms\": 2,.*\"windows\": 1")
  add_test(NAME scene_cli_info_zind_panoramas
    COMMAND $<TARGET_FILE:spvloc_cli> info ${scene_cli_out}/zind/scene_00010)
  set_tests_properties(scene_cli_info_zind_panoramas PROPERTIES DEPENDS scene_cli_convert_zind
    PASS_REGULAR_EXPRESSION "room 0 \\(living room\\).*room 1 \\(bedroom\\).*panorama floor_01_partial_room_00_pano_1 at \\([-0-9.]+, [-0-9.]+, 1.50\\) m: room 0.*panorama floor_01_partial_room_02_pano_3 at [^\n]*: room 1")
  add_test(NAME scene_cli_info_bad_input
    COMMAND $<TARGET_FILE:spvloc_cli> info ${SPVLOC_TEST_DATA_DIR}/scene/make_two_rooms.py)
  set_tests_properties(scene_cli_info_bad_input PROPERTIES
    PASS_REGULAR_EXPRESSION "error: [^\n]*make_two_rooms.py: malformed JSON")
endif()
