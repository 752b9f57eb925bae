# anim_generate: model bundles and offline composition generation (motion generate, eval, daemon).
add_library(anim_generate STATIC bundle.cpp bundle_average.cpp generator.cpp)
add_library(anim::generate ALIAS anim_generate)
target_link_libraries(anim_generate PUBLIC anim::model anim::diffusion anim::text anim::skeleton
                      tomlplusplus::tomlplusplus PRIVATE anim_warnings)
target_precompile_headers(anim_generate REUSE_FROM anim_torch_pch)
