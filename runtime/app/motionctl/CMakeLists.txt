# motionctl: client of motiond. The recording logic is a library so that it can be tested
# without a running daemon.
add_library(anim_motionctl_record STATIC record.cpp)
add_library(anim::motionctl_record ALIAS anim_motionctl_record)
target_link_libraries(anim_motionctl_record PUBLIC anim::msgpack anim::core PRIVATE anim_warnings)

add_executable(motionctl main.cpp)
target_link_libraries(motionctl PRIVATE anim::motionctl_record anim::zmq CLI11::CLI11 anim_warnings)
