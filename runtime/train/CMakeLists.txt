# anim_train: the C++ FlowMDM trainer (config, crop sampler, session with exact resume, run loop,
# data-parallel collectives).
add_library(anim_train STATIC train_config.cpp batch_sampler.cpp session.cpp trainer.cpp
            file_io.cpp collective.cpp)
add_library(anim::train ALIAS anim_train)
target_link_libraries(anim_train PUBLIC anim::model anim::diffusion anim::text anim::generate
                      anim::data tomlplusplus::tomlplusplus PRIVATE anim_warnings)
target_precompile_headers(anim_train REUSE_FROM anim_torch_pch)
set_source_files_properties(train_config.cpp file_io.cpp collective.cpp PROPERTIES
                            SKIP_PRECOMPILE_HEADERS ON)

# Debian's LibTorch is built with Gloo (its CMake target defines USE_C10D_GLOO), but
# ProcessGroupGloo.hpp includes Gloo's own headers, which come with libgloo-dev.
find_path(ANIM_GLOO_INCLUDE_DIR gloo/config.h)
find_library(ANIM_GLOO_LIBRARY gloo)
if(ANIM_GLOO_INCLUDE_DIR AND ANIM_GLOO_LIBRARY)
  target_sources(anim_train PRIVATE collective_gloo.cpp)
  set_source_files_properties(collective_gloo.cpp PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
  target_include_directories(anim_train PRIVATE ${ANIM_GLOO_INCLUDE_DIR})
  target_link_libraries(anim_train PRIVATE ${ANIM_GLOO_LIBRARY})
  message(STATUS "anim_train: data-parallel training with Gloo (${ANIM_GLOO_LIBRARY})")
else()
  target_sources(anim_train PRIVATE collective_no_gloo.cpp)
  message(STATUS "anim_train: no Gloo (libgloo-dev): --world-size > 1 will be refused")
endif()
