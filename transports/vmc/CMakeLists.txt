add_library(anim_vmc STATIC osc.cpp vmc_sink.cpp)
add_library(anim::vmc ALIAS anim_vmc)
target_link_libraries(anim_vmc PUBLIC anim::core PRIVATE anim_warnings)
