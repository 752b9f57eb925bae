anim_add_test(test_reference_parity SOURCES test_reference_parity.cpp LIBS anim::reference_check
              LABELS unit)
anim_add_test(test_flowmdm SOURCES test_flowmdm.cpp LIBS anim::reference_check LABELS unit)
anim_add_test(test_model_weights_io SOURCES test_weights_io.cpp LIBS anim::reference_check
              LABELS unit)
foreach(t test_reference_parity test_flowmdm test_model_weights_io)
  if(TARGET ${t})
    target_precompile_headers(${t} REUSE_FROM anim_torch_pch)
  endif()
endforeach()

# `motion check-reference` on the shared fixtures must pass (exit 0).
if(ANIM_BUILD_TESTS AND TARGET motion)
  add_test(NAME motion_check_reference
           COMMAND motion check-reference ${ANIM_SHARED_DIR}/fixtures/flowmdm-reference)
  set_tests_properties(motion_check_reference PROPERTIES LABELS integration)
  # And it must fail on a folder that is not a fixture set.
  add_test(NAME motion_check_reference_rejects_bad_dir
           COMMAND motion check-reference ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(motion_check_reference_rejects_bad_dir PROPERTIES WILL_FAIL TRUE
                       LABELS integration)
endif()
