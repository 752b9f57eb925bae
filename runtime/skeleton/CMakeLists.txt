# anim_skeleton: BVH import/export, skeleton description, forward kinematics, motion features.
add_library(anim_skeleton STATIC skeleton.cpp bvh_read.cpp bvh_write.cpp fk.cpp features.cpp
                          decode.cpp retime.cpp)
add_library(anim::skeleton ALIAS anim_skeleton)
target_link_libraries(anim_skeleton PUBLIC anim::core Eigen3::Eigen PRIVATE anim_warnings)
