add_executable(bench_model bench_model.cpp)
target_link_libraries(bench_model PRIVATE anim::diffusion anim_warnings)
target_precompile_headers(bench_model REUSE_FROM anim_torch_pch)

add_executable(denoise_error denoise_error.cpp)
target_link_libraries(denoise_error PRIVATE anim::generate anim::data CLI11::CLI11 anim_warnings)
target_compile_definitions(denoise_error PRIVATE ANIM_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                                                 ANIM_BINARY_DIR="${CMAKE_BINARY_DIR}")
target_precompile_headers(denoise_error REUSE_FROM anim_torch_pch)

# Torch-free: features -> joints decodes compared on model output and real clips.
add_executable(decode_bench decode_bench.cpp)
target_link_libraries(decode_bench PRIVATE anim::skeleton anim::data anim::eval_metrics
                      anim::jump_guard anim_warnings)

# Operator self times of training steps (LibTorch's CPU profiler): what a step spends its time on.
add_executable(train_profile train_profile.cpp)
target_link_libraries(train_profile PRIVATE anim::train CLI11::CLI11 anim_warnings)
target_precompile_headers(train_profile REUSE_FROM anim_torch_pch)
