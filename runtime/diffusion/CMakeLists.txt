# anim_diffusion: q_sample, DDPM / respaced DDIM samplers, BPE, CFG, inpainting.
add_library(anim_diffusion STATIC sampler.cpp)
add_library(anim::diffusion ALIAS anim_diffusion)
target_link_libraries(anim_diffusion PUBLIC anim::model anim_schedule PRIVATE anim_warnings)
target_precompile_headers(anim_diffusion REUSE_FROM anim_torch_pch)

