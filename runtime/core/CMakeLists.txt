add_library(anim_core STATIC npy.cpp)
add_library(anim::core ALIAS anim_core)
target_link_libraries(anim_core PUBLIC Threads::Threads PRIVATE anim_warnings)
