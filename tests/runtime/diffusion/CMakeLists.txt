anim_add_test(test_sampler SOURCES test_sampler.cpp LIBS anim::reference_check LABELS unit)
if(TARGET test_sampler)
  target_precompile_headers(test_sampler REUSE_FROM anim_torch_pch)
endif()
