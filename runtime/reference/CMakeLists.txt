# anim_reference_check: fixture parity with the authors' reference outputs (manifest-driven), for
# `motion check-reference` and the parity tests. A tool above the production diffusion library:
# it reads JSON fixtures and uses the jerk metrics, which the daemon's sampler never needs.
add_library(anim_reference_check STATIC reference_check.cpp)
add_library(anim::reference_check ALIAS anim_reference_check)
target_link_libraries(anim_reference_check PUBLIC anim::diffusion PRIVATE anim::eval_metrics anim_warnings)
target_precompile_headers(anim_reference_check REUSE_FROM anim_torch_pch)
