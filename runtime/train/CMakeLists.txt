# anim_train: the C++ FlowMDM trainer (config, crop sampler, session with exact resume, run loop).
add_library(anim_train STATIC train_config.cpp batch_sampler.cpp session.cpp trainer.cpp
            file_io.cpp)
add_library(anim::train ALIAS anim_train)
target_link_libraries(anim_train PUBLIC anim::model anim::diffusion anim::text anim::generate
                      anim::data tomlplusplus::tomlplusplus PRIVATE anim_warnings)
target_precompile_headers(anim_train REUSE_FROM anim_torch_pch)
set_source_files_properties(train_config.cpp file_io.cpp PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
