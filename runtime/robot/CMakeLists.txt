# The robot pipelines above the transports: a candump log or a recorded pose stream through the
# safety layer (and the retargeter) onto a CAN bus. The transports below only move bytes.

# The motor bring-up sequence (wait for feedback, start the limiter there, enable), shared by
# motiond's robot path and both replays.
add_library(anim_robot_bringup STATIC bringup.cpp)
add_library(anim::robot_bringup ALIAS anim_robot_bringup)
target_link_libraries(anim_robot_bringup PUBLIC anim::core PRIVATE anim::safety anim::can anim_warnings)

# candump replay through the safety layer.
add_library(anim_can_replay STATIC can_replay.cpp)
add_library(anim::can_replay ALIAS anim_can_replay)
target_link_libraries(anim_can_replay PUBLIC anim::can anim::safety PRIVATE anim::robot_bringup anim_warnings)

# Pose-stream replay (motionctl recordings) through retargeting + safety onto CAN.
add_library(anim_can_pose_replay STATIC pose_replay.cpp)
add_library(anim::can_pose_replay ALIAS anim_can_pose_replay)
target_link_libraries(anim_can_pose_replay PUBLIC anim::can anim::safety anim::retarget_robot
                      PRIVATE anim::robot_bringup nlohmann_json::nlohmann_json anim_warnings)
