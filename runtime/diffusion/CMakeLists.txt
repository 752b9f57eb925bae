# anim_diffusion: cosine schedule, q_sample, DDPM / respaced DDIM samplers, BPE, CFG, inpainting.
add_library(anim_diffusion STATIC sampler.cpp)
add_library(anim::diffusion ALIAS anim_diffusion)
target_link_libraries(anim_diffusion PUBLIC anim::model anim_schedule PRIVATE anim_warnings)
target_precompile_headers(anim_diffusion REUSE_FROM anim_torch_pch)

# Fixture parity checks (manifest-driven), shared by `motion check-reference` and the tests.
add_library(anim_reference_check STATIC reference_check.cpp)
add_library(anim::reference_check ALIAS anim_reference_check)
target_link_libraries(anim_reference_check PUBLIC anim::diffusion PRIVATE anim::eval_metrics anim_warnings)
target_precompile_headers(anim_reference_check REUSE_FROM anim_torch_pch)
