anim_add_test(test_foxglove_protocol SANITIZE SOURCES test_foxglove_protocol.cpp LIBS anim::foxglove_protocol)
anim_add_test(test_foxglove_server SANITIZE SOURCES test_foxglove_server.cpp LIBS anim::foxglove anim::msgpack
              LABELS integration)
anim_add_test(test_viewer_http SANITIZE SOURCES test_viewer_http.cpp
              LIBS anim::foxglove anim::msgpack)
anim_add_test(test_robot_frames SANITIZE SOURCES test_robot_frames.cpp
              LIBS anim::foxglove anim::retarget_robot)
