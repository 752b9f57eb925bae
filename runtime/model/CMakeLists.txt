# anim_model: the FlowMDM denoiser (LibTorch), its config and weights I/O.
add_library(anim_model STATIC config.cpp flowmdm.cpp weights_io.cpp)
add_library(anim::model ALIAS anim_model)
target_link_libraries(anim_model PUBLIC anim::core ${TORCH_LIBRARIES} tomlplusplus::tomlplusplus
                      PRIVATE anim_warnings)
target_precompile_headers(anim_model PRIVATE <torch/torch.h>)
set_source_files_properties(config.cpp PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
