add_library(anim_retarget_robot STATIC robot_model.cpp kdl_tree.cpp retarget_config.cpp
                                       retargeter.cpp quality.cpp stick_figure.cpp)
add_library(anim::retarget_robot ALIAS anim_retarget_robot)
target_include_directories(anim_retarget_robot PUBLIC ${orocos_kdl_INCLUDE_DIRS})
target_link_libraries(anim_retarget_robot
                      PUBLIC anim::core Eigen3::Eigen ${orocos_kdl_LIBRARIES} PkgConfig::URDFDOM
                      PRIVATE tomlplusplus::tomlplusplus anim_warnings)
# Fallback for ${ANIM_SHARED_DIR} in robot configs when the environment variable is not set.
target_compile_definitions(anim_retarget_robot PRIVATE ANIM_SHARED_DIR_DEFAULT="${ANIM_SHARED_DIR}")
