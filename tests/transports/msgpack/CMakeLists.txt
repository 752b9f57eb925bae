anim_add_test(test_msgpack_command_codec SANITIZE TSAN SOURCES test_command_codec.cpp LIBS anim::msgpack)
anim_add_test(test_status_joints_codec SANITIZE SOURCES test_status_joints_codec.cpp
              LIBS anim::msgpack)
