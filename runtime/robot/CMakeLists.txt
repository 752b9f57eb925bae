# The robot pipelines above the transports: a candump log or a recorded pose stream through the
# safety layer (and the retargeter) onto a CAN bus. The transports below only move bytes.

# candump replay through the safety layer.
add_library(anim_can_replay STATIC can_replay.cpp)
add_library(anim::can_replay ALIAS anim_can_replay)
target_link_libraries(anim_can_replay PUBLIC anim::can anim::safety PRIVATE anim_warnings)

# Pose-stream replay (motionctl recordings) through retargeting + safety onto CAN.
add_library(anim_can_pose_replay STATIC pose_replay.cpp)
add_library(anim::can_pose_replay ALIAS anim_can_pose_replay)
target_link_libraries(anim_can_pose_replay PUBLIC anim::can anim::safety anim::retarget_robot
                      PRIVATE nlohmann_json::nlohmann_json anim_warnings)
