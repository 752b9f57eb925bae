# anim_generate: model bundles and offline composition generation (motion generate, eval, daemon).
# The jump guard is feature arithmetic only: its own library, so its tests build without
# LibTorch and run under the sanitizers.
add_library(anim_jump_guard STATIC jump_guard.cpp)
add_library(anim::jump_guard ALIAS anim_jump_guard)
target_link_libraries(anim_jump_guard PUBLIC anim::skeleton PRIVATE anim_warnings)

# The [sampling] decode keys: torch-free for the same reason.
add_library(anim_decode_key STATIC decode_key.cpp)
add_library(anim::decode_key ALIAS anim_decode_key)
target_link_libraries(anim_decode_key PUBLIC anim::skeleton tomlplusplus::tomlplusplus
                      PRIVATE anim_warnings)

add_library(anim_generate STATIC bundle.cpp bundle_average.cpp generator.cpp)
add_library(anim::generate ALIAS anim_generate)
target_link_libraries(anim_generate PUBLIC anim::model anim::diffusion anim::text anim::skeleton
                      anim::jump_guard anim::decode_key tomlplusplus::tomlplusplus
                      PRIVATE anim_warnings)
target_precompile_headers(anim_generate REUSE_FROM anim_torch_pch)
