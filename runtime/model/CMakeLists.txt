# The one LibTorch precompiled header (~630 MB): every torch-linked target reuses it
# (REUSE_FROM anim_torch_pch) instead of building its own copy; six copies once filled a CI
# disk. Its owner carries only LibTorch's flags: GCC rejects a PCH built with a macro (such as
# toml++'s TOML_SHARED_LIB, or the __cpp_runtime_arrays that -Wpedantic removes) that the
# consumer lacks, while extra consumer macros are harmless.
add_library(anim_torch_pch OBJECT torch_pch.cpp)
target_link_libraries(anim_torch_pch PRIVATE ${TORCH_LIBRARIES} anim_warnings)
target_precompile_headers(anim_torch_pch PRIVATE <torch/torch.h>)

# anim_schedule: the cosine noise schedule, plain float64 math (no torch). The lowest layer of
# the diffusion code: the denoiser needs it for its v-prediction skip term, the samplers above.
add_library(anim_schedule STATIC schedule.cpp)
add_library(anim::schedule ALIAS anim_schedule)
target_include_directories(anim_schedule PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(anim_schedule PRIVATE anim_warnings)

# anim_model: the FlowMDM denoiser (LibTorch), its config and weights I/O.
add_library(anim_model STATIC config.cpp device.cpp flowmdm.cpp weights_io.cpp)
add_library(anim::model ALIAS anim_model)
target_link_libraries(anim_model PUBLIC anim::core ${TORCH_LIBRARIES} tomlplusplus::tomlplusplus
                      PRIVATE anim_schedule anim_warnings)
target_precompile_headers(anim_model REUSE_FROM anim_torch_pch)
set_source_files_properties(config.cpp PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
