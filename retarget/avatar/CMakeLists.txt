add_library(anim_retarget_avatar STATIC avatar.cpp)
add_library(anim::retarget_avatar ALIAS anim_retarget_avatar)
target_link_libraries(anim_retarget_avatar PUBLIC anim::skeleton anim::core Eigen3::Eigen
                      PRIVATE anim_warnings)
