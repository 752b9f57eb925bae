add_executable(bench_model bench_model.cpp)
target_link_libraries(bench_model PRIVATE anim::diffusion anim_warnings)
target_precompile_headers(bench_model REUSE_FROM anim_torch_pch)

add_executable(denoise_error denoise_error.cpp)
target_link_libraries(denoise_error PRIVATE anim::generate anim::data CLI11::CLI11 anim_warnings)
target_compile_definitions(denoise_error PRIVATE ANIM_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                                                 ANIM_BINARY_DIR="${CMAKE_BINARY_DIR}")
target_precompile_headers(denoise_error REUSE_FROM anim_torch_pch)
