# motionctl: client of motiond.
add_executable(motionctl main.cpp record.cpp)
target_link_libraries(motionctl PRIVATE anim::zmq anim::msgpack anim::core CLI11::CLI11 anim_warnings)
