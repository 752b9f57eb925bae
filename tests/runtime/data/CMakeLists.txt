anim_add_test(test_bandai_features SANITIZE SOURCES test_bandai_features.cpp LIBS anim::data LABELS unit)
anim_add_test(test_phrases SANITIZE SOURCES test_phrases.cpp LIBS anim::data LABELS unit)
anim_add_test(test_splits SANITIZE SOURCES test_splits.cpp LIBS anim::data LABELS unit)
anim_add_test(test_dataset_cache SANITIZE SOURCES test_dataset_cache.cpp LIBS anim::data LABELS unit)
anim_add_test(test_retime SOURCES test_retime.cpp LIBS anim::data LABELS unit)

# The data subcommands of `motion` built alone (same sources as the real CLI), so their fixed
# spellings are tested without building every other module the full CLI links.
if(ANIM_BUILD_TESTS)
  set(_m ${CMAKE_SOURCE_DIR}/runtime/app/motion)
  add_executable(motion_data_cli ${_m}/main.cpp ${_m}/cmd_bvh.cpp ${_m}/cmd_features.cpp
                                 ${_m}/cmd_dataset.cpp)
  target_link_libraries(motion_data_cli PRIVATE anim::data CLI11::CLI11 anim_warnings)
  target_compile_definitions(motion_data_cli PRIVATE ANIM_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                                                     ANIM_SHARED_DIR="${ANIM_SHARED_DIR}")
  anim_add_test(test_cli_data SANITIZE SOURCES test_cli_data.cpp LIBS anim::data LABELS integration)
  if(TARGET test_cli_data)
    add_dependencies(test_cli_data motion_data_cli)
    target_compile_definitions(test_cli_data PRIVATE MOTION_CLI="$<TARGET_FILE:motion_data_cli>")
  endif()
endif()
anim_add_test(test_bandai_labels SOURCES test_bandai_labels.cpp LIBS anim::data LABELS unit)
